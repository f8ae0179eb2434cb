"""Pieces the command-line entry points share: seed lists, durations, latencies, the plant time step,
torch threads, the training options."""
from __future__ import annotations

import argparse


def parse_tasks(p: argparse.ArgumentParser, text: str, flag: str = "--tasks") -> tuple[str, ...]:
    """``all`` or comma-separated task names -> the tasks; a parser error naming the unknown ones."""
    from rwam_drake.tasks import TASKS
    tasks = tuple(TASKS) if text.strip() == "all" else tuple(t.strip() for t in text.split(",") if t.strip())
    unknown = [t for t in tasks if t not in TASKS]
    if unknown or not tasks:
        p.error(f"{flag}: unknown task(s) {unknown}; valid tasks: {', '.join(TASKS)} (or all)")
    return tasks


def parse_seeds(text: str) -> list[int]:
    """``"0-19"``, ``"0,3,5-7"`` or ``"4"`` -> a list of seeds (argparse ``type=``)."""
    out = []
    try:
        for part in text.split(","):
            a, _, b = part.strip().partition("-")
            out += list(range(int(a), int(b) + 1)) if b else [int(a)]
    except ValueError:
        raise argparse.ArgumentTypeError(f"seeds {text!r}: expected e.g. 0-19 or 0,3,5-7") from None
    return out


def seeds_text(seeds) -> str:
    """The inverse of ``parse_seeds``: ``[0, 1, 2, 5]`` -> ``"0-2,5"``."""
    parts, seeds = [], sorted(set(seeds))
    i = 0
    while i < len(seeds):
        j = i
        while j + 1 < len(seeds) and seeds[j + 1] == seeds[j] + 1:
            j += 1
        parts.append(str(seeds[i]) if i == j else f"{seeds[i]}-{seeds[j]}")
        i = j + 1
    return ",".join(parts)


def training_seeds(text: str) -> list[int]:
    """``parse_seeds`` for what a frozen part (codec, frame encoder) is trained or scored on: evaluation seeds
    (``dataset.EVAL_SEEDS``, 0-99) are refused, so no layout a policy is evaluated on has been seen by it."""
    from rwam_drake.dataset import EVAL_SEEDS
    seeds = parse_seeds(text)
    seen = [s for s in seeds if s in EVAL_SEEDS]
    if seen:
        raise argparse.ArgumentTypeError(
            f"seeds {text!r} include evaluation seeds {seen[0]}..{seen[-1]} ({len(seen)} of them; evaluation seeds are "
            f"{EVAL_SEEDS.start}-{EVAL_SEEDS.stop - 1}): train frozen parts on training seeds, 1000 and up")
    return seeds


def add_training_args(p: argparse.ArgumentParser, steps: int, batch: int, lr: float) -> None:
    """--steps, --batch, --lr, --seed, --threads (single-threaded by default: the weights reproduce bitwise)."""
    p.add_argument("--steps", type=int, default=steps)
    p.add_argument("--batch", type=int, default=batch)
    p.add_argument("--lr", type=float, default=lr)
    p.add_argument("--seed", type=seed_int, default=0)
    add_threads_arg(p)


def positive_seconds(text: str) -> float:
    """A duration in seconds > 0 (argparse ``type=``)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    if not 0 < v < float("inf"):
        raise argparse.ArgumentTypeError(f"expected a positive, finite number of seconds, got {text!r}")
    return v


def seed_int(text: str) -> int:
    """A seed: a whole number >= 0 (argparse ``type=``)."""
    try:
        v = int(text)
    except ValueError:
        v = -1
    if v < 0:
        raise argparse.ArgumentTypeError(f"expected a seed, a whole number >= 0, got {text!r}")
    return v


def time_step_ms(text: str) -> float:
    """A plant time step in milliseconds (argparse ``type=``), positive and at most 10 ms."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"time step {text!r}: expected milliseconds, e.g. 2 or 4") from None
    if not 0.0 < v <= 10.0:
        raise argparse.ArgumentTypeError(f"time step {text!r} ms: expected 0 < ms <= 10")
    return v


def latency_ms(text: str):
    """--latency (argparse ``type=``): ``none``, ``measured`` or milliseconds, the one convention
    (``rwam_drake.policy.parse_latency_ms``)."""
    from rwam_drake.policy import parse_latency_ms
    try:
        return parse_latency_ms(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def add_latency_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--latency", type=latency_ms, default=None, metavar="{none,measured,MS}",
                   help="latency-aware execution: a new chunk takes effect after its compute time "
                        "(measured, or fixed milliseconds; default none)")
    add_async_arg(p)


class _AsyncAligned(argparse.Action):
    """``--async-align``: asynchronous execution, each chunk started at the action meant for its moment."""

    def __call__(self, parser, namespace, values, option_string=None):
        namespace.asynchronous = namespace.align_async = True


def add_async_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--async", dest="asynchronous", action="store_true",
                   help="with --latency: start each cycle early so that its chunk is ready when the current one "
                        "is used up (no pauses; the chunk is planned from an older observation)")
    p.add_argument("--async-align", dest="align_async", action=_AsyncAligned, nargs=0, default=False,
                   help="--async, and start each such chunk at the action meant for the moment it takes effect "
                        "(skip those planned for the moments the current chunk ran out; beyond the paper)")


