"""The scripted expert acting through the motion-latent codec (the demonstrations' action path)."""
import numpy as np
import pytest

from rwam_drake import codec as C
from rwam_drake import g1
from rwam_drake.episode import action_log, run_episode
from rwam_drake.planner import MotionNoise
from rwam_drake.scenario import MotionPerturbation
from worlds import scenario


def test_expert_latent_emits_78d_actions_on_the_fsq_grid_and_the_decoder_follows_the_expert():
    ep = run_episode(scenario(commander="expert_latent"), 2.0, progress=False)
    result, world, ctx = ep.result, ep.world, ep.context
    actions = action_log(world, ctx)
    assert actions.shape[1] == g1.ACTION_SIZE and len(actions) >= 20
    latent = actions[1:, g1.ACTION_LATENT]
    assert np.all(np.abs(latent) <= 1.0)
    np.testing.assert_allclose(C.quantize_latent(latent), latent, atol=1e-6)  # already on the grid
    # the decoded body targets track what the expert itself would command at the end
    planner = world.commander.planner
    xyz, quat, q, _, _ = world.layer.layout.split(
        world.plant.get_state_output_port(world.instance).Eval(world.plant.GetMyContextFromRoot(ctx)))
    want = planner.targets_at(2.0, xyz, quat, planner.solve_knots(g1.NOMINAL_PELVIS_XYZ, g1.NOMINAL_PELVIS_QUAT_WXYZ))[g1.BODY]
    got = world.decoder.GetOutputPort("body_targets_rad").Eval(world.decoder.GetMyContextFromRoot(ctx))
    assert np.sqrt(np.mean((got - want) ** 2)) < 0.05
    assert result.reason == "timeout"  # 2 s of a 26 s plan


def test_motion_noise_is_smooth_seeded_zero_at_the_start_and_has_the_asked_amplitude():
    noise = MotionNoise.from_groups(arms_rad=0.04, waist_rad=0.02, legs_rad=0.0, seed=3)
    t = np.arange(0.0, 600.0, 0.02)
    x = np.array([noise(ti) for ti in t])
    assert np.all(x[0] == 0.0)  # ramped in: the robot starts on its plan
    assert np.all(x[:, g1.LEGS] == 0.0)
    np.testing.assert_allclose(x[:, g1.ARMS].std(0), 0.04, rtol=0.25)
    np.testing.assert_allclose(x[:, g1.WAIST].std(0), 0.02, rtol=0.25)
    assert np.abs(np.diff(x, axis=0)).max() < 0.01  # slow: at most 10 mrad per 20 ms tick
    again = MotionNoise.from_groups(arms_rad=0.04, waist_rad=0.02, legs_rad=0.0, seed=3)
    other = MotionNoise.from_groups(arms_rad=0.04, waist_rad=0.02, legs_rad=0.0, seed=4)
    assert np.array_equal(again(7.3), noise(7.3)) and not np.array_equal(other(7.3), noise(7.3))


def test_arm_noise_is_kept_to_free_motion_away_from_contact_waypoints():
    from rwam_drake.planner import ExpertPlanner, Waypoint
    plan = [Waypoint(2.0, None), Waypoint(1.0, None, contact=True), Waypoint(1.0, None), Waypoint(3.0, None)]
    planner = ExpertPlanner(plan, ik=object())  # the gate needs the timing only
    # contact spans: the segments towards and away from waypoint 1, i.e. 2-4 s; ramps of 0.5 s around them
    gate = [planner.free_motion_gate(t) for t in (0.0, 1.5, 1.75, 2.0, 3.0, 4.0, 4.25, 4.5, 6.0)]
    assert gate == pytest.approx([1.0, 1.0, 0.5, 0.0, 0.0, 0.0, 0.5, 1.0, 1.0])
    noise = MotionNoise.from_groups(arms_rad=0.04, waist_rad=0.02, legs_rad=0.0, seed=3, arm_gate=planner.free_motion_gate)
    free = MotionNoise.from_groups(arms_rad=0.04, waist_rad=0.02, legs_rad=0.0, seed=3)
    assert np.all(noise(3.0)[g1.ARMS] == 0.0) and np.array_equal(noise(3.0)[g1.WAIST], free(3.0)[g1.WAIST])
    assert np.array_equal(noise(5.0), free(5.0))


def test_a_shifted_plan_fades_out_into_each_contact_and_back_in_after_it():
    from rwam_drake.planner import ExpertPlanner, Waypoint
    plan = [Waypoint(2.0, None), Waypoint(1.0, None, contact=True), Waypoint(1.0, None, contact=True),
            Waypoint(1.0, None), Waypoint(2.0, None), Waypoint(1.0, None)]
    planner = ExpertPlanner(plan, ik=object())  # the fade needs the timing only
    # waypoint k is approached over its own duration: into waypoint 1 over 2-3 s (1 -> 0 by minimum jerk),
    # held on to waypoint 2 (3-4 s) and away from it, clear of the object (4-5 s), back in over 5-7 s
    fade = [planner.contact_fade(t) for t in (0.0, 1.9, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0, 6.0, 7.0, 7.5, 9.0)]
    assert fade == pytest.approx([1.0, 1.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.5, 1.0, 1.0, 1.0])


