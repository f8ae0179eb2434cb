"""The typed scenario (YAML in and out), the one latency convention of the command lines, atomic writes,
and progress bars that stay out of log files."""
import json
import subprocess
import sys

import pytest

from rwam_drake import simulate
from rwam_drake.experiments import loop_bench
from rwam_drake.io import atomic_write, atomic_write_json, progress_bar
from rwam_drake.scenario import (ExpertConfig, ExpertLatentConfig, MotionPerturbation, PolicyConfig, Scenario, WorldConfig,
                                 plant_config)


def test_a_scenario_round_trips_through_yaml_and_a_file(tmp_path):
    s = Scenario(task="bead_pour", seed=7,
                 commander=PolicyConfig(method="joint", untrained=True, latency_ms="measured", instruction="pour it"),
                 world=WorldConfig(plant=plant_config("bead_pour", 0.002), keep_frames=False))
    assert Scenario.from_yaml(s.to_yaml()) == s
    p = Scenario(commander=ExpertLatentConfig(perturbation=MotionPerturbation(arms_rad=0.03, legs_rad=0.01, seed=4)))
    assert Scenario.from_yaml(p.to_yaml()) == p
    assert "commander: !PolicyConfig" in s.to_yaml() and "commander: !ExpertLatentConfig" in p.to_yaml()
    s.save(tmp_path / "run.yaml")
    assert Scenario.load(tmp_path / "run.yaml") == s


@pytest.mark.parametrize("text, needle", [
    ("tsk: plate_stack", "tsk"),                          # a misspelt field is named
    ("task: plate_stacking", "plate_stack"),              # an unknown task lists the valid ones
    ("commander: !Random {}", "Random"),                  # an unknown commander type is named
    ("commander: !PolicyConfig {method: warp}", "rolling"),  # an unknown method lists the valid ones
    ("commander: !PolicyConfig {}\nworld: {camera: false}", "world.camera"),
    ("commander: !PolicyConfig {latency_ms: -5}", "latency"),
    ("commander: !ExpertLatentConfig {perturbation: {arms_rad: -0.1}}", "perturbation.arms_rad"),
    ("commander: !ExpertLatentConfig {perturbation: {layout_shift_m: -0.01}}", "perturbation.layout_shift_m"),
    ("commander: !ExpertConfig {perturbation: {arms_rad: 0.03}}", "perturbation"),  # only expert_latent perturbs
    ("commander: {plan_offset_m: [0.0, 0.01]}", "3 finite numbers"),
    ("commander: !PolicyConfig {plan_offset_m: [0.0, 0.0, 0.01]}", "plan_offset_m"),  # the expert's probe only
    ("commander: {grip_slack_m: 0.2}", "grip_slack_m"),
    ("commander: !ReplayConfig {}", "commander.data"),
])
def test_a_bad_scenario_names_the_field(text, needle):
    with pytest.raises(ValueError, match=needle):
        Scenario.from_yaml(text).validate()


def test_the_expert_plans_from_object_poses_shifted_by_the_plan_offset(monkeypatch):
    from types import SimpleNamespace

    import numpy as np

    from rwam_drake import planner, world
    from rwam_drake.tasks import make_task
    monkeypatch.setattr(planner, "ExpertPlanner", lambda plan: plan)  # the poses the plan was made from
    task = make_task("plate_stack", 3)
    task.make_expert_plan = lambda poses: poses
    true = task.initial_object_poses()
    for offset in ([0.0, 0.0, 0.0], [0.004, -0.01, 0.005]):
        planned = world._planner(SimpleNamespace(task=task, scenario=Scenario(commander=ExpertConfig(plan_offset_m=offset))))
        for name, T in true.items():
            assert np.allclose(planned[name][:3, 3] - T[:3, 3], offset) and np.allclose(planned[name][:3, :3], T[:3, :3])
    assert np.allclose(task.initial_object_poses()["plate_left"], true["plate_left"])  # the scene is not moved


