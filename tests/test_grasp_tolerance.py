"""The expert's tolerance sweep: which offsets it tries, how it tabulates them, and that a rerun resumes
from the rows on disk (the physics of a shifted plan is covered by the scenario tests)."""
import json

import pytest

from rwam_drake import grasp_tolerance as gt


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
            row = {"offset_mm": list(v), "seed": seed, "success": ok, "reason": "success" if ok else "timeout", "sim_s": 1.0}
            (out / "episodes" / f"{gt._name(v, seed)}.json").write_text(json.dumps(row))
    assert gt.main(["--task", "plate_stack", "--axes", "y", "--offsets-mm", "5", "--seeds", "0-1",
                    "--out", str(out), "--no-progress"]) == 0
    assert "6 episodes (6 already done)" in capsys.readouterr().out
    res = json.loads((out / "tolerance.json").read_text())
    assert res["summary"] == {"y": {"-5": [2, 2], "+0": [2, 2], "+5": [1, 2]}}
    assert "| y | 2/2 | 2/2 | 1/2 |" in (out / "tolerance.md").read_text()
    assert (out / "tolerance.png").stat().st_size > 1000


@pytest.mark.parametrize("argv, needle", [
    (["--offsets-mm", "0"], "--offsets-mm"),
    (["--axes", "xw"], "--axes"),
    (["--seeds", "a"], "--seeds"),
])
def test_bad_arguments_name_the_option(argv, needle, tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        gt.main(["--task", "plate_stack", "--out", str(tmp_path / "t")] + argv)
    assert e.value.code == 2 and needle in capsys.readouterr().err


@pytest.mark.slow
def test_a_probe_runs_the_shifted_expert_and_keeps_how_far_it_got(tmp_path):
    row = gt.probe(str(tmp_path), "doll_place", 0, "expert", (0.0, 0.0, -5.0), 0.005, 1)
    assert row["success"] and row["progress"] and row["offset_mm"] == [0.0, 0.0, -5.0]
    assert json.loads((tmp_path / "episodes" / f"{gt._name((0.0, 0.0, -5.0), 0)}.json").read_text()) == row
