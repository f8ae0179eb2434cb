"""Success rate and real-time factor of a task's scripted expert over seeded randomizations.

``python -m rwam_drake.expert_eval --task plate_stack --seeds 0-19 [--policy expert_latent] [--json out.json]`` runs the
episodes one after another (camera on at 10 Hz, as in data collection), prints a table, and writes
JSON with every episode's result."""
from __future__ import annotations

import argparse
import json
import os
import tempfile

import rwam_drake  # noqa: F401
from rwam_drake.cli import add_time_step_arg, parse_seeds


def main(argv=None) -> int:
    from rwam_drake.tasks import TASKS
    p = argparse.ArgumentParser(prog="python -m rwam_drake.expert_eval", description=__doc__)
    p.add_argument("--task", required=True, choices=sorted(TASKS))
    p.add_argument("--seeds", default="0-19", type=parse_seeds, help="e.g. 0-19 or 0,3,5-7")
    p.add_argument("--policy", default="expert", choices=("expert", "expert_latent"),
                   help="expert_latent: the expert acting through the motion-latent codec (encode -> decode)")
    p.add_argument("--json", default=None)
    add_time_step_arg(p)
    args = p.parse_args(argv)
    from rwam_drake.episode import run_episode
    from rwam_drake.world import WorldConfig

    rows = []
    for seed in args.seeds:
        result, _ = run_episode(args.task, seed, args.policy, config=WorldConfig(keep_frames=False, time_step_s=args.time_step_ms / 1000), progress=True)
        print(result.line(), f"rtf={result.realtime_factor:.2f}", flush=True)
        rows.append(result.to_json())
    n_ok = sum(r["success"] for r in rows)
    sim, wall = sum(r["sim_s"] for r in rows), sum(r["wall_s"] for r in rows)
    summary = {"task": args.task, "policy": args.policy, "time_step_ms": args.time_step_ms, "seeds": args.seeds, "successes": n_ok, "episodes": len(rows),
               "success_rate": n_ok / max(len(rows), 1), "realtime_factor": sim / max(wall, 1e-9),
               "reasons": {k: sum(r["reason"] == k for r in rows) for k in sorted({r["reason"] for r in rows})}}
    print(f"{args.task}: {n_ok}/{len(rows)} successes, real-time factor {summary['realtime_factor']:.2f}, "
          f"reasons {summary['reasons']}")
    if args.json:
        fd, tmp = tempfile.mkstemp(dir=os.path.dirname(os.path.abspath(args.json)) or ".")
        with os.fdopen(fd, "w") as f:
            json.dump({"summary": summary, "episodes": rows}, f, indent=2)
        os.replace(tmp, args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
