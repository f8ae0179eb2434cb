"""Task framework and plate_stack: success predicate and every end reason on constructed states."""
import numpy as np
import pytest

from rwam_drake.tasks import make_task
from rwam_drake.tasks.base import PELVIS_MIN_Z, TABLE_TOP_Z, RobotSummary
from rwam_drake.tasks.plate_stack import PLATE_THICKNESS, PLATES, plates_stacked

STANDING = RobotSummary(np.array([0.0, 0.0, 0.75]), 0.0)


def pose(x, y, z, tilt_deg=0.0):
    T = np.eye(4)
    a = np.deg2rad(tilt_deg)
    T[:3, :3] = [[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]]
    T[:3, 3] = [x, y, z]
    return T


def stack(dx=(0.0, 0.0, 0.0), gaps=(PLATE_THICKNESS, PLATE_THICKNESS), tilt=0.0):
    z0 = TABLE_TOP_Z + 0.0625
    zs = [z0, z0 + gaps[0], z0 + gaps[0] + gaps[1]]
    return {n: pose(0.32 + d, 0.0, z, tilt) for n, d, z in zip(("plate_middle", "plate_left", "plate_right"), dx, zs)}


def test_three_plates_on_top_of_one_another_are_stacked():
    assert plates_stacked(stack())
    assert plates_stacked(stack(dx=(0.0, 0.02, -0.02)))


def test_the_initial_layout_is_not_stacked():
    task = make_task("plate_stack", 3)
    assert not task.is_success(task.initial_object_poses())


@pytest.mark.parametrize("bad", [
    dict(dx=(0.0, 0.05, 0.0)),                    # one plate beside the stack
    dict(gaps=(PLATE_THICKNESS, 0.10)),           # top plate floating / held high above
    dict(gaps=(0.0, PLATE_THICKNESS)),            # two plates interpenetrating at one height
    dict(tilt=30.0),                              # leaning plates
])
def test_near_misses_are_not_stacked(bad):
    assert not plates_stacked(stack(**bad))


def test_two_plates_stacked_and_one_left_on_its_stand_is_not_success():
    poses = stack()
    poses["plate_right"] = pose(0.32, -0.21, TABLE_TOP_Z + 0.0625)
    assert not plates_stacked(poses)


def test_progress_counts_the_plates_resting_on_the_middle_one():
    task = make_task("plate_stack", 3)
    assert task.progress(task.initial_object_poses()) == {"plates_on_middle": 0}
    assert task.progress(stack()) == {"plates_on_middle": 2}
    poses = stack()
    poses["plate_right"] = pose(0.32, -0.21, TABLE_TOP_Z + 0.0625)  # still on its stand
    assert task.progress(poses) == {"plates_on_middle": 1}


def test_judge_reports_each_end_reason():
    task = make_task("plate_stack", 0)
    start = task.initial_object_poses()
    fallen = RobotSummary(np.array([0.0, 0.0, PELVIS_MIN_Z - 0.1]), 0.1)
    tipped = RobotSummary(np.array([0.0, 0.0, 0.74]), np.deg2rad(60))
    assert task.judge(1.0, fallen, start, None).reason == "robot_fell"
    assert task.judge(1.0, tipped, start, None).reason == "robot_fell"
    lost = dict(start); lost["plate_left"] = pose(0.3, 0.2, 0.02)  # on the floor
    v = task.judge(1.0, STANDING, lost, None)
    assert (v.reason, v.detail["lost"]) == ("object_lost", ["plate_left"])
    off = dict(start); off["plate_right"] = pose(0.3, -0.8, TABLE_TOP_Z + 0.01)  # beside the table
    assert task.judge(1.0, STANDING, off, None).reason == "object_lost"
    assert task.judge(task.time_limit_s, STANDING, start, None).reason == "timeout"
    assert not task.judge(1.0, STANDING, start, None).done
    # success ends an episode early only once it has held for settle_s
    assert not task.judge(5.0, STANDING, stack(), 4.5).done
    v = task.judge(5.6, STANDING, stack(), 4.5)
    assert (v.done, v.reason, v.success) == (True, "success", True)
    assert task.judge(task.time_limit_s, STANDING, stack(), None).reason == "success"


def test_solver_failure_ends_the_episode_as_sim_error(monkeypatch):
    from pydrake.systems import analysis
    from rwam_drake import episode
    from rwam_drake.planner import Waypoint
    from worlds import world_with_plan

    class Exploding(analysis.Simulator):
        def AdvanceTo(self, t):
            if t > 0.25:
                raise RuntimeError("The SAP solver failed to converge at simulation time = 0.3")
            return super().AdvanceTo(t)

    monkeypatch.setattr(episode, "Simulator", Exploding)
    world = world_with_plan([Waypoint(2.0, None)])
    result = episode.run_episode(world.scenario, world=world, progress=False).result
    assert (result.reason, result.success) == ("sim_error", False)
    assert "SAP" in result.sim_error


def test_layouts_are_seeded_and_differ_between_seeds():
    a, b, c = (make_task("plate_stack", s).initial_object_poses() for s in (7, 7, 8))
    for n in PLATES:
        np.testing.assert_array_equal(a[n], b[n])
    assert any(not np.allclose(a[n], c[n]) for n in PLATES)


def test_unknown_task_lists_valid_tasks():
    with pytest.raises(KeyError, match="plate_stack"):
        make_task("stack_everything", 0)


def _positions(task):
    return np.array([T[:2, 3] for _, T in sorted(task.initial_object_poses().items())])


@pytest.mark.parametrize("name", ["plate_stack", "doll_place", "bead_pour"])
def test_layout_scale_one_is_the_evaluation_layout_and_wider_scales_spread_the_same_draws(name):
    assert make_task(name, 1100, layout_scale=1.0).layout == make_task(name, 1100).layout  # bit for bit
    p1, p2, p3 = (_positions(make_task(name, 1100, layout_scale=s)) for s in (1.0, 2.0, 3.0))
    step = p2 - p1
    assert np.abs(step).max() > 1e-3  # the objects moved ...
    np.testing.assert_allclose(p3 - p2, step, atol=1e-12)  # ... along the same offsets, linearly in the scale
    a, b = make_task(name, 1100, layout_scale=2.0).layout, make_task(name, 1100).layout
    assert a.get("instruction") == b.get("instruction") and a.get("yaw") == b.get("yaw")  # only positions widen


@pytest.mark.parametrize("bad", [0.0, -1.0, 3.5, True])
def test_a_layout_scale_outside_its_range_is_refused(bad):
    with pytest.raises(ValueError, match="layout_scale"):
        make_task("plate_stack", 0, layout_scale=bad)
