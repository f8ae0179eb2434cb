"""doll_place and bead_pour: success predicates and end reasons on constructed states, seeded layouts,
a short smoke episode of each, determinism of the final plant state across processes."""
import subprocess
import sys

import numpy as np
import pytest

from rwam_drake.tasks import make_task
from rwam_drake.tasks.base import TABLE_TOP_Z, RobotSummary
from rwam_drake.tasks import bead_pour as bp
from rwam_drake.tasks import doll_place as dp

STANDING = RobotSummary(np.array([0.0, 0.0, 0.75]), 0.0)


def pose(x, y, z, yaw=0.0):
    T = np.eye(4)
    c, s = np.cos(yaw), np.sin(yaw)
    T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    T[:3, 3] = [x, y, z]
    return T


# ---------------------------------------------------------------- doll_place
def box_and_doll(dx=0.0, dy=0.0, dz=None, box_yaw=0.3):
    box = pose(0.33, -0.1, TABLE_TOP_Z, box_yaw)
    dz = dp.BOX_FLOOR_T + dp.DOLL_BODY_AXES[2] if dz is None else dz
    doll = box.copy()
    doll[:3, 3] = box[:3, 3] + box[:3, :3] @ [dx, dy, dz]
    return {"doll": doll, "box": box}


def test_doll_resting_on_the_box_floor_is_success_even_in_a_turned_box():
    task = make_task("doll_place", 0)
    assert task.is_success(box_and_doll())
    assert task.is_success(box_and_doll(dx=0.05, dy=0.08))


@pytest.mark.parametrize("bad", [
    dict(dy=dp.BOX_INNER[1] / 2),                         # half in the box: centre over the wall
    dict(dx=-dp.BOX_INNER[0] / 2 - 0.01),                 # draped over the back wall
    dict(dy=0.3),                                         # beside the box
    dict(dz=dp.BOX_WALL_H + 0.05),                        # held above the box
])
def test_doll_not_in_the_box_is_not_success(bad):
    assert not make_task("doll_place", 0).is_success(box_and_doll(**bad))


def test_doll_initial_layout_is_not_success_and_judge_reports_end_reasons():
    task = make_task("doll_place", 4)
    start = task.initial_object_poses()
    assert not task.is_success(start)
    p = task.progress(start)
    assert p["doll_in_box"] is False and p["doll_to_box_m"] > 0.05
    assert task.judge(1.0, STANDING, start, None).done is False
    assert task.judge(task.time_limit_s, STANDING, start, None).reason == "timeout"
    lost = dict(start); lost["doll"] = pose(0.3, 0.2, 0.05)
    assert task.judge(1.0, STANDING, lost, None).reason == "object_lost"
    ok = box_and_doll()
    assert task.judge(3.0, STANDING, ok, 1.5).reason == "success"
    assert task.judge(3.0, RobotSummary(np.array([0, 0, 0.4]), 0.0), ok, 1.5).reason == "robot_fell"


