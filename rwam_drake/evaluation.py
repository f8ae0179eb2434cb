"""Closed-loop evaluation as a library: ``evaluation.evaluate(EvalConfig(...)) -> Summary``.

    from rwam_drake import evaluation
    summary = evaluation.evaluate(evaluation.EvalConfig(out="runs/eval", rollouts=5, workers=2))
    summary.methods["rolling"]["average_success_rate"]

The rollouts of a task run the first ``rollouts`` seeds of ``seeds``: the development set (0-39, the default),
the test set (40-79: once per released model, never to choose) or seeds given (``dataset.SEED_SETS``; all
within ``dataset.EVAL_SEEDS``, never collected), and ``results.json`` names the set. Each
rollout's record is written atomically to ``out/rollouts/`` as it finishes, so a rerun resumes; a rerun
that asks other settings is refused (``SettingsMismatch``) rather than mixed in. At the end
``out/results.json``, ``out/results.md`` (``rwam_drake.reports``) and ``out/latency.png`` are written.
The ``evaluate``, ``ablate``, ``ablate_window`` and ``compare`` commands are thin layers over this module
and ``rwam_drake.stats``.
"""
from __future__ import annotations

import json
import os
import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

from rwam_drake import stats
from rwam_drake.wam.config import METHODS

EXPERT = "expert"  # the scripted expert: the table's reference row (no checkpoint, no replanning)
# The per-update latencies the paper reports on an A100 (its RoboTwin efficiency figure), per method.
PAPER_LATENCY_MS = {"rolling": 215.0, "joint": 978.0, "fast": 548.0}
PAPER_STEP_BUDGET = 16  # the window ablation (Sec. IV-D): N = W floor(16 / W) denoising steps at every W

__all__ = ["EvalConfig", "Summary", "SettingsMismatch", "evaluate", "rollout", "resolve_checkpoints",
           "denoiser_evals", "cycle_flops", "window_sweep", "rolling_meta", "trained_windows", "EXPERT", "PAPER_LATENCY_MS",
           "PAPER_STEP_BUDGET", "METHOD_CHOICES"]
METHOD_CHOICES = METHODS + (EXPERT,)


class SettingsMismatch(ValueError):
    """A resumed evaluation asks other settings than the records already in its folder."""


