"""Training a World Action Model as a library: ``train(TrainConfig(data=[...], out=RUN))``.

``TrainConfig``'s defaults are the shipped policy's recipe (``weights/policy``): Rolling-WAM at the WAM-S
size, joint-target actions, the decoder command in the state, AdamW lr 1e-3 with 5% warm-up and cosine
decay, EMA 0.999, batch 32, 9000 steps. ``weights/policy/README.md`` lists how that departs from the
paper's. Every batch and noise draw comes from a generator seeded by (seed, rank, step), so a run resumed
from ``RUN/trainer_state.pt`` reaches the same weights as an uninterrupted one. Each run saves the config
it resolved (``RUN/train_config.yaml`` and ``config.json``'s ``extra.train_config``); a resume with other
settings is refused, naming the setting. Under ``torchrun --nproc_per_node N`` it trains with
DistributedDataParallel (gloo on CPU, NCCL on GPUs); each rank draws its own batches.
"""

import copy
import dataclasses
import hashlib
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

from rwam_drake.io import code_version  # noqa: F401  (re-exported: what a run records of the code)
from rwam_drake.wam.config import METHODS, NOISE_MIXES, PRECISIONS, WamConfig
from rwam_drake.wam.optim import (bf16_supported, ema_decay_at, forward_precision, lr_at,  # noqa: F401 (re-exported)
                                  setup_distributed, step_generator, update_ema, window_for_step)
from rwam_drake.wam.presets import PRESETS

__all__ = ["TrainConfig", "TrainError", "train", "lr_at", "ema_decay_at", "code_version", "RUN_FIELDS"]

# Fields that say how a run executes, not what it trains: they may change between a run and its resume.
# (Not threads: the thread count changes the arithmetic's order, so a resume with another one would not reach
# the weights of an uninterrupted run.)
RUN_FIELDS = ("out", "ckpt_every", "log_every", "snapshot_every", "progress", "verify")


class TrainError(ValueError):
    """A training config that cannot run; the message names the field (or flag) and what was expected."""


