"""Train a World Action Model on demonstrations:
``python -m rwam_drake.train --data DIR --method {rolling,joint,fast} --out RUN [--steps N] [--batch B]``.

The paper's recipe: AdamW (lr 1e-4, weight decay 1e-2), 5% linear warm-up then cosine decay, the
initialization / rolling modes drawn with probability 0.2 / 0.8, lambda_v = lambda_a = 1, the shifted
schedule with rho = 5 (``WamConfig`` holds these). Frames are encoded once by the frozen frame encoder
(``weights/vision``); actions and states are standardized with the dataset's statistics.

``--ema DECAY`` keeps an exponential moving average of the weights (decay warmed up as
min(DECAY, (1 + step) / (10 + step))); the written model is then the average, which samples with less
spread than the last iterate. ``--snapshot-every N`` also writes the model every N steps to
``RUN/snapshots/step_NNNNNN`` (a full checkpoint directory, e.g. for ``offline_eval`` during a run).

Every batch and every noise draw comes from a generator seeded by (seed, rank, step), so a run resumed
from its last checkpoint (``RUN/trainer_state.pt``, written atomically every ``--ckpt-every`` steps)
reaches the same weights as an uninterrupted one. ``--init-from RUN`` fine-tunes: the model starts from
RUN's weights and normalization (same architecture and frame encoder) with a fresh optimizer and schedule.
``--object-aux WEIGHT`` (beyond the paper) adds a training-only loss: a linear head on the action tokens
predicts the episode's initial object layout, recorded beside the collection (``windows.object_targets``);
the head is not part of the written model. ``--task-weights equal|TASK=W,...`` draws each task in
proportion to its weight (its frames uniformly) instead of uniformly over all frames. Under ``torchrun --nproc_per_node N`` it trains with
DistributedDataParallel (gloo on CPU, NCCL on GPUs); each rank draws its own batches.

Writes ``RUN/model.safetensors`` + ``RUN/config.json`` (the model config, the normalization, a digest of
the dataset, the seed, the code version: what ``simulate --checkpoint RUN`` needs), ``RUN/train_log.jsonl``
and ``RUN/loss.png``."""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import rwam_drake  # noqa: F401
from rwam_drake.cli import add_smooth_actions_arg, add_threads_arg, set_threads, window_set

SIZES = {
    # the default: what trains in about an hour on 2 CPU cores (README)
    "small": dict(depth=4, heads=4, video_width=128, action_width=64),
    "tiny": None,  # WamConfig.tiny(): tests and smoke runs
}


