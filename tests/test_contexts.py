"""One diagram, many Contexts: every commander keeps all of its state in the Context.

For each commander one diagram is simulated from fresh Contexts one after another: two runs from the
same initial state give identical action logs, logs and final states, and a run from another initial
state (pelvis 1 cm forward) between them matches that run in a diagram of its own."""
import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.primitives import VectorLogSink

from rwam_drake import g1
from rwam_drake.world import build_world, initialize
from worlds import scenario

# Long enough for the experts' knots and path IK, and for a learned policy's second (rolling) cycle.
SECONDS = {"expert": 1.2, "expert_latent": 1.2, "rolling": 1.7, "joint": 1.7, "fast": 1.7}


def run(world, seconds, shift_m=0.0):
    ctx = world.diagram.CreateDefaultContext()
    initialize(world, ctx)
    if shift_m:
        pelvis = world.plant.GetBodyByName("pelvis", world.instance)
        world.plant.SetFreeBodyPose(world.plant.GetMyMutableContextFromRoot(ctx), pelvis,
                                    RigidTransform(g1.NOMINAL_PELVIS_XYZ + [shift_m, 0.0, 0.0]))
    Simulator(world.diagram, ctx).AdvanceTo(seconds)
    logs = {s.get_name(): s.FindLog(ctx).data().copy() for s in world.diagram.GetSystems() if isinstance(s, VectorLogSink)}
    if "replan_logger" in logs:
        logs["replan_logger"][2] = 0.0  # the cycles' wall-clock compute times differ from run to run
    discrete = {}
    for system in world.diagram.GetSystems():
        sub = system.GetMyContextFromRoot(ctx).get_discrete_state()
        discrete[system.get_name()] = [sub.get_vector(i).value().copy() for i in range(sub.num_groups())]
    if world.policy is not None:
        s = world.policy.get_policy_state(world.policy.GetMyContextFromRoot(ctx))
        s.replan_compute_ms = 0.0
        discrete[world.policy.get_name()] = [world.policy.runtime.pack_state(s)]
    plant_state = world.plant.GetPositionsAndVelocities(world.plant.GetMyContextFromRoot(ctx)).copy()
    return logs, discrete, plant_state


def assert_same(a, b):
    logs_a, disc_a, x_a = a
    logs_b, disc_b, x_b = b
    assert logs_a.keys() == logs_b.keys()
    for name in logs_a:
        np.testing.assert_array_equal(logs_a[name], logs_b[name], err_msg=name)
    assert disc_a.keys() == disc_b.keys()
    for name in disc_a:
        for i, (u, v) in enumerate(zip(disc_a[name], disc_b[name])):
            np.testing.assert_array_equal(u, v, err_msg=f"{name}: discrete state group {i}")
    np.testing.assert_array_equal(x_a, x_b)


@pytest.mark.parametrize("commander", list(SECONDS))
def test_one_diagram_simulated_from_fresh_contexts_gives_identical_runs(commander):
    seconds = SECONDS[commander]
    world = build_world(scenario(commander=commander))
    first = run(world, seconds)
    shifted = run(world, seconds, shift_m=0.01)
    again = run(world, seconds)
    assert_same(first, again)
    if world.action_logger is not None:
        assert len(first[0]["action_logger"].T) >= 10
    # the middle run depended on its own Context only: a diagram of its own gives the same run
    assert_same(shifted, run(build_world(scenario(commander=commander)), seconds, shift_m=0.01))
    assert not np.array_equal(first[2], shifted[2])


def test_each_context_keeps_its_own_camera_frames():
    from rwam_drake.scenario import Scenario, WorldConfig
    world = build_world(Scenario(world=WorldConfig(keep_frames=True)))
    a, b = world.diagram.CreateDefaultContext(), world.diagram.CreateDefaultContext()
    for ctx, seconds in ((a, 0.3), (b, 0.5)):
        initialize(world, ctx)
        Simulator(world.diagram, ctx).AdvanceTo(seconds)
    assert [round(t, 6) for t in world.recorder.times(a)] == [0.0, 0.1, 0.2]
    assert len(world.recorder.frames(b)) == 5 and world.recorder.frames(a)[0].shape == (224, 320, 3)


def test_an_expert_keeping_no_frames_renders_none_and_runs_the_same_as_one_that_keeps_them():
    """The 10 Hz recorder is there only to keep frames (collection, --video): without it an expert's
    rollout is bitwise the one recorded with it."""
    from rwam_drake.scenario import Scenario, WorldConfig
    runs = {}
    for keep in (True, False):
        world = build_world(Scenario(world=WorldConfig(keep_frames=keep)))
        assert (world.recorder is not None) == keep
        runs[keep] = run(world, 0.6)
    assert runs[True][1].pop("frame_recorder") == []  # the recorder's own (abstract-only) state
    assert_same(runs[True], runs[False])


def test_a_learned_policy_runs_the_same_whether_or_not_its_frames_are_kept():
    """``evaluate --video`` adds the 10 Hz recorder beside the policy's own renders: it must change only
    what is kept (and the wall clock), never the rollout."""
    runs = {}
    for keep in (True, False):
        world = build_world(scenario(commander="rolling", keep_frames=keep))
        runs[keep] = run(world, SECONDS["rolling"])
    assert runs[True][1].pop("frame_recorder") == []
    assert_same(runs[True], runs[False])