@dataclass
class TrainConfig:
    """What a training run is. The defaults are the shipped policy's recipe. A field added later must default
    to the behaviour from before it: a run resumed from an older ``trainer_state.pt`` takes that default."""
    data: list[str] = field(default_factory=list)  # LeRobotDataset v3.0 dirs; DIR@TASK,TASK takes those tasks
    out: str = ""
    method: str = "rolling"                 # rolling | joint | fast
    preset: str = "WAM-S"                   # a model size (rwam_drake.wam.presets)
    action_space: str = "joint_targets"     # joint_targets (the shipped, beyond the paper) | latent (the paper's)
    command_state: bool = True              # the 72-d state: joints and the decoder command's lead over them
    chunk_len: int | None = None            # K (None: the preset's, K = 16 at WAM-S)
    action_width: int | None = None         # the action expert's width (None: the preset's)
    steps: int = 9000
    batch: int = 32                         # per rank
    lr: float = 1e-3
    weight_decay: float = 1e-2
    ema: float = 0.999                      # 0: write the last iterate
    seed: int = 0
    windows: list[int] | None = None        # rolling only: draw W per step from these (the window ablation)
    a2a: bool = False                       # ablation: action tokens attend across chunks
    future_video: bool = True               # ablation (False): rolling without video tokens or video loss
    noise_mix: str = "none"                 # ablation: none | constant | random
    noise_mix_p: float = 0.0
    action_lag_p: float = 0.0               # imagination lever: share of rolling samples with noisier actions
    action_lag: int = 1                     # ... at the level of the chunk this many places on
    state_noise: float = 0.0                # copycat lever: std of noise on the normalized training state
    vision: str | None = None               # frame encoder (None: weights/vision)
    init_from: str | None = None            # fine-tune from this run's weights and normalization
    threads: int = 1                        # torch threads (1: bitwise reproducible on one machine)
    compile: bool = False                   # torch.compile the denoiser (fused kernels: other rounding, faster)
    precision: str = "fp32"                 # fp32 | bf16: the forward under bf16 autocast (the device's bf16 units)
    ckpt_every: int = 500
    log_every: int = 10
    snapshot_every: int = 0                 # also write RUN/snapshots/step_N every this many steps (0: never)
    progress: bool = True
    verify: bool = True                     # check every dataset file against its published sha256 first

    def validate(self) -> "TrainConfig":
        """Raise a ``TrainError`` naming the field that cannot work."""
        checks = [(bool(self.data), "data", "at least one dataset directory"),
                  (bool(self.out), "out", "a run directory"),
                  (self.method in METHODS, "method", f"one of {', '.join(METHODS)}"),
                  (self.preset in PRESETS, "preset", f"one of {', '.join(PRESETS)}"),
                  (self.action_space in ("joint_targets", "latent"), "action_space", "joint_targets or latent"),
                  (self.steps >= 1 and self.batch >= 1, "steps/batch", ">= 1"),
                  (0.0 <= self.ema < 1.0, "ema", "a decay in [0, 1)"),
                  (self.lr >= 0, "lr", ">= 0"),
                  (self.threads >= 1, "threads", ">= 1"),
                  (self.precision in PRECISIONS, "precision", f"one of {', '.join(PRECISIONS)}"),
                  (self.snapshot_every >= 0 and self.ckpt_every >= 1 and self.log_every >= 1,
                   "snapshot_every/ckpt_every/log_every", ">= 0 / >= 1 / >= 1"),
                  (self.chunk_len is None or self.chunk_len >= 1, "chunk_len", ">= 1"),
                  (self.action_width is None or self.action_width >= 1, "action_width", ">= 1"),
                  (self.noise_mix in NOISE_MIXES, "noise_mix", f"one of {', '.join(NOISE_MIXES)}"),
                  (0.0 <= self.noise_mix_p <= 1.0 and (self.noise_mix == "none") == (self.noise_mix_p == 0),
                   "noise_mix/noise_mix_p", "a mix with a share in (0, 1], or none with 0 (either alone trains nothing)"),
                  (0.0 <= self.action_lag_p <= 1.0 and self.action_lag >= 1, "action_lag_p/action_lag",
                   "a share in [0, 1] / >= 1"),
                  (self.action_lag_p == 0 or (self.method == "rolling" and self.future_video), "action_lag_p",
                   "0 unless rolling with video (the lever noises actions beyond their video)"),
                  (self.action_lag_p > 0 or self.action_lag == 1, "action_lag", "1 (its default) unless action_lag_p > 0"),
                  (self.action_lag_p == 0 or self.action_lag < min(self.windows or [WamConfig.window]), "action_lag",
                   "fewer chunks than the smallest window (else every lagged action chunk is pure noise)"),
                  (0 <= self.state_noise < float("inf"), "state_noise", "a finite std >= 0 (0: off)"),
                  (self.windows is None or (self.windows and min(self.windows) >= 1), "windows", "window sizes >= 1"),
                  (self.windows is None or self.method == "rolling", "windows",
                   "unset for the baselines (they denoise one chunk)"),
                  (self.windows is None or WamConfig.window in self.windows, "windows",
                   f"a set that holds W = {WamConfig.window}, the window the model runs at by default"),
                  (self.method == "rolling" or (not self.a2a and self.noise_mix == "none"), "a2a/noise_mix",
                   "off for the baselines (one chunk: no chunk mask to open, no profile to mix)"),
                  (self.method == "rolling" or self.future_video, "future_video",
                   "True for the baselines (--no-video is rolling's ablation)")]
        for ok, name, want in checks:
            if not ok:
                got = {n: getattr(self, n, None) for n in name.split("/")}
                raise TrainError(f"TrainConfig.{name}: expected {want}, got "
                                 + ", ".join(f"{k}={v!r}" for k, v in got.items()))
        if self.windows is not None:  # a set: the draw is uniform over distinct sizes, in one order
            self.windows = sorted(set(self.windows))
        return self

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    def to_yaml(self) -> str:
        from pydrake.common.yaml import yaml_dump_typed
        return yaml_dump_typed(self)

    @classmethod
    def from_yaml(cls, text: str, source: str = "train config") -> "TrainConfig":
        """A typed config (unknown fields and wrong types are refused by name, as Drake's ``yaml_load_typed``)."""
        from rwam_drake.io import load_typed_yaml
        try:
            return load_typed_yaml(cls, text, source)
        except ValueError as e:
            raise TrainError(str(e)) from None

    @classmethod
    def load(cls, path) -> "TrainConfig":
        p = Path(path)
        if not p.is_file():
            raise TrainError(f"train config file missing: {p}")
        return cls.from_yaml(p.read_text(), str(p))

    def recipe_mismatch(self, other: "TrainConfig"):
        """The first field other than ``RUN_FIELDS`` in which two configs differ, as (field, self, other)."""
        for f in dataclasses.fields(self):
            if f.name not in RUN_FIELDS and getattr(self, f.name) != getattr(other, f.name):
                return f.name, getattr(self, f.name), getattr(other, f.name)
        return None


