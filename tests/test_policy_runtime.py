"""The policy runtime without Drake: LeRobot-style ``reset`` / ``select_action`` / ``predict_action_chunk``
in a plain loop, the same actions as the Drake adapter, the state packed losslessly, clear errors."""
import subprocess
import sys

import numpy as np
import pytest

from rwam_drake import g1
from rwam_drake.policy import IMAGE_KEY, STATE_KEY, WamPolicy, load_policy_model, parse_latency_ms
from rwam_drake.vision import load_vision
from rwam_drake.wam import WindowSampler


@pytest.fixture(scope="module")
def parts():
    return load_policy_model(untrained=True, seed=3)[0], load_vision()[0]


def observation(seed=0):
    rng = np.random.default_rng(seed)
    return {IMAGE_KEY: rng.integers(0, 256, (g1.IMAGE_HEIGHT, g1.IMAGE_WIDTH, 3), dtype=np.uint8),
            STATE_KEY: g1.default_joint_positions()}


def test_runtime_in_a_plain_loop_plays_each_chunk_and_replans_when_it_is_used_up(parts):
    model, vision = parts
    policy = WamPolicy(model, vision, "stack the plates", seed=5)
    calls = []

    def observe():  # called only when the policy replans
        calls.append(policy.clock_s)
        return observation()

    actions = np.array([policy.select_action(observe) for _ in range(33)])
    assert actions.shape == (33, g1.ACTION_SIZE) and np.all(np.isfinite(actions))
    assert [round(t, 6) for t in calls] == [0.0, 1.6, 3.2]
    assert [r.mode for r in policy.replans] == ["init", "rolling", "rolling"]
    assert policy.state.stamp == 33 and policy.state.cycle == 3
    # the first 16 actions are the first cycle's chunk, as the sampler computes it
    sampler = WindowSampler(model, method="rolling", seed=5)
    out = sampler.cycle(sampler.blank_window(), policy.encode(observation()), 0, 5)
    np.testing.assert_array_equal(actions[:16], out.action_chunk.astype(np.float64))
    # reset: the same seed gives the same actions again
    policy.reset()
    again = np.array([policy.select_action(observation()) for _ in range(20)])
    np.testing.assert_array_equal(again, actions[:20])


def test_a_joint_targets_model_emits_the_codec_latent_of_the_line_to_its_target(parts):
    from rwam_drake.codec import load_codec
    from rwam_drake.policy import COMMAND_KEY
    from rwam_drake.wam import MoTDenoiser, WamConfig
    vision = parts[1]
    cfg = parts[0].config.replace(action_space="joint_targets", action_dim=g1.TARGET_ACTION_SIZE)
    torch = pytest.importorskip("torch")
    with torch.random.fork_rng():
        torch.manual_seed(0)
        model = MoTDenoiser(cfg).eval()
    codec, _ = load_codec()
    policy = WamPolicy(model, vision, "stack the plates", seed=1, codec=codec)
    command = g1.default_joint_positions()[g1.BODY] + 0.01
    obs = {**observation(), COMMAND_KEY: command}
    action = policy.select_action(obs)
    assert action.shape == (g1.ACTION_SIZE,)
    row = policy.state.chunk[0]
    assert row.shape == (g1.TARGET_ACTION_SIZE,)
    line = command + (row[g1.TARGET_BODY] - command) * (np.arange(1, 6)[:, None] / 5.0)
    np.testing.assert_array_equal(action[g1.ACTION_LATENT], codec.encode(line, command))
    np.testing.assert_array_equal(action[g1.ACTION_HANDS], row[g1.TARGET_HANDS])
    # the latent is relative to the decoder: another command, another latent for the same target
    other = WamPolicy(model, vision, "stack the plates", seed=1, codec=codec)
    moved = other.select_action({**observation(), COMMAND_KEY: command + 0.05})
    assert np.array_equal(other.state.chunk[0], row) and not np.array_equal(moved, action)
    with pytest.raises(ValueError, match="observation.command"):
        WamPolicy(model, vision, "stack the plates").select_action(observation())
    with pytest.raises(ValueError, match="'action_dim' is 78, but action_space 'joint_targets' needs 43"):
        WamPolicy(parts[0].__class__(cfg.replace(action_dim=78)), vision, "stack")


