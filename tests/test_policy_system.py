"""RollingWamPolicy and SonicDecoder as Drake systems, the learned-policy diagram, determinism and bad input."""
import json
import subprocess
import sys

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput
from pydrake.systems.sensors import ImageDepth32F, ImageRgba8U

from rwam_drake.wam.presets import WAM_T
from rwam_drake import g1, simulate
from rwam_drake.codec import load_codec
from rwam_drake.episode import run_episode
from rwam_drake.policy import WamPolicy, load_policy_model
from rwam_drake.scenario import PolicyConfig, Scenario
from rwam_drake.systems.policy import RollingWamPolicy, replan_records
from rwam_drake.systems.sonic import SonicDecoder
from rwam_drake.vision import load_vision
from rwam_drake.wam import WamConfig, save_checkpoint
from rwam_drake.wam.model import MoTDenoiser
from rwam_drake.world import build_world
from worlds import scenario

SHORT_S = 1.0


@pytest.fixture(scope="module")
def world():
    return build_world(scenario())


@pytest.fixture(scope="module")
def model():
    return load_policy_model(untrained=True, seed=3)[0]


@pytest.fixture(scope="module")
def vision():
    return load_vision()[0]


class Standalone:
    """The policy alone in a Simulator (no physics), its inputs fixed, a logger on its ``replan`` port."""

    def __init__(self, world, model, vision, image=None, state=None, instruction="stack the plates", **kw):
        b = DiagramBuilder()
        self.runtime = WamPolicy(model, vision, instruction, **kw)
        self.pol = b.AddSystem(RollingWamPolicy(world.plant, world.instance, self.runtime))
        self.log = LogVectorOutput(self.pol.GetOutputPort("replan"), b, g1.CONTROL_PERIOD_S)
        diagram = b.Build()
        self.root = diagram.CreateDefaultContext()
        self.ctx = self.pol.GetMyMutableContextFromRoot(self.root)
        self.pol.GetInputPort("camera_image").FixValue(self.ctx, ImageRgba8U(320, 224) if image is None else image)
        if state is None:
            state = world.plant.GetPositionsAndVelocities(world.plant.CreateDefaultContext(), world.instance)
        self.pol.GetInputPort("robot_state").FixValue(self.ctx, state)
        self.sim = Simulator(diagram, self.root)
        self.sim.Initialize()

    def stamps(self, times):
        out = []
        for t in times:
            self.sim.AdvanceTo(t)
            out.append(int(self.pol.GetOutputPort("action_stamp").Eval(self.ctx)[0]))
        return out

    def output(self, name):
        return self.pol.GetOutputPort(name).Eval(self.ctx)

    def replans(self):
        return replan_records(self.runtime, self.log.FindLog(self.root).data(), self.pol.get_policy_state(self.ctx))


def test_policy_emits_one_action_per_period_and_replans_when_the_chunk_is_used_up(world, model, vision):
    p = Standalone(world, model, vision)
    assert p.stamps([0.05, 0.15, 1.55, 1.65, 3.25]) == [1, 2, 16, 17, 33]
    assert [r.mode for r in p.replans()] == ["init", "rolling", "rolling"]
    assert [round(r.t, 6) for r in p.replans()] == [0.0, 1.6, 3.2]
    a = p.output("action")
    assert a.shape == (78,) and np.all(np.isfinite(a))
    sig = p.output("window_noise_levels")
    # the held window sits at the rolling levels: increasing noise, the newest chunk at sigma = 1
    assert sig.shape == (5,) and np.all(np.diff(sig) > 0) and sig[-1] == 1.0
    assert p.pol.GetOutputPort("predicted_video_latents").size() == 5 * 256
    # the sampler's whole state is in the context: cycle index 3 after three cycles
    s = p.pol.get_policy_state(p.ctx)
    assert (s.cycle, s.seed, s.window.initialized) == (3, 0, True)


@pytest.mark.parametrize("method, n_video", [("joint", 1), ("fast", 0)])
def test_the_same_system_runs_joint_and_fast_by_configuration(world, model, vision, method, n_video):
    p = Standalone(world, model, vision, method=method)
    assert p.stamps([0.05, 1.65]) == [1, 17]
    assert [r.mode for r in p.replans()] == [method, method]
    assert p.pol.GetOutputPort("predicted_video_latents").size() == n_video * 256
    assert p.pol.GetOutputPort("window_noise_levels").size() == 1


def test_fixed_latency_holds_the_last_command_until_the_chunk_takes_effect(world, model, vision):
    p = Standalone(world, model, vision, latency_ms=50)  # 50 ms -> 3 ticks of 20 ms
    assert p.stamps([0.05, 0.07, 1.65, 1.69, 1.75]) == [0, 1, 16, 16, 17]
    assert [round(r.latency_ms, 6) for r in p.replans()] == [60.0, 60.0]
    ref = Standalone(world, model, vision)
    ref.sim.AdvanceTo(0.05)
    late = Standalone(world, model, vision, latency_ms=50)
    late.sim.AdvanceTo(0.07)
    np.testing.assert_array_equal(late.output("action"), ref.output("action"))  # same chunk, later


