"""Closed-loop cost of a learned policy in the G1 diagram:
``python -m rwam_drake.experiments.loop_bench --policy rolling --seconds 4.8 [--weld-pelvis] [--json out.json]``.

Runs the diagram (untrained policy unless ``--checkpoint``) in a plain Simulator for ``--seconds``
(no episode judge, so a falling untrained robot keeps being simulated), twice: once bare for the
real-time factor, once under cProfile for the split of one control period (0.1 s) into policy
update (camera render + frame encoding + sampler cycle, amortised), decoder, whole-body layer and
the rest (plant/SAP stepping, framework). cProfile inflates Python-heavy parts; the bare run's wall
time is the number to quote."""
from __future__ import annotations

import argparse
import json
import pstats
import sys

import rwam_drake  # noqa: F401
from rwam_drake.cli import add_latency_arg, add_threads_arg, add_time_step_arg, positive_seconds, set_threads, time_step_s


def run(scenario, seconds: float, profile: bool):
    """(world, context, wall seconds, profile) of ``seconds`` of the diagram (``speed.run_plain``)."""
    from rwam_drake.speed import run_plain
    world, ctx, wall, _, prof = run_plain(scenario, seconds, profile)
    return world, ctx, wall, prof


def main(argv=None) -> int:
    from rwam_drake.episode import digests
    from rwam_drake.g1 import CONTROL_PERIOD_S
    from rwam_drake.io import atomic_write_json
    from rwam_drake.scenario import LEARNED_POLICIES, PolicyConfig, Scenario, WorldConfig, commander_for, plant_config
    p = argparse.ArgumentParser(prog="python -m rwam_drake.experiments.loop_bench", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policy", default="rolling", choices=LEARNED_POLICIES)
    p.add_argument("--seconds", type=positive_seconds, default=4.8)
    p.add_argument("--weld-pelvis", action="store_true", help="pelvis welded (the untrained robot cannot fall)")
    p.add_argument("--checkpoint", default=None, help="policy checkpoint (default: an untrained policy)")
    add_latency_arg(p)
    add_threads_arg(p)
    p.add_argument("--json", default=None)
    add_time_step_arg(p)
    args = p.parse_args(argv)
    set_threads(args.threads)
    commander = commander_for(args.policy)
    if args.policy in LEARNED_POLICIES:
        commander = PolicyConfig(method=args.policy, checkpoint=args.checkpoint, untrained=args.checkpoint is None,
                                 latency_ms=args.latency, asynchronous=args.asynchronous, align_async=args.align_async)
    plant = plant_config("plate_stack", time_step_s(args))
    scenario = Scenario(task="plate_stack", seed=0, commander=commander,
                        world=WorldConfig(keep_frames=False, weld_pelvis=args.weld_pelvis, plant=plant))
    world, ctx, wall, _ = run(scenario, args.seconds, False)
    replans = [round(ms, 2) for ms in digests(world, ctx)["replan_compute_ms"]]
    periods = args.seconds / CONTROL_PERIOD_S
    _, _, wall_p, prof = run(scenario, args.seconds, True)
    st = pstats.Stats(prof)
    cum = {}
    for (fname, _, func), (_, _, _, ct, _) in st.stats.items():
        for key, (mod, name) in {"policy_update": ("policy.py", "_update"), "camera_render": ("policy.py", "observe"), "frame_encode": ("policy.py", "encode"),
                                 "sampler_cycle": ("sampler.py", "cycle"), "decoder": ("sonic.py", "_update"),
                                 "whole_body_update": ("whole_body.py", "_update"),
                                 "whole_body_feedforward": ("whole_body.py", "_calc_ff")}.items():
            if fname.endswith(mod) and func == name:
                cum[key] = cum.get(key, 0.0) + ct
    per = {k: round(1000 * v / periods, 2) for k, v in cum.items()}
    known = cum.get("policy_update", 0) + cum.get("decoder", 0) + cum.get("whole_body_update", 0) + cum.get("whole_body_feedforward", 0)
    per["rest_plant_and_framework"] = round(1000 * (wall_p - known) / periods, 2)
    out = {"policy": args.policy, "sim_s": args.seconds, "weld_pelvis": args.weld_pelvis, "time_step_ms": 1000 * plant.time_step,
           "wall_s": round(wall, 2), "realtime_factor": round(args.seconds / wall, 3),
           "ms_per_control_period": round(1000 * wall / periods, 2), "replan_compute_ms": replans,
           "profiled_wall_s": round(wall_p, 2), "profiled_ms_per_period": per}
    print(json.dumps(out, indent=2))
    if args.json:
        atomic_write_json(args.json, out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
