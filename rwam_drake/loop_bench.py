"""Closed-loop cost of a learned policy in the G1 diagram:
``python -m rwam_drake.loop_bench --policy rolling --seconds 4.8 [--weld-pelvis] [--json out.json]``.

Runs the diagram (untrained policy unless ``--checkpoint``) in a plain Simulator for ``--seconds``
(no episode judge, so a falling untrained robot keeps being simulated), twice: once bare for the
real-time factor, once under cProfile for the split of one control period (0.1 s) into policy
update (camera render + frame encoding + sampler cycle, amortised), decoder, whole-body layer and
the rest (plant/SAP stepping, framework). cProfile inflates Python-heavy parts; the bare run's wall
time is the number to quote."""
from __future__ import annotations

import argparse
import cProfile
import json
import pstats
import sys
import time

import rwam_drake  # noqa: F401
from rwam_drake.cli import add_time_step_arg


def run(policy: str, seconds: float, weld: bool, checkpoint, latency, threads: int, profile: bool, time_step_s: float):
    from pydrake.systems.analysis import Simulator
    from rwam_drake.world import PolicyConfig, WorldConfig, build_world, initialize
    world = build_world("plate_stack", 0, WorldConfig(keep_frames=False, weld_pelvis=weld, time_step_s=time_step_s), policy,
                        policy_config=PolicyConfig(checkpoint=checkpoint, untrained=checkpoint is None,
                                                   latency=latency, threads=threads))
    ctx = world.diagram.CreateDefaultContext()
    initialize(world, ctx)
    sim = Simulator(world.diagram, ctx)
    sim.Initialize()
    prof = cProfile.Profile() if profile else None
    t0 = time.perf_counter()
    if prof:
        prof.enable()
    sim.AdvanceTo(seconds)
    if prof:
        prof.disable()
    wall = time.perf_counter() - t0
    return world, wall, prof


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m rwam_drake.loop_bench", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policy", default="rolling", choices=("rolling", "joint", "fast"))
    p.add_argument("--seconds", type=float, default=4.8)
    p.add_argument("--weld-pelvis", action="store_true", help="pelvis welded (the untrained robot cannot fall)")
    p.add_argument("--checkpoint", default=None)
    p.add_argument("--latency", default=None)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--json", default=None)
    add_time_step_arg(p)
    args = p.parse_args(argv)
    world, wall, _ = run(args.policy, args.seconds, args.weld_pelvis, args.checkpoint, args.latency, args.threads, False, args.time_step_ms / 1000)
    replans = [round(r.compute_ms, 2) for r in world.policy.replans]
    periods = args.seconds / 0.1
    _, wall_p, prof = run(args.policy, args.seconds, args.weld_pelvis, args.checkpoint, args.latency, args.threads, True, args.time_step_ms / 1000)
    st = pstats.Stats(prof)
    cum = {}
    for (fname, _, func), (_, _, _, ct, _) in st.stats.items():
        for key, (mod, name) in {"policy_update": ("policy.py", "_update"), "camera_render_and_encode": ("policy.py", "observe"),
                                 "sampler_cycle": ("sampler.py", "cycle"), "decoder": ("sonic.py", "_update"),
                                 "whole_body_update": ("whole_body.py", "_update"),
                                 "whole_body_feedforward": ("whole_body.py", "_calc_ff")}.items():
            if fname.endswith(mod) and func == name:
                cum[key] = cum.get(key, 0.0) + ct
    per = {k: round(1000 * v / periods, 2) for k, v in cum.items()}
    known = cum.get("policy_update", 0) + cum.get("decoder", 0) + cum.get("whole_body_update", 0) + cum.get("whole_body_feedforward", 0)
    per["rest_plant_and_framework"] = round(1000 * (wall_p - known) / periods, 2)
    out = {"policy": args.policy, "sim_s": args.seconds, "weld_pelvis": args.weld_pelvis, "time_step_ms": args.time_step_ms,
           "wall_s": round(wall, 2), "realtime_factor": round(args.seconds / wall, 3),
           "ms_per_control_period": round(1000 * wall / periods, 2), "replan_compute_ms": replans,
           "profiled_wall_s": round(wall_p, 2), "profiled_ms_per_period": per}
    print(json.dumps(out, indent=2))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
