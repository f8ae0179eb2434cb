"""Closed-loop evaluation: records per rollout written as they finish, a rerun resumes, results.json and a
markdown table per task and on average; clear errors (an untrained policy is never a silent default)."""
import json

import pytest

from rwam_drake import evaluate


def test_evaluation_writes_records_resumes_and_summarizes(tmp_path, capsys):
    out = tmp_path / "eval"
    args = ["--tasks", "plate_stack", "--rollouts", "2", "--untrained", "--out", str(out), "--no-progress"]
    assert evaluate.main(args) == 0  # an untrained policy stumbles: short rollouts
    recs = sorted((out / "rollouts").glob("*.json"))
    assert [p.name for p in recs] == ["rolling_plate_stack_seed000.json", "rolling_plate_stack_seed001.json"]
    rec = json.loads(recs[0].read_text())
    assert {"seed", "success", "end_reason", "sim_s", "wall_s", "replan_compute_ms"} <= set(rec)
    assert rec["seed"] == 0 and rec["untrained"] and rec["replan_compute_ms"]
    res = json.loads((out / "results.json").read_text())
    s = res["summary"]["rolling"]["tasks"]["plate_stack"]
    assert s["rollouts"] == 2 and sum(s["end_reasons"].values()) == 2 and res["seeds"] == [0, 1]
    assert "| rolling | plate_stack |" in (out / "results.md").read_text()
    capsys.readouterr()
    assert evaluate.main(args) == 0
    assert "2 rollouts (2 already done)" in capsys.readouterr().out


@pytest.mark.parametrize("argv, needle", [
    (["--methods", "rolling,fast", "--checkpoint", "runs/x"], "METHOD=DIR"),
    (["--methods", "warp"], "warp"),
    (["--rollouts", "0"], "--rollouts"),
    (["--checkpoint", "/no/such/run"], "config.json missing"),
])
def test_bad_arguments_name_the_option(argv, needle, tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        evaluate.main(["--out", str(tmp_path / "e")] + argv)
    assert e.value.code == 2 and needle in capsys.readouterr().err