def code_version() -> str:
    from rwam_drake.io import REPO_ROOT
    try:
        rev = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO_ROOT, capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=REPO_ROOT,
                               capture_output=True, text=True, check=True).stdout.strip()
        return rev + ("-dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        from rwam_drake import __version__
        return f"rwam_drake {__version__} (no git)"


def lr_at(step: int, steps: int, lr: float, warmup_frac: float = 0.05) -> float:
    """5% linear warm-up, then cosine decay to 0."""
    warm = max(1, int(round(warmup_frac * steps)))
    if step < warm:
        return lr * (step + 1) / warm
    return lr * 0.5 * (1.0 + math.cos(math.pi * min(1.0, (step - warm) / max(1, steps - warm))))


def step_generator(seed: int, rank: int, step: int):
    from rwam_drake.wam.sampler import cycle_generator
    return cycle_generator(seed * 1009 + rank, step)  # a stateless, well-mixed stream per (seed, rank, step)


def window_for_step(windows: tuple[int, ...], seed: int, step: int) -> int:
    """The window size of one training step: the same on every rank (DDP replicas stay in step) and a
    pure function of (seed, step), so a resumed run draws what an uninterrupted one did."""
    from rwam_drake.wam.sampler import cycle_generator
    import torch
    g = cycle_generator(seed * 1009 + 104729, step)  # apart from every rank's batch stream
    return windows[int(torch.randint(len(windows), (1,), generator=g))]


def task_weights_arg(text: str) -> dict[str, float] | str:
    """``--task-weights``: "equal" or "TASK=W,TASK=W,..." with every W > 0 (argparse ``type=``)."""
    if text == "equal":
        return text
    out = {}
    for part in text.split(","):
        name, _, w = part.partition("=")
        try:
            out[name.strip()] = float(w)
        except ValueError:
            raise argparse.ArgumentTypeError(f"--task-weights {text!r}: expected 'equal' or TASK=W,TASK=W,... "
                                             f"({part!r} has no number after '=')") from None
        if not out[name.strip()] > 0 or not name.strip():
            raise argparse.ArgumentTypeError(f"--task-weights {text!r}: every TASK=W needs a task name and W > 0")
    return out


def model_config(method: str, size: str, data_cfg: dict):
    from rwam_drake.wam import WamConfig
    base = WamConfig.tiny(**data_cfg) if SIZES[size] is None else WamConfig(**{**SIZES[size], **data_cfg})
    return base.replace(method=method)


def setup_distributed():
    """(rank, world size, device); initializes torch.distributed under torchrun."""
    import torch
    import torch.distributed as dist
    if "RANK" not in os.environ:
        return 0, 1, torch.device("cpu")
    cuda = torch.cuda.is_available()
    dist.init_process_group("nccl" if cuda else "gloo")
    rank = dist.get_rank()
    device = torch.device("cuda", int(os.environ.get("LOCAL_RANK", 0))) if cuda else torch.device("cpu")
    if cuda:
        torch.cuda.set_device(device)
    return rank, dist.get_world_size(), device


def ema_decay_at(step: int, decay: float) -> float:
    """The averaging weight at ``step`` (0-based): short memory while the weights move fast early on."""
    return min(decay, (1.0 + step) / (10.0 + step))


def update_ema(ema, model, decay: float) -> None:
    import torch
    with torch.no_grad():
        for e, p in zip(ema.parameters(), model.parameters()):
            e.lerp_(p.detach(), 1.0 - decay)
        for e, b in zip(ema.buffers(), model.buffers()):
            e.copy_(b)


def save_trainer_state(run: Path, model, opt, step: int, ema=None, object_head=None) -> None:
    import torch
    from rwam_drake.io import atomic_write
    state = {"model": model.state_dict(), "optimizer": opt.state_dict(), "step": step}
    if ema is not None:
        state["ema"] = ema.state_dict()
    if object_head is not None:
        state["object_head"] = object_head.state_dict()
    atomic_write(run / "trainer_state.pt", lambda tmp: torch.save(state, tmp), suffix=".pt")


def initial_weights(run, cfg, vision_key: str) -> dict:
    """What ``--init-from RUN`` starts from: the run's published weights and normalization, after checking
    that its architecture (every ``WamConfig.ARCH_FIELDS``) and frame encoder are this run's. The new run
    keeps the old normalization, so the weights see inputs scaled as they were trained on."""
    import hashlib

    from rwam_drake.wam.checkpoint import load_checkpoint
    from rwam_drake.windows import Normalization
    model, _, extra = load_checkpoint(run, expected_config=cfg)
    if extra.get("vision_sha256") not in (None, vision_key):
        raise ValueError(f"it was trained on another frame encoder (vision_sha256 {extra['vision_sha256'][:12]}..., "
                         f"this run's {vision_key[:12]}...)")
    if "normalization" not in extra:
        raise ValueError("its config.json has no 'normalization' (extra.normalization)")
    weights = Path(run) / "model.safetensors"
    return {"state_dict": model.state_dict(),
            "norm": Normalization.from_dict(extra["normalization"], source=f"{run}/config.json"),
            "provenance": {"path": str(run), "trained_steps": extra.get("trained_steps"),
                           "sha256": hashlib.sha256(weights.read_bytes()).hexdigest(),
                           "recipe": extra.get("recipe")}}


def plot_losses(log_path: Path, out: Path) -> bool:
    from rwam_drake.io import pyplot, save_figure
    plt = pyplot()
    if plt is None:
        return False
    rows = [json.loads(line) for line in log_path.read_text().splitlines() if line.strip()]
    fig, ax = plt.subplots(figsize=(6, 3.2))
    for key in ("loss_video", "loss_action", "loss_object"):
        if rows and key in rows[0]:
            ax.plot([r["step"] for r in rows], [r[key] for r in rows], label=key.replace("loss_", ""))
    ax.set_yscale("log"); ax.set_xlabel("step"); ax.set_ylabel("flow-matching loss"); ax.legend()
    ax.set_title(f"{out.parent.name}: training losses")
    fig.tight_layout()
    save_figure(fig, out)
    return True


def main(argv=None) -> int:
    from rwam_drake.wam.config import METHODS
    p = argparse.ArgumentParser(prog="python -m rwam_drake.train", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", required=True, nargs="+", metavar="DIR",
                   help="LeRobotDataset v3.0 directories of G1 demonstrations (several are trained on together); "
                        "DIR@TASK[,TASK...] takes only those tasks' episodes from DIR")
    p.add_argument("--method", required=True, choices=METHODS)
    p.add_argument("--out", required=True, help="run directory (an existing one is resumed)")
    p.add_argument("--size", default="small", choices=sorted(SIZES))
    p.add_argument("--action-width", type=int, default=None,
                   help="width of the action expert (default: the size's; WamConfig.action_width)")
    p.add_argument("--chunk-len", type=int, default=None, metavar="K",
                   help="actions per chunk (default: the size's, the paper's K = 16 for --size small). The policy "
                        "replans once per chunk: K = 8 replans every 0.8 s instead of 1.6 s")
    p.add_argument("--steps", type=int, default=6000)
    p.add_argument("--batch", type=int, default=32, help="samples per step and rank")
    p.add_argument("--lr", type=float, default=1e-4)
    p.add_argument("--weight-decay", type=float, default=1e-2)
    add_smooth_actions_arg(p, "train on the centred N-frame moving average of the motion-latent labels (odd; 1 = as recorded)")
    p.add_argument("--state-adaln", action="store_true",
                   help="also condition every token's adaLN on a state embedding (WamConfig.state_adaln)")
    p.add_argument("--windows", type=window_set, default=None, metavar="W1-W2|W,W,...",
                   help="rolling only: draw the window size W per step from these (e.g. 1-8), one model for every W "
                        "chosen at run time (evaluate --window); the checkpoint's default W stays the config's")
    p.add_argument("--recorded-labels", action="store_true",
                   help="in perturbed (DART) episodes train every step on the recorded corrective label, not the "
                        "correction then the expert's on-plan actions (windows.chunk_labels)")
    p.add_argument("--command-state", action="store_true",
                   help="condition on the decoder's body command too (a 72-d state: the joints and the command's "
                        "lead over them; needs data with observation.command)")
    p.add_argument("--action-space", default="latent", choices=("latent", "joint_targets"),
                   help="what the action head predicts: the 78-d action (latent, the paper's) or, beyond the paper, "
                        "the decoder's body targets 0.1 s ahead and the hand commands (joint_targets, 43-d; needs "
                        "data with observation.command; the policy encodes them into the latent every 0.1 s)")
    p.add_argument("--a2a", action="store_true",
                   help="ablation: action tokens attend across chunks (WamConfig.a2a_bidirectional)")
    p.add_argument("--noise-mix", default="none", choices=("none", "constant", "random"),
                   help="ablation: replace a share of rolling-mode noise profiles (WamConfig.noise_mix)")
    p.add_argument("--noise-mix-p", type=float, default=0.0, help="that share, e.g. 0.2 or 0.5 (WamConfig.noise_mix_p)")
    p.add_argument("--object-aux", type=float, default=0.0, metavar="WEIGHT",
                   help="beyond the paper: add WEIGHT x the error of a training-only head that reads the episode's initial "
                        "object layout from the action tokens (needs collect's object records; 0 = off)")
    p.add_argument("--task-weights", type=task_weights_arg, default=None, metavar="equal|TASK=W,...",
                   help="draw each task's samples in proportion to W (its frames uniformly), whatever its share of "
                        "the frames: 'equal' gives every task the same share (default: uniform over all frames)")
    p.add_argument("--ema", type=float, default=0.0, metavar="DECAY",
                   help="write the exponential moving average of the weights with this decay, e.g. 0.999 (0 = off)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--ckpt-every", type=int, default=500)
    p.add_argument("--log-every", type=int, default=10)
    p.add_argument("--snapshot-every", type=int, default=0,
                   help="also write the model to RUN/snapshots/step_NNNNNN every this many steps (0 = never)")
    p.add_argument("--vision", default=None, help="frame-encoder directory (default: weights/vision)")
    p.add_argument("--init-from", default=None, metavar="RUN",
                   help="fine-tune: start from this trained run's weights (same architecture, frame encoder and "
                        "normalization; a fresh optimizer, warm-up and cosine schedule over --steps)")
    p.add_argument("--stop-after", type=int, default=None, help="stop (as if interrupted) after this step (tests)")
    p.add_argument("--no-progress", action="store_true")
    add_threads_arg(p)
    args = p.parse_args(argv)
    if args.steps < 1 or args.batch < 1:
        p.error("--steps and --batch must be >= 1")
    if args.object_aux < 0:
        p.error(f"--object-aux must be >= 0, got {args.object_aux}")
    if not 0.0 <= args.ema < 1.0:
        p.error(f"--ema must lie in [0, 1), got {args.ema}")
    if args.snapshot_every < 0 or (args.action_width is not None and args.action_width < 1):
        p.error("--snapshot-every must be >= 0 and --action-width >= 1")
    if args.chunk_len is not None and args.chunk_len < 1:
        p.error(f"--chunk-len must be >= 1, got {args.chunk_len}")
    if args.action_space == "joint_targets" and args.smooth_actions != 1:
        p.error(f"--smooth-actions {args.smooth_actions} applies to --action-space latent only (joint targets "
                f"carry no quantization dither)")

    import hashlib

    import torch
    from rwam_drake import dataset
    from rwam_drake.io import atomic_write_text, progress_bar
    from rwam_drake.vision import load_vision, vision_weights_digest
    from rwam_drake.wam import MoTDenoiser, ObjectPositionHead, flow_matching_loss, save_checkpoint
    from rwam_drake.windows import WindowData, dataset_digest, frame_latents, object_targets
    set_threads(args.threads)
    rank, world, device = setup_distributed()
    run = Path(args.out)
    run.mkdir(parents=True, exist_ok=True)

    try:
        specs = [dataset.split_data_spec(spec) for spec in args.data]
        per_root = [dataset.select_tasks(root, dataset.load_episodes(root), tasks) for root, tasks in specs]
    except (FileNotFoundError, ValueError) as e:
        p.error(f"--data: {e}")
    roots = [root for root, _ in specs]
    vision, _ = load_vision(args.vision)
    vision_key = vision_weights_digest(args.vision)
    episodes, latents, sources = [], [], []
    for (root, tasks), eps in zip(specs, per_root):
        episodes += eps
        latents += frame_latents(root, eps, vision, vision_key, progress=rank == 0 and not args.no_progress)
        sources.append({"path": str(root), "sha256": dataset_digest(root), "episodes": len(eps),
                        **({"tasks": list(tasks)} if tasks else {})})
    Tv, Dv = latents[0].shape[1:]
    shape = dict(video_tokens=int(Tv), video_dim=int(Dv), state_adaln=args.state_adaln, a2a_bidirectional=args.a2a,
                 noise_mix=args.noise_mix, noise_mix_p=args.noise_mix_p)
    if args.action_width is not None:
        shape["action_width"] = args.action_width
    if args.chunk_len is not None:
        shape["chunk_len"] = args.chunk_len
    from rwam_drake import g1
    shape["action_space"], shape["action_dim"] = args.action_space, g1.action_size(args.action_space)
    if args.command_state:
        shape["state_dim"] = g1.COMMAND_STATE_DIM
    try:
        cfg = model_config(args.method, args.size, shape)
    except ValueError as e:
        p.error(str(e))
    W = cfg.window if args.method == "rolling" else 1  # the baselines denoise one chunk
    if args.windows is not None and args.method != "rolling":
        p.error("--windows applies to --method rolling only (the baselines denoise one chunk)")
    init = None
    if args.init_from is not None:
        try:
            init = initial_weights(args.init_from, cfg, vision_key)
        except (FileNotFoundError, ValueError) as e:
            p.error(f"--init-from {args.init_from}: {e}")
    objects = None
    if args.object_aux > 0:
        try:
            objects = object_targets(zip(roots, per_root))
        except ValueError as e:
            p.error(f"--object-aux: {e}")
    try:
        data = WindowData(episodes, latents, cfg.chunk_len, W if args.windows is None else max(args.windows),
                          cfg.text_vocab, cfg.text_len, norm=None if init is None else init["norm"],
                          smooth_actions=args.smooth_actions,
                          on_plan_labels=not args.recorded_labels, command_state=args.command_state, objects=objects,
                          action_space=args.action_space)
    except ValueError as e:
        p.error(f"--data {' '.join(map(str, args.data))}: {e}")

    frames = data.frames_per_task()
    weights = ({t: 1.0 for t in frames} if args.task_weights == "equal" else args.task_weights)
    try:
        data.draw(1, torch.Generator(), weights)  # checks the names against the data's tasks
    except ValueError as e:
        p.error(f"--task-weights: {e}")
    if rank == 0:
        total_w = sum(weights.values()) if weights else None
        print("[train] tasks: " + ", ".join(
            f"{t} {n} frames ({100 * n / len(data):.0f}%" + ("" if weights is None else
                                                            f", drawn {100 * weights[t] / total_w:.0f}%") + ")"
            for t, n in frames.items()), flush=True)

    with torch.random.fork_rng():
        torch.manual_seed(args.seed)
        model = MoTDenoiser(cfg)
    if init is not None:  # before the EMA copy: the average starts from these weights too
        model.load_state_dict(init["state_dict"])
    trained = model  # what the loss calls: the denoiser, or the denoiser with its training-only object head
    if objects is not None:
        with torch.random.fork_rng():
            torch.manual_seed(args.seed + 1)
            trained = ObjectPositionHead(model, len(objects.targets[0]))
    trained.to(device)
    opt = torch.optim.AdamW(trained.parameters(), lr=args.lr, weight_decay=args.weight_decay)
    ema = None
    if args.ema > 0:
        import copy
        ema = copy.deepcopy(model).requires_grad_(False)
    published = ema if ema is not None else model  # what snapshots and the final checkpoint hold
    start = 0
    if (run / "trainer_state.pt").exists():
        state = torch.load(run / "trainer_state.pt", map_location=device, weights_only=False)
        model.load_state_dict(state["model"])
        if (objects is not None) != ("object_head" in state):
            p.error(f"{run}/trainer_state.pt was written {'with' if 'object_head' in state else 'without'} "
                    f"--object-aux; resume it the same way")
        if objects is not None:
            trained.head.load_state_dict(state["object_head"])
        opt.load_state_dict(state["optimizer"])
        if (ema is not None) != ("ema" in state):
            p.error(f"{run}/trainer_state.pt was written {'with' if 'ema' in state else 'without'} --ema; "
                    f"resume it the same way")
        if ema is not None:
            ema.load_state_dict(state["ema"])
        start = int(state["step"])
        if rank == 0:
            print(f"[train] resuming {run} at step {start}", flush=True)
    net = trained
    if world > 1:
        from torch.nn.parallel import DistributedDataParallel
        net = DistributedDataParallel(trained, device_ids=[device.index] if device.type == "cuda" else None)

    extra = {"method": args.method, "action_space": args.action_space, "window": W, "num_steps": cfg.num_steps, "chunk_len": cfg.chunk_len,
             "normalization": data.norm.to_dict(),
             "dataset": {"path": ",".join(map(str, args.data)), "episodes": len(episodes), "frames": len(data),
                         "sha256": sources[0]["sha256"] if len(sources) == 1 and "tasks" not in sources[0] else
                         hashlib.sha256("".join(s["sha256"] + "@".join(s.get("tasks", [])) for s in sources)
                                        .encode()).hexdigest(),
                         **({"sources": sources} if len(sources) > 1 or "tasks" in sources[0] else {})},
             "vision_sha256": vision_key, "seed": args.seed, "smooth_actions": args.smooth_actions, "ema": args.ema,
             "train_windows": None if args.windows is None else list(args.windows),
             "task_frames": frames, "task_weights": weights,
             "on_plan_labels": not args.recorded_labels and any(e.on_plan_actions is not None for e in episodes),
             "code_version": code_version(),
             **({"init_from": init["provenance"]} if init is not None else {}),
             **({"object_aux": {"weight": args.object_aux, "layout": objects.layout}} if objects is not None else {}),
             "recipe": {"optimizer": "AdamW", "lr": args.lr, "weight_decay": args.weight_decay, "warmup": 0.05,
                        "schedule": "cosine", "steps": args.steps, "batch_per_rank": args.batch, "ranks": world,
                        "beta": cfg.beta, "rho": cfg.rho, "lambda_video": cfg.lambda_video,
                        "lambda_action": cfg.lambda_action}}
    log = run / "train_log.jsonl"
    if start == 0 and rank == 0 and log.exists():
        log.unlink()
    bar = progress_bar(rank == 0 and not args.no_progress, total=args.steps, initial=start, desc="train", unit="step")
    t0 = time.perf_counter()
    model.train()
    end = args.steps if args.stop_after is None else min(args.steps, args.stop_after)
    for step in range(start, end):
        for group in opt.param_groups:
            group["lr"] = lr_at(step, args.steps, args.lr)
        gen = step_generator(args.seed, rank, step)
        idx = data.draw(args.batch, gen, weights)
        w_step = None if args.windows is None else window_for_step(args.windows, args.seed, step)
        batch = {k: v.to(device) for k, v in data.batch(idx.tolist(), w_step).items()}
        loss, stats = flow_matching_loss(net, batch, gen, cfg, object_weight=args.object_aux)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        if ema is not None:
            update_ema(ema, model, ema_decay_at(step, args.ema))
        done = step + 1
        if rank == 0:
            bar.update(1)
            if done % args.log_every == 0 or done == args.steps:
                row = {"step": done, "lr": opt.param_groups[0]["lr"], **{k: float(v) for k, v in stats.items()},
                       "wall_s": round(time.perf_counter() - t0, 2)}
                bar.set_postfix(video=f"{row['loss_video']:.3f}", action=f"{row['loss_action']:.3f}",
                                **({"object": f"{row['loss_object']:.3f}"} if "loss_object" in row else {}))
                with open(log, "a") as f:
                    f.write(json.dumps(row) + "\n")
            if done % args.ckpt_every == 0 or done == end:
                save_trainer_state(run, model, opt, done, ema, None if objects is None else trained.head)
            if args.snapshot_every and done % args.snapshot_every == 0 and done < args.steps:
                save_checkpoint(run / "snapshots" / f"step_{done:06d}", published, cfg, {**extra, "trained_steps": done})
    bar.close()
    if world > 1:
        import torch.distributed as dist
        dist.barrier()
        digest = hashlib.sha256(b"".join(v.detach().cpu().numpy().tobytes() for v in model.state_dict().values())).hexdigest()
        atomic_write_text(run / f"replica_{rank}.sha256", digest + "\n")
        dist.destroy_process_group()
    if rank == 0 and end == args.steps:
        save_checkpoint(run, published.cpu(), cfg, {**extra, "trained_steps": args.steps})
        plotted = plot_losses(log, run / "loss.png") if log.exists() else False
        print(f"[train] wrote {run}/model.safetensors, config.json{', loss.png' if plotted else ''} "
              f"({args.steps} steps, {time.perf_counter() - t0:.0f} s)", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