@dataclass
class _Data:
    episodes: list
    latents: list
    sources: list
    vision_key: str
    codec_key: str


def load_data(cfg: TrainConfig, progress: bool) -> _Data:
    """The episodes of every ``cfg.data`` source and their frames' latents under the frozen encoder."""
    from rwam_drake import dataset
    from rwam_drake.vision import load_vision, vision_weights_digest
    from rwam_drake.windows import dataset_digest, frame_latents
    try:
        specs = [dataset.split_data_spec(spec) for spec in cfg.data]
        roots = [Path(root).resolve() for root, _ in specs]
        for i, j in ((i, j) for i in range(len(specs)) for j in range(i)):
            if roots[i] == roots[j] and (not specs[i][1] or not specs[j][1] or set(specs[i][1]) & set(specs[j][1])):
                raise ValueError(f"{cfg.data[j]} and {cfg.data[i]} name the same episodes (each would count twice)")
        if cfg.verify:
            for root, _ in specs:
                dataset.verify_dataset(root)
        per_root = [dataset.select_tasks(root, dataset.load_episodes(root), tasks) for root, tasks in specs]
    except (FileNotFoundError, ValueError) as e:
        raise TrainError(f"--data: {e}") from None
    vision, _ = load_vision(cfg.vision)
    vision_key = vision_weights_digest(cfg.vision)
    episodes, latents, sources = [], [], []
    for (root, tasks), eps in zip(specs, per_root):
        episodes += eps
        latents += frame_latents(root, eps, vision, vision_key, progress=progress)
        sources.append({"path": str(root), "sha256": dataset_digest(root), "episodes": len(eps),
                        "physics": data_physics([root]), **({"tasks": list(tasks)} if tasks else {})})
    data_physics([root for root, _ in specs])
    return _Data(episodes, latents, sources, vision_key, data_codec([root for root, _ in specs]))


def data_physics(roots) -> int:
    """The physics the demonstrations were collected at (``scenario.PHYSICS_VERSION``; 1 for a collection
    that records none). Sources of different physics are refused: the same actions do other things there."""
    from rwam_drake import dataset
    per_root = {str(r): dataset.collection_field(r, "physics", dataset.PHYSICS_1)["version"] for r in roots}
    if len(set(per_root.values())) > 1:
        raise TrainError("--data: the sources were collected at different physics (scenario.PHYSICS_VERSION): "
                         + ", ".join(f"{r}: {v}" for r, v in per_root.items()))
    return next(iter(per_root.values()))


def data_codec(roots) -> str:
    """The digest of the codec the demonstrations' actions were made with: what each collection records
    (``collect --codec``), the shipped codec's for one that records none. Sources made with different
    codecs are refused: their latents and joint targets are not the same actions."""
    from rwam_drake import dataset
    from rwam_drake.codec import codec_weights_digest
    shipped = None
    per_root = {}
    for root in roots:
        key = dataset.collection_field(root, "codec_sha256")
        if key is None:
            shipped = shipped or codec_weights_digest()
            key = shipped
        per_root[str(root)] = key
    if len(set(per_root.values())) > 1:
        raise TrainError("--data: the sources were collected through different codecs ("
                         + ", ".join(f"{r}: {k[:12]}..." for r, k in per_root.items()) + "); train on one codec's data")
    return next(iter(per_root.values()))


