"""Closed-loop success of learned policies on the evaluation seeds:
``python -m rwam_drake.evaluate [--checkpoint DIR] [--seeds dev|test|A-B] [--rollouts 20] [--workers 2] --out DIR``.

A thin command over ``rwam_drake.evaluation.evaluate(EvalConfig)``. Each task runs the first ``--rollouts``
seeds of ``--seeds``: the development set 0-39 (the default; every choice is made on it), the test set
40-79 (run once per released model, at the end, never to choose), or evaluation seeds given; none is ever
collected, and ``results.json`` names the set. Each rollout's record lands in ``DIR/rollouts/`` as it finishes, so a rerun
resumes (one asking other settings is refused). ``DIR/results.json`` and ``DIR/results.md`` hold the
success per task and on average with Wilson 95% intervals, the end reasons, and a table in the shape of
the paper's G1 table (latency, denoiser evaluations and FLOPs per cycle beside rolling's, real-time
factor), captioned with the machine; ``DIR/latency.png`` plots the replanning latency.

``--methods`` takes rolling, joint, fast and ``expert`` (the scripted expert: the reference row).
``--checkpoint`` is a run directory for a single method, or METHOD=DIR once per method; the default is
the shipped ``weights/policy``. ``--latency`` makes execution latency-aware: ``measured``, milliseconds,
or ``paper`` (each method's A100 latency in the paper's efficiency figure: rolling 215, joint 978, fast
548 ms). ``--window-sweep 1-8`` adds the paper's window ablation for Rolling-WAM into
``DIR/window_sweep/``."""
from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import rwam_drake  # noqa: F401  (sets LCM_DEFAULT_URL before pydrake loads)
from rwam_drake.cli import (add_async_arg, add_frozen_parts_args, add_threads_arg, add_time_step_arg, add_window_args,
                            add_workers_arg, latency_ms, parse_tasks, positive_int, shard_arg, time_step_s, window_set)
from rwam_drake.evaluation import METHOD_CHOICES, PAPER_STEP_BUDGET

def evaluation_latency(text: str):
    """--latency: none, measured, milliseconds, or ``paper`` (``evaluation.PAPER_LATENCY_MS`` per method)."""
    return "paper" if text.strip().lower() == "paper" else latency_ms(text)


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m rwam_drake.evaluate", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tasks", default="all", help="comma-separated tasks, or all (the default)")
    p.add_argument("--methods", default="rolling", help=f"comma-separated, from {', '.join(METHOD_CHOICES)}")
    p.add_argument("--rollouts", type=int, default=20, help="rollouts per task: the first N seeds of --seeds (default 20)")
    p.add_argument("--seeds", default="dev", metavar="dev|test|A-B",
                   help="the seed set: dev (0-39, the default: every choice is made on it), test (40-79: run once per "
                        "released model, never to choose), or evaluation seeds such as 0-4 or 3,7 (within 0-99)")
    p.add_argument("--checkpoint", action="append", default=[], help="DIR, or METHOD=DIR (repeatable)")
    p.add_argument("--untrained", action="store_true", help="randomly initialised policies (a pipeline baseline)")
    p.add_argument("--out", required=True)
    add_workers_arg(p, "rollouts")
    p.add_argument("--video", type=int, default=0, metavar="N", help="keep videos of the first N failures per task")
    p.add_argument("--video-failures", action="store_true", help="keep a video of every failed rollout")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--latency", type=evaluation_latency, default=None, metavar="{none,measured,MS,paper}",
                   help="latency-aware execution: a new chunk takes effect after its compute time (measured), "
                        "a fixed time in ms, or each method's A100 latency in the paper (paper); default none")
    add_async_arg(p)
    add_window_args(p)
    p.add_argument("--window-sweep", type=window_set, default=None, metavar="W1-W2|W,W,...",
                   help="also run Rolling-WAM at each of these window sizes (DIR/window_ablation.png)")
    p.add_argument("--window-rollouts", type=positive_int, default=3, metavar="N",
                   help="rollouts per task and W for --window-sweep (default 3)")
    p.add_argument("--window-budget", type=positive_int, default=PAPER_STEP_BUDGET, metavar="N",
                   help=f"--window-sweep's denoising-step budget: N = W floor(budget / W) (default "
                        f"{PAPER_STEP_BUDGET}, the paper's)")
    p.add_argument("--imagination", choices=("carried", "still"), default="carried",
                   help="still: replace Rolling-WAM's carried video each cycle by the current frame's latent noised "
                        "to each chunk's level (how much the imagination informs the actions; compare the two "
                        "evaluations with experiments.compare)")
    add_frozen_parts_args(p)
    p.add_argument("--shard", type=shard_arg, default=(0, 1), metavar="I/N",
                   help="run only every N-th rollout of the plan, from the I-th (one job of a cluster array "
                        "sharing --out); the shard that finds every record written writes the results")
    add_threads_arg(p)
    add_time_step_arg(p)
    return p