@dataclass
class EvalConfig:
    """One evaluation. ``checkpoints``: method -> run directory; a learned method without one takes the
    shipped ``weights/policy`` (when it was trained for that method). ``latency``: None, ``"measured"``,
    milliseconds, or ``"paper"`` (``PAPER_LATENCY_MS`` per method). ``workers``: rollouts in worker
    processes, this many at a time (None: in this process). ``video``: keep the head-camera video of the
    first N failures of each task. ``window`` / ``num_steps`` override the checkpoint's W and N."""
    out: str
    tasks: tuple[str, ...] = ("plate_stack", "doll_place", "bead_pour")
    methods: tuple[str, ...] = ("rolling",)
    rollouts: int = 20
    seeds: str = "dev"  # "dev" (0-39), "test" (40-79) or seeds within 0-99 ("0-4", "3,7"); the first `rollouts`
    checkpoints: dict = field(default_factory=dict)
    untrained: bool = False
    workers: int | None = None
    video: int = 0
    latency: float | str | None = None
    asynchronous: bool = False
    align_async: bool = False
    window: int | None = None
    num_steps: int | None = None
    threads: int = 1
    time_step_s: float | None = None  # None: each task's own plant step
    progress: bool = True
    shard: tuple[int, int] = (0, 1)  # (I, N): run the plan's rollouts i with i % N == I (a cluster job array)
    imagination: str = "carried"  # "still": Rolling-WAM's carried video replaced by the still world (a diagnostic)
    codec_dir: str | None = None   # the codec and frame encoder the policies were trained with (None: weights/)
    vision_dir: str | None = None

    def validate(self) -> "EvalConfig":
        """Raise a ValueError naming the field that cannot work."""
        from rwam_drake import dataset
        from rwam_drake.tasks import TASKS
        bad = [t for t in self.tasks if t not in TASKS]
        if bad or not self.tasks:
            raise ValueError(f"EvalConfig.tasks: unknown task(s) {bad}; tasks: {', '.join(TASKS)}")
        bad = [m for m in self.methods if m not in METHODS + (EXPERT,)]
        if bad or not self.methods:
            raise ValueError(f"EvalConfig.methods: unknown method(s) {bad}; methods: {', '.join(METHODS + (EXPERT,))}")
        if not 1 <= self.rollouts <= len(dataset.EVAL_SEEDS):
            raise ValueError(f"EvalConfig.rollouts must lie in 1..{len(dataset.EVAL_SEEDS)}, got {self.rollouts}")
        self.seed_list()  # names what is wrong with the seed set
        if self.untrained and self.checkpoints:
            raise ValueError("EvalConfig.untrained and EvalConfig.checkpoints exclude each other")
        if self.imagination not in ("carried", "still"):
            raise ValueError(f"EvalConfig.imagination must be carried or still, got {self.imagination!r}")
        i, n = self.shard
        if not (isinstance(i, int) and isinstance(n, int) and n >= 1 and 0 <= i < n):
            raise ValueError(f"EvalConfig.shard must be (I, N) with 0 <= I < N, got {self.shard!r}")
        if self.asynchronous and self.latency is None:
            raise ValueError("EvalConfig.asynchronous needs a latency (measured, milliseconds or paper)")
        if self.workers is not None and (isinstance(self.workers, bool) or not isinstance(self.workers, int)
                                         or self.workers < 1):
            raise ValueError(f"EvalConfig.workers must be None (in this process) or >= 1, got {self.workers!r}")
        return self

    def latency_for(self, method: str):
        return PAPER_LATENCY_MS.get(method) if self.latency == "paper" else self.latency

    def seed_list(self) -> list[int]:
        """The evaluation seeds of each task: the first ``rollouts`` of the ``seeds`` set."""
        from rwam_drake import dataset
        from rwam_drake.cli import parse_seeds
        if self.seeds in dataset.SEED_SETS:
            pool = list(dataset.SEED_SETS[self.seeds])
        else:
            try:
                pool = parse_seeds(str(self.seeds))
            except Exception:
                raise ValueError(f"EvalConfig.seeds must be dev, test or seeds such as 0-4, got {self.seeds!r}") from None
            outside = sorted(s for s in pool if s not in dataset.EVAL_SEEDS)
            if outside or len(set(pool)) != len(pool):
                raise ValueError(f"EvalConfig.seeds {self.seeds!r}: evaluation seeds are distinct and lie in "
                                 f"{dataset.EVAL_SEEDS.start}-{dataset.EVAL_SEEDS.stop - 1}" + (f" (not {outside})" if outside else ""))
        if self.seeds in dataset.SEED_SETS and self.rollouts > len(pool):  # else fewer would run than asked, unsaid
            raise ValueError(f"EvalConfig.rollouts {self.rollouts}: the seed set {self.seeds!r} holds {len(pool)} seeds")
        return pool[:self.rollouts]

    def policy_fields(self, method: str, checkpoint) -> dict:
        """The ``PolicyConfig`` fields of one method's rollouts (empty for the expert)."""
        if method == EXPERT:
            return {}
        lat = self.latency_for(method)
        return {"checkpoint": checkpoint, "untrained": self.untrained, "latency_ms": lat,
                "asynchronous": self.asynchronous and lat is not None,
                "align_async": self.align_async and lat is not None, "window": self.window,
                "num_steps": self.num_steps, "imagination": self.imagination,
                "codec_dir": self.codec_dir, "vision_dir": self.vision_dir}


def checkpoint_digest(checkpoint) -> str | None:
    """SHA-256 of a checkpoint's config.json, which names its weights' digest (``weights_sha256``, checked
    when they load): what the checkpoint holds. None without one, or for a config that predates that field."""
    import hashlib
    cfg = Path(checkpoint) / "config.json" if checkpoint is not None else None
    try:
        if cfg is None or "weights_sha256" not in json.loads(cfg.read_text()):
            return None
    except (OSError, ValueError):  # missing or unreadable: the rollout's load names the file
        return None
    return hashlib.sha256(cfg.read_bytes()).hexdigest()


