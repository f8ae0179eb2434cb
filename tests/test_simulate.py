"""The simulate command and determinism of whole episodes."""
import json
import subprocess
import sys


import pytest

from rwam_drake import simulate
from rwam_drake.episode import run_episode
from rwam_drake.scenario import WorldConfig
from rwam_drake.systems.camera import read_mp4
from worlds import scenario

SHORT_S = 1.5


def final_state_hex(seed: int) -> str:
    ep = run_episode(scenario(seed=seed), SHORT_S, progress=False)
    ctx = ep.world.plant.GetMyContextFromRoot(ep.context)
    return ep.world.plant.GetPositionsAndVelocities(ctx).tobytes().hex()


def test_same_seed_gives_identical_final_state_twice_in_one_process_and_in_another_process():
    a, b = final_state_hex(2), final_state_hex(2)
    assert a == b
    code = ("import sys; sys.path.insert(0, 'tests'); from test_simulate import final_state_hex; "
            "print(final_state_hex(2))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == a


def test_smoke_episode_writes_video_and_json_and_prints_the_result_line(tmp_path, capsys):
    video, js = tmp_path / "head.mp4", tmp_path / "out.json"
    assert simulate.main(["--task", "plate_stack", "--seed", "1", "--duration", "1.0", "--video", str(video),
                          "--json", str(js), "--no-progress"]) == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    assert line.startswith("task=plate_stack seed=1 success=False reason=timeout sim_s=1.0")
    data = json.loads(js.read_text())
    assert {"task", "seed", "success", "reason", "sim_s", "wall_s", "realtime_factor"} <= set(data)
    assert data["reason"] == "timeout" and data["realtime_factor"] > 0
    assert data["time_step_ms"] == 10.0  # plate_stack's own plant step
    frames = read_mp4(video)
    assert len(frames) == 10 and frames[0].shape == (224, 320, 3)  # the frames of the decisions at 0, 0.1, ..., 0.9 s
    # a real rendering: the brown table fills the middle of the view, not a blank image
    assert frames[0].std() > 20


@pytest.mark.parametrize("argv, needle", [
    (["--task", "plate_stacking"], "plate_stack"),
    (["--task", "plate_stack", "--policy", "random"], "expert"),
    (["--task", "plate_stack", "--duration", "-3"], "positive"),
    (["--task", "plate_stack", "--json", "/no/such/folder/x.json"], "does not exist"),
    (["--task", "plate_stack", "--time-step-ms", "0"], "0 < ms <= 10"),
    (["--task", "plate_stack", "--time-step-ms", "fast"], "expected milliseconds"),
    (["--task", "plate_stack", "--policy", "rolling", "--untrained", "--async"], "--async needs --latency"),
    (["--task", "plate_stack", "--policy", "expert", "--vision", "weights/vision"], "--vision applies to learned"),
    (["--task", "plate_stack", "--policy", "expert", "--codec", "weights/codec"], "the scripted expert uses no codec"),
    (["--task", "plate_stack", "--policy", "rolling", "--untrained", "--checkpoint", "weights/policy"], "exclude each other"),
])
def test_bad_arguments_exit_2_listing_valid_choices(argv, needle, capsys):
    with pytest.raises(SystemExit) as e:
        simulate.main(argv)
    assert e.value.code == 2
    assert needle in capsys.readouterr().err


@pytest.mark.parametrize("task", ["plate_stack", "bead_pour"])
def test_every_periodic_update_falls_on_a_plant_step(task):
    """The whole-body layer (100 Hz), the decoder (50 Hz) and the camera/policy (10 Hz) periods are whole
    multiples of each task's default plant step, so no command changes between two plant steps."""
    from rwam_drake.world import build_world
    world = build_world(scenario(task, commander="rolling"))
    step = world.plant.time_step()
    assert step == {"plate_stack": 0.01, "bead_pour": 0.005}[task]
    periods = {}
    for system in world.diagram.GetSystems():
        attr = system.GetUniquePeriodicDiscreteUpdateAttribute() if hasattr(system, "GetUniquePeriodicDiscreteUpdateAttribute") else None
        if attr is not None:
            periods[system.get_name()] = attr.period_sec()
    assert {"whole_body_layer", "sonic_decoder", "rolling_wam_policy"} <= set(periods)
    for name, period in periods.items():
        assert abs(period / step - round(period / step)) < 1e-9, (name, period)


def test_the_frozen_parts_flags_reach_the_commander_and_a_policy_refuses_an_encoder_it_was_not_trained_with(tmp_path, capsys):
    import shutil
    from rwam_drake.io import weights_dir
    p = simulate.make_parser()
    args = p.parse_args(["--task", "plate_stack", "--policy", "rolling", "--codec", "c", "--vision", "v"])
    c = simulate.scenario_from_args(p, args).commander
    assert (c.codec_dir, c.vision_dir) == ("c", "v")
    args = p.parse_args(["--task", "plate_stack", "--policy", "expert_latent", "--codec", "c"])
    assert simulate.scenario_from_args(p, args).commander.codec_dir == "c"  # the demonstrations' path
    other = tmp_path / "vision"  # a frame encoder with other weights than the policy was trained with
    shutil.copytree(weights_dir("vision"), other)
    (other / "vision.safetensors").write_bytes((other / "vision.safetensors").read_bytes() + b" ")  # another digest
    assert simulate.main(["--task", "doll_place", "--vision", str(other), "--duration", "0.2", "--no-progress"]) != 0
    err = capsys.readouterr().err
    assert "field 'vision_sha256'" in err and str(other) in err and "--vision" in err
