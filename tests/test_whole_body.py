"""The whole-body layer and IK: limits, velocity limits, balance, gravity feed-forward, palm IK."""
import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from rwam_drake import g1, robots
from rwam_drake.g1 import PELVIS_HEIGHT_M
from rwam_drake.kinematics import WholeBodyIK
from rwam_drake.planner import Waypoint, paddle_hands, squeeze_palms
from rwam_drake.systems.whole_body import (ANKLE_PITCH_JOINTS, BalanceCorrector, ankle_gravity_torques,
                                           signed_distance_inside, support_polygon)
from rwam_drake.world import initialize
from worlds import world_with_plan


@pytest.fixture(scope="module")
def pin():
    return robots.G1Pinocchio()


def test_ik_reaches_a_palm_target_and_keeps_legs_fixed(pin):
    ik = WholeBodyIK(pin)
    q0 = g1.default_joint_positions()
    q_goal = q0.copy()
    q_goal[g1.LEFT_ARM] += [-0.4, 0.2, 0.1, 0.3, 0.2, 0.1, 0.0]  # a reachable left-arm posture
    T = pin.frame_pose(pin.configuration([0, 0, PELVIS_HEIGHT_M], [1, 0, 0, 0], q_goal), "left_hand_palm_link")
    q, err = ik.solve([0, 0, PELVIS_HEIGHT_M], [1, 0, 0, 0], q0, {"left_hand_palm_link": T}, iters=200)
    assert err < 1e-3
    np.testing.assert_array_equal(q[g1.LEGS], q0[g1.LEGS])  # legs untouched: feet stay where they are
    T2 = pin.frame_pose(pin.configuration([0, 0, PELVIS_HEIGHT_M], [1, 0, 0, 0], q), "left_hand_palm_link")
    assert np.linalg.norm(T2[:3, 3] - T[:3, 3]) < 1e-3


def test_balance_corrector_leaves_the_standing_pose_alone_and_pulls_a_leaning_com_back(pin):
    bal = BalanceCorrector(pin, margin_m=0.02)
    q0 = g1.default_joint_positions()
    q, margin = bal.correct(q0)
    np.testing.assert_array_equal(q, q0)
    assert margin > 0.02
    lean = q0.copy()
    for s in ("left", "right"):  # ankles pitched so far that the CoM leaves the feet
        lean[g1.joint_index(f"{s}_ankle_pitch_joint")] -= 0.25
    com, poly = bal._com_and_polygon_in_foot_frame(lean)
    assert signed_distance_inside(poly, com) < 0
    fixed, margin = bal.correct(lean)
    assert margin > 0.0
    assert not np.allclose(fixed, lean)


def test_balance_corrector_answers_a_repeated_target_from_its_memo_without_sharing_it(pin):
    bal = BalanceCorrector(pin, margin_m=0.02)
    lean = g1.default_joint_positions()
    for s in ("left", "right"):
        lean[g1.joint_index(f"{s}_ankle_pitch_joint")] -= 0.25
    first, margin = bal.correct(lean)
    first[:] = 0.0  # the caller owns what it gets
    again, margin2 = bal.correct(lean.copy())
    fresh, margin3 = BalanceCorrector(pin, margin_m=0.02).correct(lean)
    np.testing.assert_array_equal(again, fresh)
    assert margin2 == margin3 == margin
    other, _ = bal.correct(g1.default_joint_positions())
    np.testing.assert_array_equal(other, g1.default_joint_positions())


def test_support_polygon_contains_the_standing_com(pin):
    q = pin.configuration([0, 0, PELVIS_HEIGHT_M], [1, 0, 0, 0], g1.default_joint_positions())
    assert signed_distance_inside(support_polygon(pin, q), pin.com(q)[:2]) > 0.03


def _stand_world(duration_s):
    return world_with_plan([Waypoint(duration_s, None)])


def test_layer_clips_targets_to_joint_limits_and_moves_no_faster_than_the_velocity_limit():
    world = _stand_world(1.0)
    layer = world.layer
    ctx = layer.CreateDefaultContext()
    huge = np.full(29, 50.0)
    layer.GetInputPort("body_targets_rad").FixValue(ctx, huge)
    layer.GetInputPort("hand_targets_rad").FixValue(ctx, np.zeros(14))
    layer.GetInputPort("robot_state").FixValue(ctx, np.zeros(layer.layout.nq + layer.layout.nv))
    np.testing.assert_array_equal(layer.targets(ctx)[:29], layer.upper[:29])
    update = layer.EvalUniquePeriodicDiscreteUpdate(ctx).get_vector(0).value()
    step = update[:g1.NUM_JOINTS] - g1.default_joint_positions()
    assert np.all(np.abs(step) <= layer.vmax * layer.period_s + 1e-12)
    assert np.all(update[:g1.NUM_JOINTS] <= layer.upper + 1e-12)