def test_predict_action_chunk_advances_the_window_and_leaves_the_queue(parts):
    model, vision = parts
    policy = WamPolicy(model, vision, "stack the plates")
    first = policy.predict_action_chunk(observation())
    second = policy.predict_action_chunk(observation())
    assert first.shape == second.shape == (16, g1.ACTION_SIZE)
    assert not np.array_equal(first, second)
    assert [r.mode for r in policy.replans] == ["init", "rolling"]
    assert policy.state.cycle == 2 and policy.state.stamp == 0 and policy.state.cursor == 16


def test_runtime_and_drake_adapter_emit_the_same_actions(parts):
    from test_policy_system import Standalone
    from rwam_drake.world import build_world
    from worlds import scenario
    model, vision = parts
    world = build_world(scenario())
    state = world.plant.GetPositionsAndVelocities(world.plant.CreateDefaultContext(), world.instance)
    p = Standalone(world, model, vision, latency_ms=50)
    policy = WamPolicy(model, vision, "stack the plates", latency_ms=50)
    obs = {IMAGE_KEY: np.zeros((g1.IMAGE_HEIGHT, g1.IMAGE_WIDTH, 3), np.uint8), STATE_KEY: p.pol.layout.split(state)[2]}
    for k in range(100):  # 2 s at the 20 ms latency tick
        a = policy.select_action(obs)
        p.sim.AdvanceTo(k * policy.tick_s + 1e-6)
        np.testing.assert_array_equal(p.output("action"), a, err_msg=f"tick {k}")
    assert [r.latency_ms for r in policy.replans] == pytest.approx([r.latency_ms for r in p.replans()])
    assert [r.latency_ms for r in policy.replans] == pytest.approx([60.0, 60.0])


def emission_times(policy, seconds):
    """Times (s) at which ``policy`` emitted a new action, ticking it every ``tick_s`` for ``seconds``."""
    times, stamp = [], 0
    for k in range(int(round(seconds / policy.tick_s))):
        policy.select_action(observation())
        if policy.state.stamp != stamp:
            stamp = policy.state.stamp
            times.append(round(k * policy.tick_s, 6))
    return times


def test_blocking_execution_pauses_for_the_latency_and_asynchronous_execution_does_not(parts):
    model, vision = parts
    blocking = WamPolicy(model, vision, "stack the plates", latency_ms=300)
    eager = WamPolicy(model, vision, "stack the plates", latency_ms=300, asynchronous=True)
    t_block, t_async = emission_times(blocking, 5.0), emission_times(eager, 5.0)
    # blocking: each chunk waits out its 300 ms after the one before is used up (0.3 s + 1.6 s per cycle)
    assert t_block[0] == pytest.approx(0.3) and t_block[16] == pytest.approx(2.2) and t_block[32] == pytest.approx(4.1)
    # asynchronous: after the first chunk the next cycle starts 3 actions early, and actions never pause
    assert t_async[0] == pytest.approx(0.3) and np.allclose(np.diff(t_async), 0.1)
    assert [round(r.t, 6) for r in eager.replans] == [0.0, 1.6, 3.2, 4.8]  # 0.3 s + 13 actions, then every 16
    assert [r.mode for r in eager.replans] == ["init", "rolling", "rolling", "rolling"]
    assert [round(r.t, 6) for r in blocking.replans] == [0.0, 1.9, 3.8]
    # at the paper's latencies, which are not whole control periods, the early start rounds up: no pause either
    for lat_ms, lead in ((215, 3), (978, 10), (548, 6)):
        paper = WamPolicy(model, vision, "stack the plates", latency_ms=lat_ms, asynchronous=True)
        t_paper = emission_times(paper, 3.6)
        assert np.allclose(np.diff(t_paper), 0.1), lat_ms
        assert round(paper.replans[1].t, 6) == pytest.approx(t_paper[0] + (16 - lead) * 0.1), lat_ms
    with pytest.raises(ValueError, match="asynchronous"):
        from rwam_drake.scenario import PolicyConfig, Scenario
        Scenario(task="plate_stack", commander=PolicyConfig(untrained=True, asynchronous=True)).validate()
    with pytest.raises(ValueError, match="commander.align_async"):
        Scenario(task="plate_stack", commander=PolicyConfig(untrained=True, latency_ms=300, align_async=True)).validate()