def test_a_loosened_grip_moves_each_palm_out_and_turns_both_only_where_the_hands_touch(monkeypatch):
    from types import SimpleNamespace

    import numpy as np

    from rwam_drake import planner, world
    from rwam_drake.tasks import make_task
    monkeypatch.setattr(planner, "ExpertPlanner", lambda plan: plan)
    task = make_task("plate_stack", 3)
    plain = world._planner(SimpleNamespace(task=task, scenario=Scenario()))
    loose = world._planner(SimpleNamespace(task=task, scenario=Scenario(commander=ExpertConfig(grip_slack_m=0.01))))
    turned = world._planner(SimpleNamespace(task=task, scenario=Scenario(
        commander=ExpertConfig(grip_yaw_rad=np.deg2rad(90 - 1e-9)))))
    gap = lambda wp: np.linalg.norm(np.subtract(*[T[:3, 3] for T in wp.palms.values()]))  # noqa: E731
    touching = [i for i, wp in enumerate(plain) if wp.contact]
    assert touching and all(np.isclose(gap(loose[i]) - gap(plain[i]), 0.02) for i in touching)
    for i in touching:  # a quarter turn: the palms, once across y, now lie across x about the same midpoint
        a, b = [T[:3, 3] for T in turned[i].palms.values()]
        assert np.isclose(abs(a[0] - b[0]), gap(plain[i]), atol=1e-6) and np.isclose(a[1], b[1], atol=1e-6)
        assert np.allclose((a + b) / 2, sum(T[:3, 3] for T in plain[i].palms.values()) / 2)
    for i, wp in enumerate(plain):
        if not wp.contact and wp.palms is not None:
            assert all(np.array_equal(loose[i].palms[f], T) for f, T in wp.palms.items())


def test_simulate_runs_a_saved_scenario_and_records_it(tmp_path, capsys):
    path, js = tmp_path / "run.yaml", tmp_path / "out.json"
    assert simulate.main(["--task", "plate_stack", "--seed", "4", "--duration", "0.3", "--save-scenario", str(path),
                          "--no-progress"]) == 0
    first = capsys.readouterr().out.strip().splitlines()[-1]
    assert Scenario.load(path).seed == 4
    assert simulate.main(["--scenario", str(path), "--duration", "0.3", "--json", str(js), "--no-progress"]) == 0
    assert capsys.readouterr().out.strip().splitlines()[-1].split(" wall_s")[0] == first.split(" wall_s")[0]
    assert Scenario.from_yaml(json.loads(js.read_text())["scenario"]) == Scenario.load(path).resolved()  # its plant written in
    # a flag beside the file overrides its field, and is checked as the file's fields are
    assert simulate.main(["--scenario", str(path), "--seed", "5", "--duration", "0.3", "--json", str(js),
                          "--no-progress"]) == 0
    ran = Scenario.from_yaml(json.loads(js.read_text())["scenario"])
    assert ran.seed == 5 and ran.task == "plate_stack" and ran.world == Scenario.load(path).resolved().world
    with pytest.raises(SystemExit):  # an override that cannot work names the field
        simulate.main(["--scenario", str(path), "--policy", "rolling", "--untrained", "--async", "--no-progress"])
    assert "commander.asynchronous" in capsys.readouterr().err
    blind = tmp_path / "blind.yaml"  # --video of a world without a camera: refused before the episode runs
    Scenario(task="plate_stack", world=WorldConfig(camera=False)).save(blind)
    with pytest.raises(SystemExit):
        simulate.main(["--scenario", str(blind), "--video", str(tmp_path / "v.mp4"), "--no-progress"])
    assert "world.camera false" in capsys.readouterr().err


def test_the_world_is_drakes_own_configs_and_a_bad_one_names_its_field(tmp_path):
    s = Scenario()
    w, plant = s.world, s.plant()
    assert w.plant is None  # the task's own plant
    assert (plant.time_step, plant.discrete_contact_approximation, plant.sap_near_rigid_threshold) == (0.01, "sap", 0.1)
    assert (w.head_camera.width, w.head_camera.height, w.camera_period_s) == (320, 224, 0.1)
    for text, needle in (("world: {plant: {time_step: -1}}", "world.plant.time_step"),
                         ("world: {plant: {discrete_contact_approximation: lagged}}", "sap"),
                         ("world: {head_camera: {width: 640}}", "320x224"),
                         ("world: {head_camera: {X_PB: {translation: [0, 0, 1]}}}", "X_PB"),
                         ("world: {head_camera: {output_delay: 0.05}}", "output_delay.*not used")):
        with pytest.raises(ValueError, match=needle):
            Scenario.from_yaml(text).validate()
    for text in ("", "task: [unclosed", "seed: zero"):
        with pytest.raises(ValueError, match="scenario"):
            Scenario.from_yaml(text)