def checkpoints_arg(p: argparse.ArgumentParser, values: list[str], methods: list[str]) -> dict:
    """--checkpoint DIR (one learned method) or METHOD=DIR (repeatable) -> {method: DIR}."""
    learned = [m for m in methods if m != "expert"]
    named = dict(v.split("=", 1) for v in values if "=" in v)
    plain = [v for v in values if "=" not in v]
    if plain and (len(plain) > 1 or len(learned) > 1):
        p.error("with several methods, give --checkpoint METHOD=DIR for each")
    return {m: named.get(m) or plain[0] for m in learned if named.get(m) or plain}


def config_from_args(p: argparse.ArgumentParser, args):
    from rwam_drake.evaluation import EvalConfig
    tasks = parse_tasks(p, args.tasks)
    methods = tuple(m.strip() for m in args.methods.split(",") if m.strip())
    if args.window_sweep and ("rolling" not in methods or args.untrained):
        p.error("--window-sweep is Rolling-WAM's ablation: it needs --methods with rolling and a trained checkpoint")
    if args.window_sweep and (args.window or args.num_steps):
        p.error("--window-sweep sets W and N at every point: drop --window / --num-steps")
    if args.window_sweep and args.shard != (0, 1):
        p.error("--window-sweep runs in one process: drop --shard")
    if args.untrained and args.checkpoint:
        p.error("--untrained and --checkpoint exclude each other")
    if args.seeds == "test":
        print("[evaluate] test seeds 40-79: run once per released model, at the end; never choose on them", flush=True)
    cfg = EvalConfig(out=args.out, tasks=tasks, methods=methods, rollouts=args.rollouts, seeds=args.seeds,
                     checkpoints=checkpoints_arg(p, args.checkpoint, list(methods)), untrained=args.untrained,
                     workers=args.workers, video=args.rollouts if args.video_failures else args.video,
                     latency=args.latency, asynchronous=args.asynchronous, align_async=args.align_async,
                     window=args.window, num_steps=args.num_steps, threads=args.threads,
                     time_step_s=time_step_s(args), progress=not args.no_progress, shard=args.shard,
                     imagination=args.imagination, codec_dir=args.codec, vision_dir=args.vision)
    try:
        return cfg.validate()
    except ValueError as e:
        p.error(str(e))


def main(argv=None) -> int:
    from rwam_drake import evaluation
    p = make_parser()
    args = p.parse_args(argv)
    cfg = config_from_args(p, args)
    try:
        evaluation.evaluate(cfg)
        if args.window_sweep:
            out = Path(args.out)
            evaluation.window_sweep(replace(cfg, methods=("rolling",), rollouts=args.window_rollouts, video=0),
                         args.window_sweep, args.window_budget, out / "window_sweep", out)
    except ValueError as e:  # a checkpoint that is missing, settings that differ from a resumed run's
        p.error(str(e))
    return 0


if __name__ == "__main__":
    sys.exit(main())
