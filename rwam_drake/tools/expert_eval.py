"""Success rate and real-time factor of a task's scripted expert over seeded randomizations.

``python -m rwam_drake.tools.expert_eval --task plate_stack --seeds 0-19 [--policy expert_latent] [--workers 2] [--json out.json]``
runs the episodes (camera on at 10 Hz, as in data collection), prints a line per episode and a summary,
and writes JSON with every episode's result, in seed order.

With ``--workers N`` the episodes run in N worker processes, each replaced after ``workers.JOBS_PER_WORKER``
episodes: pydrake never frees Python LeafSystems (RobotLocomotion/drake#23930, ~250 MB per episode), so a
long run in one process grows without bound. Episodes are seeded, so the results do not depend on the process they ran in.

``--plan-offset-mm X,Y,Z`` makes the expert plan as if every object lay that far from where it does: how
much localization error (a learned policy's, say) its grasps tolerate."""
from __future__ import annotations

import argparse

import rwam_drake  # noqa: F401
from rwam_drake.cli import (add_layout_scale_arg, add_threads_arg, add_time_step_arg, add_workers_arg, parse_seeds,
                            positive_seconds, time_step_s)
from rwam_drake.workers import run_jobs


def _offset_mm(text: str) -> tuple[float, float, float]:
    try:
        v = tuple(float(x) for x in text.split(","))
    except ValueError:
        v = ()
    if len(v) != 3 or not all(abs(x) < 1000 for x in v):
        raise argparse.ArgumentTypeError(f"expected X,Y,Z in mm (three numbers, |v| < 1000), got {text!r}")
    return v


def main(argv=None) -> int:
    from rwam_drake.episode import judged_episode
    from rwam_drake.tasks import TASKS
    p = argparse.ArgumentParser(prog="python -m rwam_drake.tools.expert_eval", description=__doc__)
    p.add_argument("--task", required=True, choices=sorted(TASKS))
    p.add_argument("--seeds", default="0-19", type=parse_seeds, help="e.g. 0-19 or 0,3,5-7")
    p.add_argument("--policy", default="expert", choices=("expert", "expert_latent"),
                   help="expert_latent: the expert acting through the motion-latent codec (encode -> decode)")
    p.add_argument("--json", default=None)
    add_workers_arg(p, "episodes")
    p.add_argument("--duration", type=positive_seconds, default=None, help="stop each episode after this many simulated seconds")
    p.add_argument("--plan-offset-mm", type=_offset_mm, default=(0.0, 0.0, 0.0), metavar="X,Y,Z",
                   help="the expert plans as if every object lay this far (world x, y, z, mm) from where it is")
    add_layout_scale_arg(p, help="widen the objects' position jitter S times (a diagnostic: evaluation and training use 1)")
    add_threads_arg(p)
    add_time_step_arg(p)
    args = p.parse_args(argv)
    step_s = time_step_s(args)
    job = (args.policy, step_s, args.duration, tuple(v / 1000 for v in args.plan_offset_mm))

    rows = []

    def report(result):
        line, row = result
        print(line, flush=True)
        rows.append(row)

    progress = args.workers is None  # a bar per episode only in this process
    run_jobs(judged_episode, [(args.task, seed, *job, progress, args.threads, args.layout_scale) for seed in args.seeds], args.workers, report)
    rows.sort(key=lambda r: r["seed"])
    n_ok = sum(r["success"] for r in rows)
    sim, wall = sum(r["sim_s"] for r in rows), sum(r["wall_s"] for r in rows)
    from rwam_drake.scenario import plant_config
    summary = {"task": args.task, "policy": args.policy, "time_step_ms": 1000 * plant_config(args.task, step_s).time_step,
               "workers": args.workers,
               "plan_offset_mm": list(args.plan_offset_mm), "layout_scale": args.layout_scale,
               "seeds": args.seeds, "successes": n_ok, "episodes": len(rows),
               "success_rate": n_ok / max(len(rows), 1), "realtime_factor": sim / max(wall, 1e-9),
               "reasons": {k: sum(r["reason"] == k for r in rows) for k in sorted({r["reason"] for r in rows})}}
    print(f"{args.task}: {n_ok}/{len(rows)} successes, real-time factor {summary['realtime_factor']:.2f}, "
          f"reasons {summary['reasons']}")
    if args.json:
        from rwam_drake.io import atomic_write_json
        atomic_write_json(args.json, {"summary": summary, "episodes": rows})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
