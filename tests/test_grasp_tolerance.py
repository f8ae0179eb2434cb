"""The expert's tolerance sweep: which offsets it tries, how it tabulates them, and that a rerun resumes
from the rows on disk (the physics of a shifted plan is covered by the scenario tests)."""
import json

import pytest

from rwam_drake.experiments import grasp_tolerance as gt
from rwam_drake.scenario import PHYSICS_VERSION


def test_each_axis_is_shifted_both_ways_by_each_magnitude_after_the_unshifted_plan():
    assert gt.offsets([10.0, 5.0], "z") == [(0.0, 0.0, 0.0), (0.0, 0.0, -5.0), (0.0, 0.0, 5.0),
                                              (0.0, 0.0, -10.0), (0.0, 0.0, 10.0)]
    assert len(gt.offsets([5.0], "xyz")) == 1 + 3 * 2


def test_a_rerun_summarizes_the_rows_on_disk_per_axis_and_offset(tmp_path, capsys):
    out = tmp_path / "tol"
    (out / "episodes").mkdir(parents=True)
    outcome = {(0.0, 0.0, 0.0): (True, True), (0.0, -5.0, 0.0): (True, True), (0.0, 5.0, 0.0): (True, False)}
    for v, results in outcome.items():
        for seed, ok in enumerate(results):
            row = {"offset_mm": list(v), "seed": seed, "success": ok, "reason": "success" if ok else "timeout", "sim_s": 1.0,
                   "physics": PHYSICS_VERSION, "time_step_s": 0.01}
            (out / "episodes" / f"{gt._name(v, seed)}.json").write_text(json.dumps(row))
    assert gt.main(["--task", "plate_stack", "--axes", "y", "--offsets-mm", "5", "--seeds", "0-1",
                    "--out", str(out), "--no-progress"]) == 0
    assert "6 episodes (6 already done)" in capsys.readouterr().out
    res = json.loads((out / "tolerance.json").read_text())
    assert res["summary"] == {"y": {"-5": [2, 2], "+0": [2, 2], "+5": [1, 2]}}
    assert "| y (mm) | 2/2 | 2/2 | 1/2 |" in (out / "tolerance.md").read_text()
    assert (out / "tolerance.png").stat().st_size > 1000
    with pytest.raises(SystemExit):  # rows of another plant step are not summarized with them
        gt.main(["--task", "plate_stack", "--axes", "y", "--offsets-mm", "5", "--seeds", "0-1", "--time-step-ms", "5",
                 "--out", str(out), "--no-progress"])
    assert "physics 2, step 0.01 s; this run asks 2, 0.005 s" in capsys.readouterr().err


@pytest.mark.parametrize("argv, needle", [
    (["--offsets-mm", "0"], "--offsets-mm"),
    (["--axes", "xq"], "--axes"),
    (["--axes", "ww"], "--axes"),
    (["--seeds", "a"], "--seeds"),
])
def test_bad_arguments_name_the_option(argv, needle, tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        gt.main(["--task", "plate_stack", "--out", str(tmp_path / "t")] + argv)
    assert e.value.code == 2 and needle in capsys.readouterr().err


def test_the_grip_axes_loosen_or_turn_the_squeeze_and_keep_plan_shift_names():
    v = gt.offsets([10.0], "wr")
    assert v == [(0.0,) * 5, (0, 0, 0, -10.0, 0), (0, 0, 0, 10.0, 0), (0, 0, 0, 0, -10.0), (0, 0, 0, 0, 10.0)]
    assert gt._name((0.0, 1.0, 0.0), 2) == gt._name((0.0, 1.0, 0.0, 0.0, 0.0), 2) == "offset_+0_+1_+0_seed002"
    assert gt._name(v[2], 0) == "offset_+0_+0_+0_w+10_seed000"
    rows = [{"offset_mm": [0, 0, 0], "seed": 0, "success": True},
            {"offset_mm": [0, 0, 0], "grip_slack_mm": 10.0, "grip_yaw_deg": 0.0, "seed": 0, "success": False},
            {"offset_mm": [0, 0, 0], "grip_slack_mm": 0.0, "grip_yaw_deg": -10.0, "seed": 0, "success": True}]
    assert gt.summarize(rows, "wr") == {"w": {0.0: [1, 1], 10.0: [0, 1]}, "r": {-10.0: [1, 1], 0.0: [1, 1]}}
    assert "| r (deg) | 1/1 | 1/1 |" in gt.markdown(gt.summarize(rows, "wr"), "plate_stack")


def test_a_probe_passes_the_grip_offset_to_the_expert_and_writes_its_row(tmp_path, monkeypatch):
    from rwam_drake import episode as episode_module
    from rwam_drake.tasks import make_task
    seen = {}

    def episode(task, seed, policy, step_s, duration, offset_m, progress, threads, **grip):
        seen.update(offset_m=offset_m, **grip)
        poses = {k: T.tolist() for k, T in make_task(task, seed).initial_object_poses().items()}
        return "", {"success": False, "reason": "timeout", "sim_s": 40.0, "final_object_poses": poses}
    monkeypatch.setattr(episode_module, "judged_episode", episode)
    row = gt.probe(str(tmp_path), "plate_stack", 1, "expert_latent", (0.0, 0.0, 0.0, 10.0, -15.0), 0.005, 1)
    assert seen["offset_m"] == (0.0, 0.0, 0.0) and seen["grip_slack_m"] == pytest.approx(0.01)
    assert seen["grip_yaw_rad"] == pytest.approx(-0.2618, abs=1e-4)
    assert row["grip_slack_mm"] == 10.0 and row["grip_yaw_deg"] == -15.0 and row["progress"] == {"plates_on_middle": 0}
    path = tmp_path / "episodes" / "offset_+0_+0_+0_w+10_r-15_seed001.json"
    assert json.loads(path.read_text()) == row


@pytest.mark.slow
def test_a_probe_runs_the_shifted_expert_and_keeps_how_far_it_got(tmp_path):
    row = gt.probe(str(tmp_path), "doll_place", 0, "expert", (0.0, 0.0, -5.0), 0.005, 1)
    assert row["success"] and row["progress"] and row["offset_mm"] == [0.0, 0.0, -5.0]
    assert json.loads((tmp_path / "episodes" / f"{gt._name((0.0, 0.0, -5.0), 0)}.json").read_text()) == row