def run_settings(policy: dict, time_step_s: float) -> dict:
    """The settings a rollout ran under, as asked (a checkpoint path made absolute, and the digest of what
    it holds): a rerun into the same folder must ask the same, or it would mix records of different runs."""
    from rwam_drake.scenario import PHYSICS_VERSION
    out = dict(policy, time_step_s=float(time_step_s), physics=PHYSICS_VERSION)
    for key in ("checkpoint", "codec_dir", "vision_dir"):
        if out.get(key) is not None:
            out[key] = str(Path(out[key]).resolve())
    if "checkpoint" in out:
        out["checkpoint_sha256"] = checkpoint_digest(out["checkpoint"])
    return out


# settings records kept that no run asks any more, at the value they always had then
RETIRED_SETTINGS = {"noise_scale": 1.0}
# settings added since records began, at the value every record without them ran with
ADDED_SETTINGS = {"imagination": "carried", "codec_dir": None, "vision_dir": None, "physics": 1}


def mismatched_setting(record: dict, asked: dict):
    """The first setting in which a stored rollout record differs from ``asked`` (``run_settings``), as
    (field, recorded, asked), or None. A record kept without its settings (before they were recorded)
    matches nothing: ("settings", "not recorded", "recorded")."""
    have = record.get("settings")
    if have is None:
        return "settings", "not recorded", "recorded"
    have = {**{k: v for k, v in ADDED_SETTINGS.items() if k in asked},
            **{k: v for k, v in have.items() if not (k in RETIRED_SETTINGS and v == RETIRED_SETTINGS[k])}}
    asked = dict(asked)
    if have.get("checkpoint_sha256") and asked.get("checkpoint_sha256"):
        # the same weights from another checkout resume; other weights at the same path do not
        have, asked = ({k: v for k, v in d.items() if k != "checkpoint"} for d in (have, asked))
    elif "checkpoint_sha256" not in have:  # a record from before digests: its path must match
        asked.pop("checkpoint_sha256", None)
    for name in sorted(set(have) | set(asked)):
        if have.get(name) != asked.get(name):
            return name, have.get(name), asked.get(name)
    return None


def rollout(out: str, method: str, task: str, seed: int, policy: dict, video: bool, time_step_s: float,
            threads: int) -> dict:
    """One closed-loop episode; its record is written to ``out/rollouts/`` (and its video if asked).
    ``policy``: ``EvalConfig.policy_fields``, a plain dict so that it pickles to a worker."""
    from rwam_drake.episode import run_episode
    from rwam_drake.io import atomic_write_json, code_version
    from rwam_drake.scenario import PolicyConfig, Scenario, WorldConfig, plant_config
    from rwam_drake.systems.camera import write_mp4
    from rwam_drake.wam import set_torch_threads
    set_torch_threads(threads)
    from rwam_drake.scenario import ExpertConfig
    cfg = PolicyConfig(method=method, **policy) if method != EXPERT else ExpertConfig()
    scenario = Scenario(task=task, seed=seed, commander=cfg,
                        world=WorldConfig(keep_frames=video, plant=plant_config(task, time_step_s)))
    ep = run_episode(scenario, progress=False)
    r = ep.result
    rec = {"method": method, "task": task, "seed": seed, "success": r.success, "end_reason": r.reason,
           "sim_s": r.sim_s, "wall_s": round(r.wall_s, 2), "realtime_factor": round(r.realtime_factor, 3),
           "replan_compute_ms": ep.digests.get("replan_compute_ms", []), "checkpoint": policy.get("checkpoint"),
           "untrained": policy.get("untrained", False), "latency_ms": policy.get("latency_ms"),
           "asynchronous": policy.get("asynchronous", False), "align_async": policy.get("align_async", False),
           "sim_error": r.sim_error, "progress": ep.world.task.progress(r.final_object_poses),
           "settings": run_settings(policy, time_step_s), "code_version": code_version()}
    if ep.world.policy is not None:  # the window and steps it sampled with (the checkpoint's or overridden)
        sampler = ep.world.policy.runtime.sampler
        rec.update(window=sampler.W, num_steps=sampler.N)
    if video and not r.success:
        write_mp4(Path(out) / "videos" / f"{method}_{task}_seed{seed:03d}.mp4", ep.world.recorder.frames(ep.context))
    atomic_write_json(Path(out) / "rollouts" / f"{method}_{task}_seed{seed:03d}.json", rec)
    return rec


