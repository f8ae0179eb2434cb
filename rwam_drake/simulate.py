"""Run one episode: ``python -m rwam_drake.simulate --task plate_stack [--policy expert] [--seed S]
[--duration SECONDS] [--video out.mp4] [--meshcat] [--json out.json]``.

Learned policies: ``--policy {rolling,joint,fast} --checkpoint DIR [--latency {none,measured,FIXED_MS}]``;
without a checkpoint a learned policy runs only with ``--untrained`` (a seeded random initialisation,
and the output says so). ``--json`` then adds ``actions_sha256`` (the executed 78-d action log),
``final_state_sha256`` and the replanning latencies.

Shows simulated time advancing and ends with one line: task, seed, success, reason, simulated
seconds, wall seconds. Bad arguments exit with status 2 and list the valid choices."""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile

import rwam_drake  # noqa: F401  (sets LCM_DEFAULT_URL before pydrake loads)
from rwam_drake.cli import add_time_step_arg, positive_seconds

POLICIES = ("expert", "expert_latent", "rolling", "joint", "fast")


def _latency(value: str):
    if value in ("none", "measured"):
        return None if value == "none" else "measured"
    try:
        v = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected none, measured or a number of milliseconds, got {value!r}")
    if not v >= 0:
        raise argparse.ArgumentTypeError(f"expected a latency >= 0 ms, got {value!r}")
    return v / 1000.0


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
    p.add_argument("--duration", type=positive_seconds, default=None, help="stop after this many simulated seconds "
                   "(default: the task's time limit)")
    p.add_argument("--video", type=_writable, default=None, help="write the head-camera frames (10 Hz) as mp4")
    p.add_argument("--meshcat", action="store_true", help="serve a Meshcat view on 127.0.0.1")
    p.add_argument("--json", type=_writable, default=None, help="write the result (and real-time factor) as JSON")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--checkpoint", default=None, help="policy checkpoint directory (model.safetensors + config.json)")
    p.add_argument("--untrained", action="store_true", help="allow a learned policy without --checkpoint: "
                   "a randomly initialised (seeded) denoiser")
    p.add_argument("--latency", type=_latency, default=None, metavar="{none,measured,FIXED_MS}",
                   help="latency-aware execution: a new chunk takes effect after its compute time (default none)")
    p.add_argument("--instruction", default=None, help="instruction for a learned policy (default: the task's)")
    p.add_argument("--threads", type=int, default=1, help="torch threads for a learned policy (default 1)")
    add_time_step_arg(p)
    return p


def main(argv=None) -> int:
    parser = make_parser()
    args = parser.parse_args(argv)
    learned = args.policy not in ("expert", "expert_latent")
    if learned and args.checkpoint is None and not args.untrained:
        parser.error(f"--policy {args.policy} needs --checkpoint PATH (no trained policy is shipped yet); "
                     f"pass --untrained to run a randomly initialised policy")
    if not learned and (args.checkpoint or args.untrained or args.latency is not None):
        parser.error("--checkpoint/--untrained/--latency apply to learned policies (rolling, joint, fast) only")
    # expert_latent: the scripted expert acting through the motion-latent codec (encode -> SonicDecoder)
    if args.checkpoint is not None and not os.path.isdir(args.checkpoint):
        parser.error(f"--checkpoint {args.checkpoint!r}: no such directory")
    from rwam_drake.episode import run_episode
    from rwam_drake.systems.camera import write_mp4
    from rwam_drake.world import PolicyConfig, WorldConfig

    config = WorldConfig(keep_frames=args.video is not None, meshcat=args.meshcat, time_step_s=args.time_step_ms / 1000)
    policy_config = None
    if learned:
        policy_config = PolicyConfig(checkpoint=args.checkpoint, untrained=args.untrained and args.checkpoint is None,
                                     latency=args.latency, instruction=args.instruction, threads=args.threads)
        if policy_config.untrained:
            print(f"NOTE: --untrained: the {args.policy} policy is a randomly initialised denoiser "
                  f"(seed {args.seed}); its actions are not a trained behaviour", file=sys.stderr)
    try:
        result, world = run_episode(args.task, args.seed, args.policy, args.duration, config,
                                    progress=not args.no_progress, policy_config=policy_config)
    except (FileNotFoundError, ValueError) as e:  # bad checkpoint / instruction: a clear message, status 2
        print(f"error: {e}", file=sys.stderr)
        return 2
    if world.meshcat is not None:
        print(f"meshcat: {world.meshcat.web_url()}", file=sys.stderr)
    if args.video:
        write_mp4(args.video, world.recorder.frames)
    if args.json:
        payload = result.to_json()
        payload["time_step_ms"] = args.time_step_ms
        if "sim_error" in world.extras:
            payload["sim_error"] = world.extras["sim_error"]
        payload.update(world.extras["digests"])
        fd, tmp = tempfile.mkstemp(dir=os.path.dirname(os.path.abspath(args.json)))
        with os.fdopen(fd, "w") as f:
            json.dump(payload, f, indent=2)
        os.replace(tmp, args.json)
    line = result.line()
    if learned:
        d = world.extras["digests"]
        lat = d["replan_compute_ms"]
        line += (f" policy={args.policy}{' (UNTRAINED)' if d['untrained'] else ''} replans={len(lat)}"
                 f" median_replan_ms={sorted(lat)[len(lat) // 2] if lat else float('nan'):.1f}")
    print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