# ---------------------------------------------------------------- bead_pour
def bead_state(n_in, n_floor=0):
    task = make_task("bead_pour", 0)
    poses = task.initial_object_poses()
    g = poses["glass"][:3, 3]
    for k, name in enumerate(bp.BEADS):
        if k < n_in:
            poses[name] = pose(g[0] + 0.01 * (k % 5 - 2), g[1] + 0.01 * (k // 5 - 2), g[2] + bp.GLASS_FLOOR_T + bp.BEAD_RADIUS)
        elif k < n_in + n_floor:
            poses[name] = pose(0.5, 0.6, bp.BEAD_RADIUS)   # spilled onto the floor
        else:
            poses[name] = pose(g[0] + 0.2, g[1], TABLE_TOP_Z + bp.BEAD_RADIUS)  # spilled on the table
    return task, poses


def test_bead_counts_against_the_80_percent_threshold():
    assert not make_task("bead_pour", 0).is_success(bead_state(15)[1])
    assert make_task("bead_pour", 0).is_success(bead_state(17)[1])
    assert bp.beads_in_glass(bead_state(16)[1]) == 16


def test_beads_start_inside_the_bottle_and_the_start_is_not_success():
    task = make_task("bead_pour", 2)
    poses = task.initial_object_poses()
    assert bp.beads_in_glass(poses) == 0 and not task.is_success(poses)
    assert task.progress(poses) == {"beads_in_glass": 0, "bottle_tilt_deg": 0.0}
    B = poses["bottle"]
    half = bp.BOTTLE_OUTER / 2 - bp.BOTTLE_WALL_T - bp.BEAD_RADIUS
    for name in bp.BEADS:
        p = poses[name][:3, 3] - B[:3, 3]
        assert abs(p[0]) <= half + 1e-9 and abs(p[1]) <= half + 1e-9 and bp.BOTTLE_FLOOR_T < p[2] < bp.BOTTLE_H
    centres = np.array([poses[n][:3, 3] for n in bp.BEADS])
    d = np.linalg.norm(centres[:, None] - centres[None], axis=-1) + np.eye(len(centres))
    assert d.min() >= 2 * bp.BEAD_RADIUS  # no two beads overlap at the start


def test_spilled_beads_are_not_object_lost_but_a_lost_glass_or_bottle_is():
    task, poses = bead_state(10, n_floor=10)
    assert task.lost_objects(poses) == []
    assert task.judge(1.0, STANDING, poses, None).done is False
    for name in ("bottle", "glass"):
        lost = dict(poses); lost[name] = pose(0.3, 0.7, 0.05)
        v = task.judge(1.0, STANDING, lost, None)
        assert v.reason == "object_lost" and v.detail["lost"] == [name]


def test_bead_pour_tilts_the_bottle_in_its_expert_plan():
    """The pour really tips the bottle: the palms pitch forward by POUR_TILT about the squeeze axis,
    far enough that the pouring lip slopes down towards its edge (tilt + lip lean > 90 deg)."""
    task = make_task("bead_pour", 0)
    plan = task.make_expert_plan(task.initial_object_poses())
    tilts = []
    for wp in plan:
        if wp.palms is not None:
            R = wp.palms["left_hand_palm_link"][:3, :3]
            tilts.append(np.degrees(np.arctan2(-R[2, 0], R[0, 0])))  # palm pitch about world y
    assert max(tilts) - min(tilts) >= 75.0


def test_bead_pour_bottle_is_a_closed_cup_with_a_lip():
    parts = bp.bottle_parts()
    assert set(parts) == {"floor", "wall_back", "lip", "wall_left", "wall_right"}
    inner = bp.BOTTLE_OUTER - 2 * bp.BOTTLE_WALL_T
    (t, _, length), (x, _, z), a = parts["lip"]
    # the lip's inner face runs from the floor's inner front edge up to the rim
    d, n = np.array([np.sin(a), np.cos(a)]), np.array([np.cos(a), -np.sin(a)])
    bottom = np.array([x, z]) - t / 2 * n - length / 2 * d
    top = np.array([x, z]) - t / 2 * n + length / 2 * d
    assert np.allclose(bottom, [inner / 2, bp.BOTTLE_FLOOR_T]) and np.isclose(top[1], bp.BOTTLE_H)
    # the side walls span from the back wall to the lip's outer top edge
    (sl, _, sh), (sx, sy, _), _ = parts["wall_left"]
    assert np.isclose(sx - sl / 2, -bp.BOTTLE_OUTER / 2) and sh == bp.BOTTLE_H
    assert sx + sl / 2 >= x + length / 2 * np.sin(a) + t / 2 * np.cos(a) - 1e-9


# ---------------------------------------------------------------- both
@pytest.mark.parametrize("name", ["doll_place", "bead_pour"])
def test_layouts_repeat_for_a_seed_and_differ_across_seeds(name):
    a, b, c = make_task(name, 5), make_task(name, 5), make_task(name, 6)
    pa, pb, pc = a.initial_object_poses(), b.initial_object_poses(), c.initial_object_poses()
    assert all(np.array_equal(pa[k], pb[k]) for k in pa)
    assert a.layout == b.layout and a.instruction == b.instruction
    assert any(not np.allclose(pa[k], pc[k]) for k in pa)
    assert isinstance(a.instruction, str) and a.instruction and a.time_limit_s > 0


def final_state_hex(name: str, seed: int, duration: float = 1.0) -> str:
    from rwam_drake.episode import run_episode
    from worlds import scenario
    ep = run_episode(scenario(name, seed), duration, progress=False)
    assert ep.result.reason == "timeout" and abs(ep.result.sim_s - duration) < 1e-6
    ctx = ep.world.plant.GetMyContextFromRoot(ep.context)
    return ep.world.plant.GetPositionsAndVelocities(ctx).tobytes().hex()


@pytest.mark.parametrize("name", ["doll_place", "bead_pour"])
def test_smoke_episode_runs_and_the_final_state_is_identical_in_another_process(name):
    a = final_state_hex(name, 1)
    code = (f"import sys; sys.path.insert(0, 'tests'); from test_tasks_doll_bead import final_state_hex; "
            f"print(final_state_hex({name!r}, 1))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == a