def resolve_checkpoints(methods, given: dict, untrained: bool) -> dict:
    """method -> checkpoint directory for each learned method: the one given, else the shipped policy
    when it was trained for that method; a ValueError naming what is missing otherwise."""
    from rwam_drake.io import shipped_checkpoint_for
    if untrained:
        return {m: None for m in methods if m != EXPERT}
    out = {}
    for m in (m for m in methods if m != EXPERT):
        path = given.get(m) or shipped_checkpoint_for(m)
        if not (Path(path) / "config.json").is_file():
            raise ValueError(f"checkpoint {path!r} for {m}: not a checkpoint directory (config.json missing)")
        out[m] = str(path)
    return out


def denoiser_evals(checkpoint, window: int | None = None, num_steps: int | None = None) -> dict | None:
    """Denoiser evaluations per cycle of a checkpoint's method: {"init", "steady"} (None: no checkpoint),
    at its own W and N or at those given (``WamPolicy``'s rule)."""
    if checkpoint is None:
        return None
    from rwam_drake.wam.schedule import steps_for_window, steps_per_cycle
    cfg = json.loads((Path(checkpoint) / "config.json").read_text())["config"]
    N, W = int(cfg["num_steps"]), int(cfg["window"])
    if window is not None:
        W, N = window, steps_for_window(window, N) if num_steps is None else num_steps
    elif num_steps is not None:
        N = num_steps
    if cfg["method"] == "rolling":
        return {"init": steps_per_cycle(N, W, "init"), "steady": steps_per_cycle(N, W, "rolling")}
    return {"init": N, "steady": N}


def cycle_flops(checkpoint, window: int | None = None, num_steps: int | None = None) -> int | None:
    """Analytic FLOPs of one steady replanning cycle (``wam.flops.flops_per_cycle``) at the W and N sampled
    (``denoiser_evals``' rule); None without a checkpoint."""
    if checkpoint is None:
        return None
    from rwam_drake.wam.config import WamConfig
    from rwam_drake.wam.flops import flops_per_cycle
    cfg = WamConfig.from_dict(json.loads((Path(checkpoint) / "config.json").read_text())["config"])
    evals = denoiser_evals(checkpoint, window, num_steps)
    W = (window or cfg.window) if cfg.method == "rolling" else 1
    return flops_per_cycle(cfg, cfg.method, W, evals["init"])[1]


@dataclass
class Summary:
    """What an evaluation measured: ``methods`` (``stats.summarize``: per method, per task), the
    rollout ``records``, the denoiser evaluations and FLOPs per cycle, and the machine caption."""
    config: EvalConfig
    checkpoints: dict
    seeds: list
    methods: dict
    records: list
    evals: dict
    flops: dict
    caption: str

    def to_json(self) -> dict:
        c = self.config
        return {"rollouts_per_task": len(self.seeds), "seed_set": c.seeds, "seeds": self.seeds,
                "checkpoints": self.checkpoints,
                "untrained": c.untrained, "latency_ms": c.latency, "asynchronous": c.asynchronous,
                "align_async": c.align_async, "window": c.window, "num_steps": c.num_steps,
                "denoiser_evals_per_cycle": self.evals, "flops_per_cycle": self.flops,
                "machine": self.caption, "code_versions": code_versions(self.records), "summary": self.methods,
                "rollouts": self.records}


def code_versions(records: list) -> list:
    """The commits the records were run at: a resumed evaluation may span several (each listed, never hidden)."""
    return sorted({r.get("code_version") or "not recorded" for r in records})


def _record_path(out: Path, m: str, t: str, s: int) -> Path:
    return out / "rollouts" / f"{m}_{t}_seed{s:03d}.json"


def _jobs(cfg: EvalConfig, ckpts: dict, out: Path, plan) -> list[tuple]:
    """The rollouts still to run, after checking every finished one against this run's settings."""
    from rwam_drake.scenario import plant_config
    todo = []
    for m, t, s in plan:
        step = plant_config(t, cfg.time_step_s).time_step  # each task's own, unless asked
        job = (str(out), m, t, s, cfg.policy_fields(m, ckpts.get(m)), cfg.video > 0, step, cfg.threads)
        path = _record_path(out, m, t, s)
        if not path.exists():
            todo.append(job)
            continue
        bad = mismatched_setting(json.loads(path.read_text()), run_settings(job[4], step))
        if bad:
            raise SettingsMismatch(f"{path} was run with {bad[0]}={bad[1]!r}, this run asks {bad[0]}={bad[2]!r}: "
                                   f"give another output folder, or the same settings to resume")
    return todo