def test_layer_rejects_non_finite_targets_naming_the_ports():
    world = _stand_world(1.0)
    layer = world.layer
    ctx = layer.CreateDefaultContext()
    bad = np.zeros(29); bad[3] = np.nan
    layer.GetInputPort("body_targets_rad").FixValue(ctx, bad)
    layer.GetInputPort("hand_targets_rad").FixValue(ctx, np.zeros(14))
    with pytest.raises(ValueError, match="body_targets_rad"):
        layer.targets(ctx)


def test_feedforward_torque_is_pinocchio_gravity_on_waist_arms_and_hands_and_the_gravity_moment_on_the_ankles():
    world = _stand_world(1.0)
    ctx = world.diagram.CreateDefaultContext()
    initialize(world, ctx)
    tau = world.layer.GetOutputPort("feedforward_torque_Nm").Eval(world.layer.GetMyContextFromRoot(ctx))
    pin = world.layer.pin
    q = pin.configuration([0, 0, PELVIS_HEIGHT_M], [1, 0, 0, 0], g1.default_joint_positions())
    g = pin.gravity_torques(q)
    upper = slice(g1.WAIST.start, None)  # waist, arms, hands
    np.testing.assert_allclose(tau[upper], g[upper], atol=1e-9)
    assert abs(tau[g1.joint_index("left_shoulder_pitch_joint")]) > 0.1
    ankles = list(ANKLE_PITCH_JOINTS)
    np.testing.assert_allclose(tau[ankles], ankle_gravity_torques(pin, q), atol=1e-9)
    others = np.setdiff1d(np.arange(g1.NUM_JOINTS)[g1.LEGS], ankles)
    assert np.all(tau[others] == 0.0)  # the rest of the legs are carried by the feet
    # half each of m g (com_x - ankle_x): the standing CoM is a little ahead of the ankles
    ankle_x = pin.frame_pose(q, "left_ankle_pitch_link")[0, 3]
    expected = 0.5 * pin.pin.computeTotalMass(pin.model) * 9.81 * (pin.com(q)[0] - ankle_x)
    np.testing.assert_allclose(tau[ankles], [expected, expected], rtol=0.02)


def test_robot_reaching_forward_keeps_its_commanded_ankle_lean():
    """A forward reach puts the CoM ~6 cm ahead of the ankles; the ankle feed-forward keeps the ankle
    PD from sagging under that moment (without it the body leaned ~0.05 rad further and, in longer
    reaches, tipped onto its toes)."""
    # hands up in front of the chest first (as the experts do: a swing from the hanging arms catches the
    # table's edge), then forward over the plates
    lifted, reach = squeeze_palms([0.02, 0.0, 0.85], 0.15), squeeze_palms([0.34, 0.0, 0.95], 0.10)
    hands = paddle_hands()
    world = world_with_plan([Waypoint(0.5, None), Waypoint(1.5, lifted, hands=hands, joint_space=True),
                             Waypoint(1.5, reach, hands=hands), Waypoint(3.0, reach, hands=hands)])
    ctx = world.diagram.CreateDefaultContext()
    initialize(world, ctx)
    Simulator(world.diagram, ctx).AdvanceTo(4.5)  # holding the reach since 3.5 s
    x = world.plant.get_state_output_port(world.instance).Eval(world.plant.GetMyContextFromRoot(ctx))
    xyz, quat, q, _, _ = world.layer.layout.split(x)
    pin = world.layer.pin
    com_x = pin.com(pin.configuration(xyz, quat, q))[0]
    assert com_x > 0.04  # the reach really moved the CoM forward
    desired = world.layer.GetOutputPort("desired_state").Eval(world.layer.GetMyContextFromRoot(ctx))[:43]
    ankles = list(ANKLE_PITCH_JOINTS)
    assert np.max(np.abs(q[ankles] - desired[ankles])) < 0.015


def test_robot_stands_for_10_s_holding_its_default_pose():
    world = _stand_world(10.0)
    ctx = world.diagram.CreateDefaultContext()
    initialize(world, ctx)
    sim = Simulator(world.diagram, ctx)
    sim.AdvanceTo(10.0)
    summary = world.robot_summary(ctx)
    assert abs(summary.pelvis_xyz[2] - PELVIS_HEIGHT_M) < 0.02
    assert np.linalg.norm(summary.pelvis_xyz[:2]) < 0.03
    assert summary.torso_tilt_rad < np.deg2rad(3)
    x = world.plant.get_state_output_port(world.instance).Eval(world.plant.GetMyContextFromRoot(ctx))
    _, _, q, v, _ = world.layer.layout.split(x)
    assert np.max(np.abs(q - g1.default_joint_positions())) < 0.05
    assert np.max(np.abs(v)) < 0.05


def test_pelvis_welded_mode_is_an_option_for_arm_debugging_not_the_default():
    world = world_with_plan([Waypoint(1.0, None)], weld_pelvis=True)
    assert not world.plant.GetBodyByName("pelvis").is_floating_base_body()
    assert world.plant.num_positions(world.instance) == 43
    ctx = world.diagram.CreateDefaultContext()
    initialize(world, ctx)
    Simulator(world.diagram, ctx).AdvanceTo(0.5)
    assert world.robot_summary(ctx).pelvis_xyz[2] == pytest.approx(PELVIS_HEIGHT_M)