def test_decoder_passes_clipped_hands_through_and_holds_after_five_ticks(world):
    dec = SonicDecoder(world.plant, world.instance, load_codec()[0])
    ctx = dec.CreateDefaultContext()
    pc = world.plant.CreateDefaultContext()
    dec.GetInputPort("robot_state").FixValue(ctx, world.plant.GetPositionsAndVelocities(pc, world.instance))
    action = np.r_[np.zeros(64), np.full(14, 10.0)]
    dec.GetInputPort("action").FixValue(ctx, action)
    dec.GetInputPort("action_stamp").FixValue(ctx, [0.0])
    sim = Simulator(dec, ctx)
    sim.Initialize()
    sim.AdvanceTo(0.05)  # stamp 0: no action yet -> standing pose
    np.testing.assert_allclose(dec.GetOutputPort("body_targets_rad").Eval(ctx), g1.default_joint_positions()[g1.BODY])
    dec.GetInputPort("action_stamp").FixValue(ctx, [1.0])
    outs = []
    for k in range(7):
        sim.AdvanceTo(0.061 + 0.02 * k)
        outs.append(dec.GetOutputPort("body_targets_rad").Eval(ctx).copy())
    assert ctx.get_discrete_state(0).value()[1] == 4  # the latent's five phases 0-4 were decoded
    np.testing.assert_array_equal(outs[4], outs[6])  # held after the 5 targets
    from rwam_drake import robots
    lim = robots.urdf_limits()
    np.testing.assert_allclose(dec.GetOutputPort("hand_targets_rad").Eval(ctx),
                               [min(10.0, lim[n]["upper"]) for n in g1.HAND_JOINTS])


def run_digest(seed=1, policy="rolling"):
    return run_episode(scenario(seed=seed, commander=policy), SHORT_S, progress=False).digests


def test_same_seed_gives_identical_actions_and_state_in_one_process_and_in_another_process():
    a, b = run_digest(), run_digest()
    assert a["actions_sha256"] == b["actions_sha256"] and a["final_state_sha256"] == b["final_state_sha256"]
    assert a["actions_logged"] >= 10 and a["untrained"]
    code = ("import sys; sys.path.insert(0, 'tests'); from test_policy_system import run_digest; "
            "d = run_digest(); print(d['actions_sha256'], d['final_state_sha256'])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1].split() == [a["actions_sha256"], a["final_state_sha256"]]
    assert run_digest(seed=2)["actions_sha256"] != a["actions_sha256"]


def test_cli_learned_policy_without_a_shipped_model_needs_a_checkpoint_or_untrained_and_json_has_the_digests(
        tmp_path, capsys):
    with pytest.raises(SystemExit) as e:  # the shipped policy is a Rolling-WAM: no joint one ships
        simulate.main(["--task", "plate_stack", "--policy", "joint"])
    assert e.value.code == 2 and "--untrained" in capsys.readouterr().err
    js = tmp_path / "out.json"
    assert simulate.main(["--task", "plate_stack", "--policy", "fast", "--untrained", "--latency", "30",
                          "--duration", "0.5", "--json", str(js), "--no-progress"]) == 0
    cap = capsys.readouterr()
    assert "UNTRAINED" in cap.out and "randomly initialised" in cap.err
    data = json.loads(js.read_text())
    assert len(data["actions_sha256"]) == 64 and len(data["final_state_sha256"]) == 64
    assert data["untrained"] and data["replans"][0]["latency_ms"] == pytest.approx(40.0)


# ------------------------------------------------------------------ bad input
def test_image_of_wrong_shape_names_the_port(world, model, vision):
    with pytest.raises(ValueError, match="camera_image.*320x224"):
        Standalone(world, model, vision, image=ImageRgba8U(160, 112)).sim.AdvanceTo(0.01)


def test_image_of_wrong_pixel_type_is_refused_when_wired_naming_the_port(world, model, vision):
    from pydrake.common.value import Value
    from pydrake.systems.primitives import ConstantValueSource
    b = DiagramBuilder()
    pol = b.AddSystem(RollingWamPolicy(world.plant, world.instance, WamPolicy(model, vision, "stack the plates")))
    src = b.AddSystem(ConstantValueSource(Value(ImageDepth32F(320, 224))))  # float depth, not RGBA uint8
    with pytest.raises(Exception, match="camera_image"):
        b.Connect(src.get_output_port(0), pol.GetInputPort("camera_image"))


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_nan_or_inf_in_the_state_names_the_port(world, model, vision, bad):
    state = world.plant.GetPositionsAndVelocities(world.plant.CreateDefaultContext(), world.instance)
    state[10] = bad
    with pytest.raises(ValueError, match="robot_state"):
        Standalone(world, model, vision, state=state).sim.AdvanceTo(0.01)


def test_a_command_state_model_left_without_the_decoder_command_names_the_port(world, vision):
    command_model = load_policy_model(untrained=True, config=WamConfig(state_dim=g1.COMMAND_STATE_DIM))[0]
    with pytest.raises(ValueError, match="body_command_rad"):
        Standalone(world, command_model, vision).sim.AdvanceTo(0.01)


def test_empty_instruction_names_the_field(world, model, vision):
    with pytest.raises(ValueError, match="instruction"):
        Standalone(world, model, vision, instruction="  ")


def test_missing_checkpoint_and_no_checkpoint_are_clear(tmp_path):
    with pytest.raises(FileNotFoundError, match="config.json"):
        load_policy_model(tmp_path / "nope")
    with pytest.raises(ValueError, match="--untrained"):
        load_policy_model(None)


def test_checkpoint_whose_config_does_not_match_the_diagram_names_the_field(tmp_path):
    cfg = WAM_T()  # video_tokens 4, video_dim 8: not the frame encoder's 16 x 16
    save_checkpoint(tmp_path / "tiny", MoTDenoiser(cfg), cfg)
    with pytest.raises(ValueError, match="video_tokens"):
        load_policy_model(tmp_path / "tiny")
    with pytest.raises(ValueError, match="video_tokens"):
        build_world(Scenario(commander=PolicyConfig(checkpoint=str(tmp_path / "tiny"))))
