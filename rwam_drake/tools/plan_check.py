"""Kinematic clearance check of a task's expert plan, without physics.

``python -m rwam_drake.tools.plan_check --task plate_stack --seed 0`` steps the scripted expert's plan at 10 Hz
(nominal pelvis pose, objects frozen at their initial poses), puts the robot in each commanded
configuration and lists every penetration between robot geometry and the scene (table, stands,
objects). Contacts with an object the plan is holding show up too (the object does not move here); the
rest are collisions to design out before spending simulation time. About 100x cheaper than simulating."""
from __future__ import annotations

import argparse

import numpy as np

import rwam_drake  # noqa: F401
from rwam_drake import g1


def penetrations_along_plan(task: str, seed: int, period_s: float = g1.CONTROL_PERIOD_S, min_depth_m: float = 0.0):
    """[(t, waypoint index, robot body, scene geometry, depth m)] along the expert plan."""
    from rwam_drake.scenario import Scenario, WorldConfig
    from rwam_drake.world import build_world, initialize

    world = build_world(Scenario(task=task, seed=seed, world=WorldConfig(camera=False)))
    context = world.diagram.CreateDefaultContext()
    initialize(world, context)
    plant, sg = world.plant, world.scene_graph
    pc = plant.GetMyMutableContextFromRoot(context)
    sgc = sg.GetMyContextFromRoot(context)
    planner = world.commander.planner
    robot_bodies = {plant.get_body(i).name() for i in plant.GetBodyIndices(world.instance)}
    joints = [plant.GetJointByName(n, world.instance) for n in g1.ROBOT_JOINTS]
    pelvis = (g1.NOMINAL_PELVIS_XYZ, g1.NOMINAL_PELVIS_QUAT_WXYZ)
    knots = planner.solve_knots(*pelvis)
    out = []
    for t in np.arange(0.0, planner.duration_s, period_s):
        q = planner.targets_at(float(t), *pelvis, knots)
        for j, v in zip(joints, q):
            j.set_angle(pc, v)
        query = sg.get_query_output_port().Eval(sgc)
        inspector = query.inspector()
        k = planner.waypoint_index(t)
        for p in query.ComputePointPairPenetration():
            a = plant.GetBodyFromFrameId(inspector.GetFrameId(p.id_A)).name()
            b = plant.GetBodyFromFrameId(inspector.GetFrameId(p.id_B)).name()
            if a not in robot_bodies:
                a, b, gb = b, a, p.id_A
            else:
                gb = p.id_B
            if a in robot_bodies and b not in robot_bodies and "ankle" not in a and p.depth > min_depth_m:
                out.append((float(t), k, a, inspector.GetName(gb).split("::")[-1], float(p.depth)))
    return out


def main(argv=None) -> int:
    from rwam_drake.tasks import TASKS
    ap = argparse.ArgumentParser(prog="python -m rwam_drake.tools.plan_check", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--task", required=True, choices=sorted(TASKS))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--min-depth-mm", type=float, default=0.0)
    args = ap.parse_args(argv)
    hits = penetrations_along_plan(args.task, args.seed, min_depth_m=args.min_depth_mm / 1000)
    for t, k, body, geom, depth in hits:
        print(f"t={t:5.1f} s  waypoint {k:2d}  {body:28s} x {geom:22s} {1000 * depth:5.1f} mm")
    print(f"{len(hits)} robot-scene penetrations along the {args.task} seed {args.seed} plan")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