def machine() -> str:
    """The CPU this evaluation ran on and its core count, for the table's caption."""
    from rwam_drake.io import cpu_name
    return f"{cpu_name()}, {os.cpu_count()} cores"


def execution_caption(latency, asynchronous: bool, aligned: bool = False) -> str:
    """What the robot waited for in a latency-aware evaluation, in words (empty when it waited for nothing)."""
    if latency is None:
        return ""
    if latency == "paper":
        what = ("each method's A100 latency in the paper's efficiency figure ("
                + ", ".join(f"{m} {ms:g} ms" for m, ms in PAPER_LATENCY_MS.items()) + ")")
    else:
        what = "its own measured compute time" if latency == "measured" else f"{latency:g} ms"
    how = ("asynchronous: each cycle starts early so that its chunk is ready when the current one is used up"
           if asynchronous else "blocking: the robot holds its last command until the chunk is ready")
    how += "; each such chunk starts at the action meant for its moment (--async-align)" if aligned else ""
    return f" Execution is latency-aware: each chunk takes effect after {what}; {how}."


def evaluate(cfg: EvalConfig) -> Summary | None:
    """Run (or resume) every rollout of ``cfg``, write ``results.json`` / ``.md`` / ``latency.png`` into
    ``cfg.out`` and return the ``Summary``. ValueError (``SettingsMismatch`` among them) for a config
    that cannot run, before any rollout. With ``cfg.shard`` (I, N) only that shard's rollouts run; the
    results are written (and returned) once every rollout's record is there, else None."""
    from rwam_drake.workers import run_jobs
    from rwam_drake.io import atomic_write_json, atomic_write_text, progress_bar
    from rwam_drake.reports import eval_markdown, paper_table, plot_latency
    cfg.validate()
    ckpts = resolve_checkpoints(cfg.methods, cfg.checkpoints, cfg.untrained)
    from rwam_drake.policy import check_frozen_parts
    for path in ckpts.values():  # before any rollout: the codec and frame encoder its policy was trained with
        if path is not None:
            check_frozen_parts(path, json.loads((Path(path) / "config.json").read_text()).get("extra", {}),
                               cfg.codec_dir, cfg.vision_dir)
    out = Path(cfg.out)
    seeds = cfg.seed_list()
    plan = [(m, t, s) for m in cfg.methods for t in cfg.tasks for s in seeds]
    todo = _jobs(cfg, ckpts, out, plan)
    shard_i, shard_n = cfg.shard
    mine = {job for k, job in enumerate(plan) if k % shard_n == shard_i}
    todo = [job for job in todo if tuple(job[1:4]) in mine]
    from rwam_drake.tasks import TASKS  # longest episodes first: the workers then end on short ones, together
    todo.sort(key=lambda job: -TASKS[job[2]].time_limit_s)
    (out / "rollouts").mkdir(parents=True, exist_ok=True)
    print(f"[evaluate] {len(plan)} rollouts ({len(plan) - len(todo)} already done"
          f"{'' if shard_n == 1 else f' or in other shards; this is shard {shard_i}/{shard_n}'}) -> {out}", flush=True)
    bar = progress_bar(cfg.progress, total=len(todo), unit="rollout", desc="evaluate")
    t0 = time.perf_counter()

    def report(rec):
        bar.update(1)
        bar.write(f"[evaluate] {rec['method']} {rec['task']} seed {rec['seed']}: success={rec['success']} "
                  f"reason={rec['end_reason']} sim_s={rec['sim_s']:.1f} wall_s={rec['wall_s']:.0f}")
        sys.stdout.flush()

    run_jobs(rollout, todo, cfg.workers, report)
    bar.close()
    waiting = [job for job in plan if not _record_path(out, *job).exists()]
    if waiting:  # other shards' rollouts: the last shard to finish writes the results
        print(f"[evaluate] shard {shard_i}/{shard_n} done; {len(waiting)} of {len(plan)} rollouts are other shards' "
              f"(results.json is written by the shard that finds them all, or by a rerun without --shard)", flush=True)
        return None
    records = [json.loads(_record_path(out, *job).read_text()) for job in plan]
    for m in cfg.methods:  # keep the videos of the first N failures (in seed order) of each task
        for t in cfg.tasks:
            failed = [r["seed"] for r in records if (r["method"], r["task"]) == (m, t) and not r["success"]]
            for s in failed[cfg.video:]:
                (out / "videos" / f"{m}_{t}_seed{s:03d}.mp4").unlink(missing_ok=True)
    workers = cfg.workers or 1
    caption = (f"Ran on {machine()}, {workers} worker{'s' if workers > 1 else ''} of {cfg.threads or 1} torch "
               f"thread(s); latency is each cycle's compute (ms), FLOPs are analytic (`wam.flops.flops_per_cycle`)."
               + execution_caption(cfg.latency, cfg.asynchronous, cfg.align_async))
    if len(versions := code_versions(records)) > 1:  # a resume from another checkout: said, not refused
        caption += f" The records come from {len(versions)} code versions: {', '.join(versions)}."
    summary = Summary(cfg, ckpts, seeds, stats.summarize(records, cfg.methods, cfg.tasks), records,
                      {m: denoiser_evals(ckpts.get(m), cfg.window, cfg.num_steps) for m in cfg.methods},
                      {m: cycle_flops(ckpts.get(m), cfg.window, cfg.num_steps) for m in cfg.methods}, caption)
    atomic_write_json(out / "results.json", summary.to_json())
    table = eval_markdown(summary.methods)
    atomic_write_text(out / "results.md", table + "\n" + paper_table(summary.methods, summary.evals, summary.flops,
                                                                     caption))
    plot_latency(records, cfg.methods, out / "latency.png")
    print(table + f"[evaluate] {len(todo)} rollouts in {time.perf_counter() - t0:.0f} s", flush=True)
    return summary


