"""Comparing execution settings: each method is compared on the rollouts every run has, each row names its
setting (read from the records) and its episode time, and bad runs are refused with the argument named."""
import json

import pytest

from rwam_drake import stats
from rwam_drake.experiments import compare


def write_run(path, method, successes, sim_s, latency_ms=None, asynchronous=False, seeds=range(4)):
    (path / "rollouts").mkdir(parents=True, exist_ok=True)
    for s in seeds:
        rec = {"method": method, "task": "doll_place", "seed": s, "success": s < successes, "end_reason": "x",
               "sim_s": sim_s if s < successes else 25.0, "replan_compute_ms": [90.0, 40.0, 42.0],
               "latency_ms": latency_ms, "asynchronous": asynchronous}
        (path / "rollouts" / f"{method}_doll_place_seed{s:03d}.json").write_text(json.dumps(rec))


def test_each_setting_is_compared_on_the_same_seeds_with_its_episode_time(tmp_path, capsys):
    write_run(tmp_path / "none", "rolling", successes=4, sim_s=16.0, seeds=range(6))
    write_run(tmp_path / "slow", "rolling", successes=2, sim_s=18.0, latency_ms=215.0)  # seeds 0-3 only
    write_run(tmp_path / "meas", "rolling", successes=3, sim_s=17.0, latency_ms="measured", asynchronous=True)
    argv = ["--run", f"none={tmp_path / 'none'}", "--run", f"slow={tmp_path / 'slow'}",
            "--run", f"meas={tmp_path / 'meas'}", "--methods", "rolling", "--out", str(tmp_path / "c")]
    assert compare.main(argv) == 0
    s = json.loads((tmp_path / "c" / "compare.json").read_text())
    assert s["compared_rollouts"] == 4  # seeds 4 and 5 are in one run only
    rows = {r["run"]: r for r in s["rows"]}
    assert [rows[k]["setting"] for k in ("none", "slow", "meas")] == \
        ["no latency", "215 ms, blocking", "measured (41 ms median), async"]
    assert rows["none"]["per_task"] == {"doll_place": "4/4"} and rows["slow"]["per_task"] == {"doll_place": "2/4"}
    assert rows["slow"]["delta_vs_first"] == pytest.approx(-0.5)
    assert rows["slow"]["median_sim_s"] == pytest.approx(21.5) and rows["slow"]["median_sim_s_successes"] == 18.0
    md = (tmp_path / "c" / "compare.md").read_text().splitlines()
    assert md[2].startswith("| method | run | execution | doll_place | average (95% CI) | vs none |")
    assert md[5].startswith("| rolling | slow | 215 ms, blocking | 2/4 | 50% [15, 85] | -50 pts | 2 / 0 (p = 0.5) | 21.5 | 18.0 |")
    assert (rows["meas"]["lost_vs_first"], rows["meas"]["gained_vs_first"]) == (1, 0)
    assert rows["slow"]["per_task_median_sim_s_successes"] == {"doll_place": 18.0}
    assert "| rolling | slow | 18.0 |" in md
    assert (tmp_path / "c" / "compare.png").stat().st_size > 1000


@pytest.mark.parametrize("run, needle", [
    ("nolabel", "LABEL=DIR"),
    ("a=/no/such/eval", "rollouts missing"),
])
def test_bad_runs_are_refused_with_the_argument_named(run, needle, tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        compare.main(["--run", run, "--out", str(tmp_path / "c")])
    assert e.value.code == 2 and needle in capsys.readouterr().err


def test_runs_with_no_rollout_in_common_are_refused(tmp_path, capsys):
    write_run(tmp_path / "a", "rolling", 1, 16.0, seeds=[0])
    write_run(tmp_path / "b", "rolling", 1, 16.0, seeds=[1])
    with pytest.raises(SystemExit):
        compare.main(["--run", f"a={tmp_path / 'a'}", "--run", f"b={tmp_path / 'b'}", "--out", str(tmp_path / "c")])
    assert "in every run" in capsys.readouterr().err


def test_the_paired_test_is_exact_mcnemar():
    assert stats.mcnemar_p(0, 0) == 1.0
    assert stats.mcnemar_p(3, 3) == 1.0
    assert stats.mcnemar_p(6, 0) == pytest.approx(2 / 64)  # six changes, all one way
    assert stats.mcnemar_p(1, 7) == pytest.approx(2 * 9 / 256)


def test_a_misspelt_method_is_refused_by_name_not_left_out(tmp_path, capsys):
    write_run(tmp_path / "a", "rolling", successes=2, sim_s=16.0)
    with pytest.raises(SystemExit):
        compare.main(["--run", f"a={tmp_path / 'a'}", "--methods", "rolling,jont", "--out", str(tmp_path / "c")])
    assert "--methods: unknown method(s) ['jont']" in capsys.readouterr().err
    assert not (tmp_path / "c").exists()
    with pytest.raises(SystemExit):  # a known method none of the runs evaluated
        compare.main(["--run", f"a={tmp_path / 'a'}", "--methods", "rolling,joint", "--out", str(tmp_path / "c")])
    assert "no rollout of ['joint'] is in every run" in capsys.readouterr().err