def model_config(cfg: TrainConfig, latents):
    """The ``WamConfig`` of a run: the preset's size, the data's shapes, the method and ablations."""
    from rwam_drake import g1
    from rwam_drake.wam.presets import preset
    Tv, Dv = latents[0].shape[1:]
    shape = dict(video_tokens=int(Tv), video_dim=int(Dv), a2a_bidirectional=cfg.a2a, future_video=cfg.future_video,
                 noise_mix=cfg.noise_mix,
                 noise_mix_p=cfg.noise_mix_p, action_lag_p=cfg.action_lag_p, action_lag=cfg.action_lag,
                 state_noise=cfg.state_noise,
                 action_space=cfg.action_space, action_dim=g1.action_size(cfg.action_space),
                 method=cfg.method)
    if cfg.action_width is not None:
        shape["action_width"] = cfg.action_width
    if cfg.chunk_len is not None:
        shape["chunk_len"] = cfg.chunk_len
    if cfg.command_state:
        shape["state_dim"] = g1.COMMAND_STATE_DIM
    try:
        return preset(cfg.preset, **shape)
    except ValueError as e:
        raise TrainError(str(e)) from None


def initial_weights(run, wcfg, data: "_Data", cfg: TrainConfig) -> dict:
    """What ``init_from`` starts from: the run's published weights and normalization, after checking that
    its architecture (every ``WamConfig.ARCH_FIELDS``), frame encoder, codec, method and video branch are
    this run's. The new run keeps the old normalization, so the weights see inputs scaled as they were."""
    from rwam_drake.wam.checkpoint import load_checkpoint
    from rwam_drake.windows import Normalization
    try:
        model, _, extra = load_checkpoint(run, expected_config=wcfg)
        for key, mine in (("vision_sha256", data.vision_key), ("codec_sha256", data.codec_key)):
            if extra.get(key) not in (None, mine):
                raise ValueError(f"it was trained with another {'frame encoder' if key[0] == 'v' else 'codec'} "
                                 f"({key} {extra[key][:12]}..., this run's data {mine[:12]}...)")
        source = extra.get("train_config", {})
        for name in ("method", "future_video"):  # not architecture, but what the weights were trained to do
            if name in source and source[name] != getattr(cfg, name):
                raise ValueError(f"it was trained with {name}={source[name]!r}, this run asks {getattr(cfg, name)!r}")
        if "normalization" not in extra:
            raise ValueError("its config.json has no 'normalization' (extra.normalization)")
    except (FileNotFoundError, ValueError) as e:
        raise TrainError(f"--init-from {run}: {e}") from None
    weights = Path(run) / "model.safetensors"
    return {"state_dict": model.state_dict(),
            "norm": Normalization.from_dict(extra["normalization"], source=f"{run}/config.json"),
            "provenance": {"path": str(run), "trained_steps": extra.get("trained_steps"),
                           "sha256": hashlib.sha256(weights.read_bytes()).hexdigest(),
                           "recipe": extra.get("recipe")}}