def test_latency_30_means_30_ms_in_every_command():
    sim = simulate.make_parser().parse_args(["--task", "plate_stack", "--policy", "rolling", "--latency", "30"])
    assert sim.latency == 30.0
    from rwam_drake.cli import latency_ms
    assert latency_ms("30") == 30.0 and latency_ms("measured") == "measured" and latency_ms("none") is None
    # loop_bench parses with the same function: 30 is milliseconds there too
    import argparse
    p = argparse.ArgumentParser()
    loop_bench.add_latency_arg(p)
    assert p.parse_args(["--latency", "30"]).latency == 30.0


def test_an_interrupted_write_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "results.json"
    atomic_write_json(target, {"ok": 1})

    def crash(tmp):
        with open(tmp, "w") as f:
            f.write("{half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        atomic_write(target, crash)
    assert json.loads(target.read_text()) == {"ok": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["results.json"]


def test_progress_bars_stay_silent_when_stderr_is_not_a_terminal():
    code = ("from rwam_drake.io import progress_bar\n"
            "bar = progress_bar(True, total=50)\n"
            "[bar.update(1) for _ in range(50)]\nbar.close()")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stderr == ""
    assert progress_bar(False, total=3).disable


def test_flags_beside_a_scenario_file_override_it_even_back_to_their_defaults(tmp_path, capsys):
    path, js = tmp_path / "run.yaml", tmp_path / "out.json"
    Scenario(task="doll_place", seed=3, commander=PolicyConfig(method="rolling", untrained=True, latency_ms=30.0),
             world=WorldConfig(plant=plant_config("doll_place", 0.002))).save(path)
    assert simulate.main(["--scenario", str(path), "--seed", "0", "--latency", "none", "--time-step-ms", "5",
                          "--policy", "joint", "--duration", "0.2", "--json", str(js), "--no-progress"]) == 0
    ran = Scenario.from_yaml(json.loads(js.read_text())["scenario"])
    assert (ran.seed, ran.commander.latency_ms, ran.world.plant.time_step) == (0, None, 0.005)
    assert (ran.name, ran.commander.untrained) == ("joint", True)  # another method keeps the file's settings


def test_a_scenario_in_the_older_format_names_the_new_one():
    for text in ("commander: rolling\npolicy: {untrained: true}", "world: {time_step_s: 0.002}",
                 "expert_plan_offset_m: [0, 0, 0.01]"):
        with pytest.raises(ValueError, match="older scenario format.*PolicyConfig"):
            Scenario.from_yaml(text)


def test_each_task_has_its_own_plant_and_a_file_that_sets_part_of_one_keeps_the_rest():
    """bead_pour keeps the 5 ms step at Drake's near-rigid threshold its expert was built at; the others step
    at 10 ms (docs/results/physics_step_probe). A file's partial plant is merged onto its task's."""
    steps = {t: Scenario(task=t).time_step_s for t in ("plate_stack", "doll_place", "bead_pour")}
    assert steps == {"plate_stack": 0.01, "doll_place": 0.01, "bead_pour": 0.005}
    assert plant_config("bead_pour").sap_near_rigid_threshold == 1.0
    assert plant_config("bead_pour", 0.002).time_step == 0.002
    s = Scenario.from_yaml("task: plate_stack\nworld: {plant: {time_step: 0.004}}")
    assert (s.time_step_s, s.plant().discrete_contact_approximation, s.plant().sap_near_rigid_threshold) == (0.004, "sap", 0.1)
    b = Scenario.from_yaml("task: bead_pour\nworld: {plant: {time_step: 0.004}}")
    assert b.plant().sap_near_rigid_threshold == 1.0
    with pytest.raises(ValueError, match="unknown task 'cup_stack'"):
        plant_config("cup_stack")
    tagged = Scenario.from_yaml("task: plate_stack\ncommander: !PolicyConfig {method: rolling, untrained: true}\n"
                                "world: {plant: {time_step: 0.004}}")
    assert (tagged.time_step_s, tagged.plant().sap_near_rigid_threshold) == (0.004, 0.1)  # beside a tagged commander