def test_aligned_asynchronous_execution_skips_the_actions_whose_moment_has_passed(parts):
    model, vision = parts
    aligned = WamPolicy(model, vision, "stack the plates", latency_ms=300, asynchronous=True, align_async=True)
    cursors = {}
    for k in range(int(round(5.0 / aligned.tick_s))):
        aligned.select_action(observation())
        cursors[round(k * aligned.tick_s, 6)] = aligned.state.cursor
    # the first early cycle at 1.6 s plans from then; its chunk takes effect at 1.9 s from its fourth action
    assert cursors[1.9] == 4 and cursors[1.8] == 16
    # each later chunk lasts 13 actions, so cycles come every 1.3 s, and the robot never pauses
    assert [round(r.t, 6) for r in aligned.replans] == [0.0, 1.6, 2.9, 4.2]
    with pytest.raises(ValueError, match="align_async"):
        WamPolicy(model, vision, "stack the plates", latency_ms=300, align_async=True)


def test_state_packs_into_one_vector_and_back_losslessly(parts):
    model, vision = parts
    policy = WamPolicy(model, vision, "stack the plates")
    for _ in range(18):
        policy.select_action(observation())
    vec = policy.pack_state(policy.state)
    assert vec.shape == (policy.state_size,) and vec.dtype == np.float64
    back = policy.unpack_state(vec)
    np.testing.assert_array_equal(policy.pack_state(back), vec)
    assert (back.cycle, back.cursor, back.stamp) == (policy.state.cycle, policy.state.cursor, policy.state.stamp)
    with pytest.raises(ValueError, match="state vector"):
        policy.unpack_state(vec[:-1])


def test_bad_observations_name_what_is_wrong(parts):
    model, vision = parts
    policy = WamPolicy(model, vision, "stack the plates")
    with pytest.raises(ValueError, match=STATE_KEY):
        policy.select_action({IMAGE_KEY: observation()[IMAGE_KEY]})
    with pytest.raises(ValueError, match="uint8 RGB"):
        policy.select_action({**observation(), IMAGE_KEY: np.zeros((112, 160, 3), np.uint8)})
    with pytest.raises(ValueError, match="43 joint positions"):
        policy.select_action({**observation(), STATE_KEY: np.zeros(29)})
    with pytest.raises(ValueError, match="NaN"):
        policy.select_action({**observation(), STATE_KEY: np.full(43, np.nan)})


def test_a_model_with_the_72_d_state_conditions_on_the_command_lead_and_needs_the_command():
    from rwam_drake.policy import COMMAND_KEY
    from rwam_drake.wam import WamConfig
    model = load_policy_model(untrained=True, config=WamConfig(state_dim=g1.COMMAND_STATE_DIM))[0]
    policy = WamPolicy(model, load_vision()[0], "stack the plates")
    with pytest.raises(ValueError, match=COMMAND_KEY):
        policy.select_action(observation())
    q = g1.default_joint_positions()
    command = q[:g1.NUM_BODY] + 0.05
    obs = policy.encode({**observation(), COMMAND_KEY: command})
    np.testing.assert_allclose(obs.state[:43], q, atol=1e-6)
    np.testing.assert_allclose(obs.state[43:], 0.05, atol=1e-6)  # the command's lead over the body joints


def test_latency_is_one_convention_in_milliseconds():
    assert parse_latency_ms("30") == 30.0 and parse_latency_ms(30) == 30.0
    assert parse_latency_ms("none") is None and parse_latency_ms(0) is None and parse_latency_ms(None) is None
    assert parse_latency_ms("measured") == "measured"
    for bad in ("-1", "fast", "nan"):
        with pytest.raises(ValueError, match="latency"):
            parse_latency_ms(bad)


def test_the_runtime_and_the_planner_import_no_pydrake():
    code = "import sys, rwam_drake.policy, rwam_drake.planner, rwam_drake.g1, rwam_drake.io; assert 'pydrake' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


def test_the_compute_time_is_the_policys_work_not_reading_the_sensors(parts, monkeypatch):
    """In simulation, reading the observation renders the camera: that is the simulator's cost, not the
    planner's. A fake clock that only observe() advances must show zero compute time."""
    import rwam_drake.policy as policy_module
    clock = [100.0]
    monkeypatch.setattr(policy_module.time, "perf_counter", lambda: clock[0])
    model, vision = parts
    policy = WamPolicy(model, vision, "stack the plates")

    def observe():
        clock[0] += 5.0  # a slow camera
        return observation()

    policy.select_action(observe)
    assert [r.compute_ms for r in policy.replans] == [0.0]