def run_metadata(cfg: TrainConfig, wcfg, data: _Data, windows_data, init, world: int) -> dict:
    """``config.json``'s ``extra``: what runs the policy (normalization, window), where it came from (data
    digests, frame encoder, code version, the resolved TrainConfig) and its recipe."""
    sources = data.sources
    single = len(sources) == 1 and "tasks" not in sources[0]
    digest = sources[0]["sha256"] if single else hashlib.sha256(
        "".join(s["sha256"] + "@".join(s.get("tasks", [])) for s in sources).encode()).hexdigest()
    W = wcfg.window if cfg.method == "rolling" else 1
    return {"method": cfg.method, "action_space": cfg.action_space, "window": W, "num_steps": wcfg.num_steps,
            "chunk_len": wcfg.chunk_len, "normalization": windows_data.norm.to_dict(),
            "dataset": {"path": ",".join(map(str, cfg.data)), "episodes": len(data.episodes),
                        "frames": len(windows_data), "sha256": digest, "physics": sources[0]["physics"],
                        **({} if single else {"sources": sources})},
            "vision_sha256": data.vision_key, "codec_sha256": data.codec_key, "seed": cfg.seed, "smooth_actions": 1, "ema": cfg.ema,
            "train_windows": None if cfg.windows is None else list(cfg.windows),
            "task_frames": windows_data.frames_per_task(), "task_weights": None,
            "on_plan_labels": cfg.action_space == "latent" and any(e.on_plan_actions is not None for e in data.episodes),
            "plan_target_labels": cfg.action_space == "joint_targets" and any(e.plan_targets is not None
                                                                            for e in data.episodes),
            "code_version": code_version(), "train_config": cfg.to_dict(),
            **({"init_from": init["provenance"]} if init is not None else {}),
            "recipe": {"optimizer": "AdamW", "lr": cfg.lr, "weight_decay": cfg.weight_decay, "warmup": 0.05,
                       "schedule": "cosine", "steps": cfg.steps, "batch_per_rank": cfg.batch, "ranks": world,
                       "beta": wcfg.beta, "rho": wcfg.rho, "lambda_video": wcfg.lambda_video,
                       "lambda_action": wcfg.lambda_action}}


def check_resume(cfg: TrainConfig, run: Path) -> None:
    """A run directory that holds a run refuses a config with another recipe (the field is named)."""
    saved = run / "train_config.yaml"
    if not saved.is_file():
        if (run / "trainer_state.pt").exists() or (run / "model.safetensors").exists():
            raise TrainError(f"{run} holds a run without train_config.yaml (made by an older rwam_drake): "
                             f"give another --out")
        return
    bad = TrainConfig.load(saved).recipe_mismatch(cfg)
    if bad:
        raise TrainError(f"{run} was trained with {bad[0]}={bad[1]!r}, this run asks {bad[0]}={bad[2]!r}: "
                         f"give another --out, or the same settings to resume")


def check_inputs(run: Path, inputs: dict) -> None:
    """A resumed run must see what it started with: the number of ranks, the datasets', the frame
    encoder's and a fine-tune's source weights' digests (the same paths may hold other bytes)."""
    path = run / "train_inputs.json"
    if not path.is_file():
        return
    old = json.loads(path.read_text())
    for key in sorted(set(old) | set(inputs)):
        if old.get(key) != inputs.get(key):
            raise TrainError(f"{run} was trained with {key}={old.get(key)!r}, this run has {key}={inputs.get(key)!r}: "
                             f"give another --out, or resume with the same data, frame encoder and ranks")