def rolling_meta(run) -> dict:
    """A Rolling-WAM checkpoint's config.json (the ablations are of Rolling-WAM); a ValueError naming the
    file or the field otherwise."""
    cfg_path = Path(run) / "config.json"
    if not cfg_path.is_file():
        raise ValueError(f"not a checkpoint directory ({cfg_path} missing)")
    meta = json.loads(cfg_path.read_text())
    if meta["config"]["method"] != "rolling":
        raise ValueError(f"config field 'method' is {meta['config']['method']!r}; the ablations are of Rolling-WAM")
    return meta


def trained_windows(meta: dict) -> list[int]:
    """The windows a checkpoint was trained with (``train --windows``), else its one W."""
    return meta.get("extra", {}).get("train_windows") or [meta["config"]["window"]]


def window_sweep(cfg: EvalConfig, windows, budget: int, runs: Path, out: Path) -> dict:
    """The paper's window ablation: Rolling-WAM (``cfg.checkpoints["rolling"]`` or the shipped policy)
    evaluated with ``cfg``'s settings at every W (into ``runs/W{W}``, resumable), sampling
    N = W floor(budget / W) steps per chunk; writes ``out/window_ablation.json`` and ``.png``."""
    from rwam_drake.io import atomic_write_json
    from rwam_drake.reports import plot_sweep
    from rwam_drake.wam.schedule import steps_for_window
    checkpoint = resolve_checkpoints(("rolling",), cfg.checkpoints, False)["rolling"]
    rows = []
    for W in windows:
        N = steps_for_window(W, budget)
        print(f"[ablate_window] W={W}, N={N}", flush=True)
        res = evaluate(replace(cfg, methods=("rolling",), checkpoints={"rolling": checkpoint}, window=W,
                               num_steps=N, out=str(runs / f"W{W}"))).to_json()
        rows.append({"W": W, "num_steps": res["rollouts"][0].get("num_steps") if res["rollouts"] else None,
                     **stats.evaluation_row(res)})
    meta = json.loads((Path(checkpoint) / "config.json").read_text())
    summary = {"budget": budget, "windows": rows, "checkpoint": checkpoint, "trained_windows": trained_windows(meta)}
    atomic_write_json(Path(out) / "window_ablation.json", summary)
    plotted = plot_sweep(summary, Path(out) / "window_ablation.png")
    for r in rows:
        print(f"[ablate_window] W={r['W']} N={r['num_steps']}: success {stats.pct(r['success_rate'])} "
              f"{stats.ci(r['success_ci95'])}, steady replan {r['median_steady_replan_ms']:.1f} ms", flush=True)
    print(f"[ablate_window] wrote {out}/window_ablation.json{', window_ablation.png' if plotted else ''}")
    return summary