def noise_scale(text: str) -> float:
    """``--noise-scale``: a float in [0, 2] (argparse ``type=``)."""
    try:
        v = float(text)
    except ValueError:
        v = float("nan")
    if not 0.0 <= v <= 2.0:
        raise argparse.ArgumentTypeError(f"expected a number in [0, 2], got {text!r}")
    return v


def add_window_args(p: argparse.ArgumentParser) -> None:
    """``--window W`` / ``--num-steps N``: sample a learned policy with another window or step count than its
    checkpoint's default (the window-size ablation; ``PolicyConfig``)."""
    p.add_argument("--window", type=positive_int, default=None, metavar="W",
                   help="rolling window size at run time (default: the checkpoint's); alone it takes "
                        "N = W floor(N_checkpoint / W) denoising steps, the paper's rule")
    p.add_argument("--num-steps", type=positive_int, default=None, metavar="N",
                   help="total denoising steps per chunk at run time (a multiple of W for rolling)")


def add_threads_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--threads", type=int, default=1, help="torch intra-op threads (default 1: bitwise reproducible)")


def add_workers_arg(p: argparse.ArgumentParser, what: str) -> None:
    """``--workers N``: run the ``what`` (episodes, rollouts) in N spawned processes (``workers.run_jobs``)."""
    p.add_argument("--workers", type=positive_int, default=None, metavar="N",
                   help=f"run the {what} in worker processes, this many at a time, each process replaced after "
                        f"a few (default: all in this process)")


def add_frozen_parts_args(p: argparse.ArgumentParser) -> None:
    """``--codec`` / ``--vision``: the frozen parts a policy was trained with, when they are not the shipped ones
    (the runtime checks them against the checkpoint's digests and names the mismatch)."""
    p.add_argument("--codec", default=None, metavar="DIR",
                   help="the motion-latent codec the policies were trained with (default: weights/codec)")
    p.add_argument("--vision", default=None, metavar="DIR",
                   help="the frame encoder the policies were trained with (default: weights/vision)")


def set_threads(n: int) -> None:
    """Torch intra-op threads for this process (the entry points set them; library code never does)."""
    from rwam_drake.wam import set_torch_threads
    set_torch_threads(n)


def add_time_step_arg(p: argparse.ArgumentParser) -> None:
    """--time-step-ms (default None: each task's own step, ``Task.plant_time_step_s``)."""
    p.add_argument("--time-step-ms", type=time_step_ms, default=None,
                   help="plant (SAP) time step in ms (default: the task's, 10; bead_pour 5)")


def time_step_s(args) -> float | None:
    """``--time-step-ms`` in seconds, or None (each task's own step)."""
    return None if args.time_step_ms is None else args.time_step_ms / 1000


def window_set(text: str) -> tuple[int, ...]:
    """``--windows``: "1-8" or "3,5,7" -> sorted distinct window sizes >= 1 (argparse ``type=``)."""
    try:
        if "-" in text:
            lo, hi = (int(x) for x in text.split("-"))
            ws = tuple(range(lo, hi + 1))
        else:
            ws = tuple(sorted({int(x) for x in text.split(",") if x.strip()}))
    except ValueError:
        ws = ()
    if not ws or min(ws) < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: expected W1-W2 or W,W,... with every W >= 1")
    return ws


def odd_positive_int(text: str) -> int:
    """An odd whole number >= 1 (argparse ``type=``), e.g. a centred window length."""
    if not text.isdigit() or int(text) < 1 or int(text) % 2 == 0:
        raise argparse.ArgumentTypeError(f"{text!r}: expected an odd whole number >= 1")
    return int(text)


def add_smooth_actions_arg(p: argparse.ArgumentParser, help: str) -> None:
    """``--smooth-actions N``: the centred N-frame average of the motion-latent labels (``windows.smooth_latents``)."""
    p.add_argument("--smooth-actions", type=odd_positive_int, default=1, metavar="N", help=help)


def shard_arg(text: str) -> tuple[int, int]:
    """--shard I/N: this process takes every N-th item of the plan, starting at I (a cluster job array)."""
    try:
        i, n = (int(v) for v in text.split("/"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--shard {text!r}: expected I/N, e.g. 0/4") from None
    if not (n >= 1 and 0 <= i < n):
        raise argparse.ArgumentTypeError(f"--shard {text!r}: expected 0 <= I < N")
    return i, n


def positive_int(text: str) -> int:
    """A whole number >= 1 (argparse ``type=``)."""
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a whole number >= 1")
    return int(text)


def add_layout_scale_arg(p: argparse.ArgumentParser, help: str) -> None:
    """``--layout-scale S``: a factor in (0, MAX_LAYOUT_SCALE] for the objects' position jitter."""
    from rwam_drake.tasks.base import MAX_LAYOUT_SCALE

    def factor(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            v = -1.0
        if not 0.0 < v <= MAX_LAYOUT_SCALE:
            raise argparse.ArgumentTypeError(f"{text!r}: expected a factor in (0, {MAX_LAYOUT_SCALE}]")
        return v
    p.add_argument("--layout-scale", type=factor, default=1.0, metavar="S", help=help)


def shipped_checkpoint(p: argparse.ArgumentParser, method: str, hint: str = "pass --checkpoint") -> str:
    """The shipped weights/policy directory for a learned ``method`` without --checkpoint; a parser error
    naming what is shipped when it was trained for another method, or when none is."""
    from rwam_drake.io import shipped_checkpoint_for
    try:
        return shipped_checkpoint_for(method, hint)
    except ValueError as e:
        p.error(str(e))