class _Run:
    """The model, its optimizer and average, and the step they are at (resumed from ``trainer_state.pt``)."""

    def __init__(self, cfg: TrainConfig, wcfg, init, device, log, inputs: dict):
        import torch
        from rwam_drake.wam import MoTDenoiser
        with torch.random.fork_rng():
            torch.manual_seed(cfg.seed)
            self.model = MoTDenoiser(wcfg)
        if init is not None:  # before the EMA copy: the average starts from these weights too
            self.model.load_state_dict(init["state_dict"])
        self.model.to(device)
        self.opt = torch.optim.AdamW(self.model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
        self.ema = copy.deepcopy(self.model).requires_grad_(False) if cfg.ema > 0 else None
        self.published = self.ema if self.ema is not None else self.model  # what snapshots and the checkpoint hold
        self.start = 0
        # The state carries its own recipe and inputs: it is refused beside another run's train_config.yaml.
        self.identity = {"train_config": {k: v for k, v in cfg.to_dict().items() if k not in RUN_FIELDS},
                         "inputs": inputs}
        path = Path(cfg.out) / "trainer_state.pt"
        if path.exists():
            state = torch.load(path, map_location=device, weights_only=False)
            defaults = TrainConfig().to_dict()  # a field added since the state was written ran at its default
            for part, mine in self.identity.items():
                theirs = state.get(part, mine)  # states written before rwam_drake recorded them
                if part == "train_config":
                    theirs = {**{k: v for k, v in defaults.items() if k in mine}, **theirs}
                for key in sorted(set(mine) | set(theirs)):
                    if mine.get(key) != theirs.get(key):
                        raise TrainError(f"{path} was trained with {key}={theirs.get(key)!r}, this run asks "
                                         f"{key}={mine.get(key)!r}: give another --out, or the same settings to resume")
            if (self.ema is not None) != ("ema" in state):
                raise TrainError(f"{path} was written {'with' if 'ema' in state else 'without'} an EMA; "
                                 f"resume it the same way")
            self.model.load_state_dict(state["model"])
            self.opt.load_state_dict(state["optimizer"])
            if self.ema is not None:
                self.ema.load_state_dict(state["ema"])
            self.start = int(state["step"])
            log(f"[train] resuming {cfg.out} at step {self.start}")

    def save_state(self, run: Path, step: int) -> None:
        import torch
        from rwam_drake.io import atomic_write
        state = {"model": self.model.state_dict(), "optimizer": self.opt.state_dict(), "step": step, **self.identity}
        if self.ema is not None:
            state["ema"] = self.ema.state_dict()
        atomic_write(run / "trainer_state.pt", lambda tmp: torch.save(state, tmp), suffix=".pt")


def _loop(cfg: TrainConfig, wcfg, data, r: _Run, net, device, rank: int, end: int, extra: dict) -> None:
    from rwam_drake.io import progress_bar
    from rwam_drake.wam import flow_matching_loss, save_checkpoint
    run, log = Path(cfg.out), Path(cfg.out) / "train_log.jsonl"
    if rank == 0 and log.exists():  # a resume keeps the rows up to its checkpoint, not those of the lost steps
        kept = [row for row in log.read_text().splitlines() if row and json.loads(row)["step"] <= r.start]
        log.write_text("".join(row + "\n" for row in kept))
    bar = progress_bar(rank == 0 and cfg.progress, total=cfg.steps, initial=r.start, desc="train", unit="step")
    t0 = time.perf_counter()
    r.model.train()
    for step in range(r.start, end):
        for group in r.opt.param_groups:
            group["lr"] = lr_at(step, cfg.steps, cfg.lr)
        gen = step_generator(cfg.seed, rank, step)
        idx = data.draw(cfg.batch, gen)
        w_step = None if cfg.windows is None else window_for_step(cfg.windows, cfg.seed, step)
        batch = {k: v.to(device) for k, v in data.batch(idx.tolist(), w_step).items()}
        with forward_precision(cfg.precision, device):
            loss, stats = flow_matching_loss(net, batch, gen, wcfg)
        r.opt.zero_grad(set_to_none=True)
        loss.backward()
        r.opt.step()
        if r.ema is not None:
            update_ema(r.ema, r.model, ema_decay_at(step, cfg.ema))
        done = step + 1
        if rank != 0:
            continue
        bar.update(1)
        if done % cfg.log_every == 0 or done == cfg.steps:
            row = {"step": done, "lr": r.opt.param_groups[0]["lr"], **{k: float(v) for k, v in stats.items()},
                   "wall_s": round(time.perf_counter() - t0, 2)}
            bar.set_postfix(video=f"{row['loss_video']:.3f}", action=f"{row['loss_action']:.3f}")
            with open(log, "a") as f:
                f.write(json.dumps(row) + "\n")
        if done % cfg.ckpt_every == 0 or done == end:
            r.save_state(run, done)
        if cfg.snapshot_every and done % cfg.snapshot_every == 0 and done < cfg.steps:
            save_checkpoint(run / "snapshots" / f"step_{done:06d}", r.published, wcfg, {**extra, "trained_steps": done})
    bar.close()


def train(cfg: TrainConfig, stop_after: int | None = None) -> Path:
    """Train (or resume) ``cfg`` into ``cfg.out``: ``model.safetensors`` + ``config.json`` (what
    ``simulate --checkpoint RUN`` needs), ``train_config.yaml``, ``train_log.jsonl``, ``loss.png``.
    ``stop_after``: stop after that step as if interrupted (tests). ``TrainError`` for a config that
    cannot run, before any step."""
    from rwam_drake.io import atomic_write_json, atomic_write_text
    from rwam_drake.wam import save_checkpoint, set_torch_threads
    from rwam_drake.windows import WindowData
    cfg.validate()
    run = Path(cfg.out)
    check_resume(cfg, run)
    set_torch_threads(cfg.threads)
    rank, world, device = setup_distributed()
    if cfg.precision == "bf16" and not bf16_supported(device):
        from rwam_drake.io import cpu_name
        raise TrainError(f"TrainConfig.precision: bf16 needs bf16 arithmetic units (a CPU's AVX-512 BF16 or AMX, or a "
                         f"GPU's), and this {device.type} ({cpu_name() if device.type == 'cpu' else device}) has none: "
                         "use fp32 (without them bf16 is emulated, slower)")
    log = (lambda msg: print(msg, flush=True)) if rank == 0 else (lambda msg: None)
    data = load_data(cfg, progress=rank == 0 and cfg.progress)
    wcfg = model_config(cfg, data.latents)
    init = None if cfg.init_from is None else initial_weights(cfg.init_from, wcfg, data, cfg)
    try:
        W = wcfg.window if cfg.method == "rolling" else 1  # the baselines denoise one chunk
        windows_data = WindowData(data.episodes, data.latents, wcfg.chunk_len, W if cfg.windows is None else max(cfg.windows),
                                  wcfg.text_vocab, wcfg.text_len, norm=None if init is None else init["norm"],
                                  command_state=cfg.command_state, action_space=cfg.action_space)
    except ValueError as e:
        raise TrainError(f"--data {' '.join(map(str, cfg.data))}: {e}") from None
    log("[train] tasks: " + ", ".join(f"{t} {n} frames ({100 * n / len(windows_data):.0f}%)"
                                      for t, n in windows_data.frames_per_task().items()))
    check_inputs(run, inputs := {"ranks": world, "data_sha256": [src["sha256"] for src in data.sources],
                                 "vision_sha256": data.vision_key,
                                 **({} if init is None else {"init_from_sha256": init["provenance"]["sha256"]})})
    run.mkdir(parents=True, exist_ok=True)
    if rank == 0:
        atomic_write_text(run / "train_config.yaml", cfg.to_yaml())
        atomic_write_json(run / "train_inputs.json", inputs)
    r = _Run(cfg, wcfg, init, device, log, inputs)
    net = r.model
    if world > 1:
        from torch.nn.parallel import DistributedDataParallel
        # the video ablation leaves the video head without gradients: DDP must not wait for them
        net = DistributedDataParallel(r.model, device_ids=[device.index] if device.type == "cuda" else None,
                                      find_unused_parameters=not wcfg.future_video)
    if cfg.compile:  # the first step compiles (minutes on a CPU; cached on disk by torch after that)
        import torch
        net = torch.compile(net)
    extra = run_metadata(cfg, wcfg, data, windows_data, init, world)
    end = cfg.steps if stop_after is None else min(cfg.steps, stop_after)
    t0 = time.perf_counter()
    _loop(cfg, wcfg, windows_data, r, net, device, rank, end, extra)
    if world > 1:
        import torch.distributed as dist
        dist.barrier()
        digest = hashlib.sha256(b"".join(v.detach().cpu().numpy().tobytes()
                                         for v in r.model.state_dict().values())).hexdigest()
        atomic_write_text(run / f"replica_{rank}.sha256", digest + "\n")
        dist.destroy_process_group()
    if rank == 0 and end == cfg.steps:
        from rwam_drake.reports import plot_losses
        save_checkpoint(run, r.published.cpu(), wcfg, {**extra, "trained_steps": cfg.steps})
        plotted = plot_losses(run / "train_log.jsonl", run / "loss.png") if (run / "train_log.jsonl").exists() else False
        log(f"[train] wrote {run}/model.safetensors, config.json{', loss.png' if plotted else ''} "
            f"({cfg.steps} steps, {time.perf_counter() - t0:.0f} s)")
    return run