def test_a_layout_shifted_expert_reaches_for_the_wrong_layout_but_labels_the_true_plans_targets():
    shifted = scenario(commander="expert_latent", task="plate_stack")
    shifted.commander.perturbation = MotionPerturbation(layout_shift_m=0.03)
    ep = run_episode(shifted, 6.0, progress=False)
    w, c = ep.world, ep.context
    assert w.label_logger is not None and w.plan_target_logger is not None
    labels = np.asarray(w.plan_target_logger.FindLog(c).data().T)[1:]  # row k + 1: emitted at k * 0.1 s
    # the true plan, from the commander's own knots and the pelvis it measured at each decision
    planner, cc = w.commander.planner, w.commander.GetMyContextFromRoot(c)
    knots = cc.get_discrete_state(w.commander._knots.index).value()[1:].reshape(w.commander._knots.shape)
    xyz, quat, _, _, _ = w.layer.layout.split(np.asarray(w.state_logger.FindLog(c).data()))
    tick = g1.CONTROL_PERIOD_S / g1.DECODER_TICKS_PER_ACTION
    lead = (g1.DECODER_TICKS_PER_ACTION - 2) * tick  # phase 3 of 5: the command recorded 0.1 s later (clean labels)
    true = np.array([planner.targets_at(k * 0.1 + lead, xyz[:, k], quat[:, k], knots) for k in range(len(labels))])
    # where the true plan goes (to the path IK's response to the pelvis logged a plant step apart)
    np.testing.assert_allclose(labels[:, :g1.NUM_BODY], true[:, g1.BODY], atol=0.01)
    hands_now = np.array([planner.targets_at(k * 0.1, xyz[:, k], quat[:, k], knots)[g1.HANDS] for k in range(len(labels))])
    np.testing.assert_allclose(labels[:, g1.NUM_BODY:], hands_now, atol=1e-9)  # the hand commands now, unshifted
    commands = np.asarray(w.target_logger.FindLog(c).data().T)[::5]  # 50 Hz: the command at each 0.1 s
    reached = commands[1:len(labels) + 1] - labels[:len(commands) - 1, :g1.NUM_BODY]  # where each action took it
    early, late = slice(5, 40), slice(52, 58)  # before the layout matters; reaching above the first plate
    assert np.abs(reached[early]).max() < 0.05 < np.abs(reached[late]).max()  # the codec's error; then the shift


def test_a_perturbed_expert_executes_noisy_latents_but_records_the_clean_correcting_ones():
    plain = scenario(commander="expert_latent")
    noisy = scenario(commander="expert_latent")
    noisy.commander.perturbation = MotionPerturbation(arms_rad=0.05, waist_rad=0.02, legs_rad=0.01, ramp_s=0.3)
    logs, on_plan = {}, {}
    for name, sc in (("plain", plain), ("noisy", noisy)):
        ep = run_episode(sc, 1.5, progress=False)
        w, c = ep.world, ep.context
        logs[name] = (action_log(w, c), np.asarray(w.label_logger.FindLog(c).data().T))
        on_plan[name] = None if w.on_plan_logger is None else np.asarray(w.on_plan_logger.FindLog(c).data().T)
    assert on_plan["plain"] is None  # an unperturbed run records no on-plan actions: its labels are on the plan
    executed, label = logs["plain"]
    assert np.array_equal(executed, label)  # no noise: the label is what ran
    executed, label = logs["noisy"]
    latent = slice(0, g1.LATENT_SIZE)
    assert np.abs(executed[5:, latent] - label[5:, latent]).max() > 0.05  # the noise reached the motion
    np.testing.assert_array_equal(executed[:, g1.LATENT_SIZE:], label[:, g1.LATENT_SIZE:])  # hands untouched
    # the clean expert's labels differ from the unperturbed run's: they correct the drift
    assert np.abs(label[8:, latent] - logs["plain"][1][8:, latent]).max() > 0.05
    # the on-plan actions are what the unperturbed expert emits: the plan's motion without the corrections
    off_label = np.abs(label[8:, latent] - logs["plain"][1][8:, latent]).mean()
    off_on_plan = np.abs(on_plan["noisy"][8:, latent] - logs["plain"][1][8:, latent]).mean()
    assert off_on_plan < 0.5 * off_label, (off_on_plan, off_label)
    np.testing.assert_array_equal(on_plan["noisy"][:, g1.LATENT_SIZE:], label[:, g1.LATENT_SIZE:])
