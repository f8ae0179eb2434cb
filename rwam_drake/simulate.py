"""Run one episode: ``python -m rwam_drake.simulate --task plate_stack [--policy expert] [--seed S]
[--duration SECONDS] [--video out.mp4] [--meshcat] [--json out.json]``.

Shows simulated time advancing and ends with one line: task, seed, success, reason, simulated
seconds, wall seconds. Bad arguments exit with status 2 and list the valid choices."""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile

import rwam_drake  # noqa: F401  (sets LCM_DEFAULT_URL before pydrake loads)

POLICIES = ("expert",)


def _positive(value: str) -> float:
    try:
        v = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {value!r}")
    if not v > 0:
        raise argparse.ArgumentTypeError(f"expected a positive number of seconds, got {value!r}")
    return v


def _writable(path: str) -> str:
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        raise argparse.ArgumentTypeError(f"folder {parent!r} does not exist")
    return path


def make_parser() -> argparse.ArgumentParser:
    from rwam_drake.tasks import TASKS
    p = argparse.ArgumentParser(prog="python -m rwam_drake.simulate", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", required=True, choices=sorted(TASKS), help="which task scene")
    p.add_argument("--policy", default="expert", choices=POLICIES, help="who drives the robot (default: expert)")
    p.add_argument("--seed", type=int, default=0, help="scene randomization seed (default 0)")
    p.add_argument("--duration", type=_positive, default=None, help="stop after this many simulated seconds "
                   "(default: the task's time limit)")
    p.add_argument("--video", type=_writable, default=None, help="write the head-camera frames (10 Hz) as mp4")
    p.add_argument("--meshcat", action="store_true", help="serve a Meshcat view on 127.0.0.1")
    p.add_argument("--json", type=_writable, default=None, help="write the result (and real-time factor) as JSON")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def main(argv=None) -> int:
    args = make_parser().parse_args(argv)
    from rwam_drake.episode import run_episode
    from rwam_drake.systems.camera import write_mp4
    from rwam_drake.world import WorldConfig

    config = WorldConfig(keep_frames=args.video is not None, meshcat=args.meshcat)
    result, world = run_episode(args.task, args.seed, args.policy, args.duration, config,
                                progress=not args.no_progress)
    if world.meshcat is not None:
        print(f"meshcat: {world.meshcat.web_url()}", file=sys.stderr)
    if args.video:
        write_mp4(args.video, world.recorder.frames)
    if args.json:
        payload = result.to_json()
        if "sim_error" in world.extras:
            payload["sim_error"] = world.extras["sim_error"]
        fd, tmp = tempfile.mkstemp(dir=os.path.dirname(os.path.abspath(args.json)))
        with os.fdopen(fd, "w") as f:
            json.dump(payload, f, indent=2)
        os.replace(tmp, args.json)
    print(result.line())
    return 0


if __name__ == "__main__":
    sys.exit(main())
