"""Closed-loop evaluation: records per rollout written as they finish, a rerun resumes, results.json and a
markdown table per task and on average; clear errors (an untrained policy is never a silent default)."""
import json
from pathlib import Path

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
    assert set(rec["progress"]) == {"plates_on_middle"}  # how far it got, beside the end reason
    res = json.loads((out / "results.json").read_text())
    s = res["summary"]["rolling"]["tasks"]["plate_stack"]
    assert s["rollouts"] == 2 and sum(s["end_reasons"].values()) == 2 and res["seeds"] == [0, 1]
    assert "| rolling | plate_stack |" in (out / "results.md").read_text()
    capsys.readouterr()
    assert evaluate.main(args) == 0
    assert "2 rollouts (2 already done)" in capsys.readouterr().out


def test_the_expert_is_the_reference_row_of_the_paper_shaped_table(tmp_path):
    out = tmp_path / "eval"
    assert evaluate.main(["--tasks", "doll_place", "--methods", "rolling,expert", "--rollouts", "1", "--untrained",
                          "--out", str(out), "--no-progress", "--video-failures"]) == 0
    res = json.loads((out / "results.json").read_text())
    expert, rolling = res["summary"]["expert"], res["summary"]["rolling"]
    assert expert["tasks"]["doll_place"]["successes"] == 1 and expert["median_steady_replan_ms"] is None
    assert rolling["median_init_replan_ms"] > 0 and res["denoiser_evals_per_cycle"] == {"rolling": None, "expert": None}
    rows = (out / "results.md").read_text().split("\n")
    assert any(r.startswith("| method | doll_place | average (95% CI) | steady replan ms") for r in rows)
    assert any(r.startswith("| expert | 100% | 100% [21, 100] |") for r in rows)
    assert (out / "latency.png").stat().st_size > 1000
    assert [p.name for p in (out / "videos").glob("*.mp4")] == ["rolling_doll_place_seed000.mp4"]  # failures only


def test_a_policy_samples_with_the_window_given_at_run_time(tmp_path):
    out = tmp_path / "eval"
    assert evaluate.main(["--tasks", "plate_stack", "--rollouts", "1", "--untrained", "--window", "2",
                          "--out", str(out), "--no-progress"]) == 0
    rec = json.loads((out / "rollouts" / "rolling_plate_stack_seed000.json").read_text())
    assert (rec["window"], rec["num_steps"]) == (2, 10)
    import dataclasses
    from rwam_drake.wam import WamConfig
    (tmp_path / "ck").mkdir()
    (tmp_path / "ck" / "config.json").write_text(json.dumps({"config": dataclasses.asdict(WamConfig())}))
    assert evaluate.denoiser_evals(tmp_path / "ck", window=3) == {"init": 9, "steady": 3}
    assert evaluate.denoiser_evals(tmp_path / "ck", window=8, num_steps=16) == {"init": 16, "steady": 2}


def test_paper_latencies_apply_per_method(tmp_path):
    out = tmp_path / "eval"
    assert evaluate.main(["--tasks", "bead_pour", "--methods", "fast", "--rollouts", "1", "--untrained", "--latency", "paper",
                          "--out", str(out), "--no-progress"]) == 0
    rec = json.loads((out / "rollouts" / "fast_bead_pour_seed000.json").read_text())
    assert rec["latency_ms"] == evaluate.PAPER_LATENCY_MS["fast"] == 548.0


def test_success_intervals_are_wilson_intervals():
    assert evaluate.wilson_interval(20, 20)[0] == pytest.approx(0.839, abs=1e-3)
    lo, hi = evaluate.wilson_interval(17, 20)
    assert lo == pytest.approx(0.640, abs=1e-3) and hi == pytest.approx(0.948, abs=1e-3)
    assert evaluate.wilson_interval(0, 20) == (0.0, pytest.approx(0.161, abs=1e-3))


def test_denoiser_evaluations_per_cycle_follow_the_method(tmp_path):
    import dataclasses
    from rwam_drake.wam import WamConfig
    for method, want in (("rolling", {"init": 10, "steady": 2}), ("joint", {"init": 10, "steady": 10})):
        d = tmp_path / method
        d.mkdir()
        (d / "config.json").write_text(json.dumps({"config": dataclasses.asdict(WamConfig(method=method))}))
        assert evaluate.denoiser_evals(d) == want


def test_the_table_puts_latency_and_flop_ratios_over_rolling_beside_success(tmp_path):
    import dataclasses
    from rwam_drake.wam import WamConfig
    recs = [{"method": m, "task": "doll_place", "seed": 0, "success": True, "end_reason": "success", "sim_s": 10.0,
             "realtime_factor": rtf, "replan_compute_ms": [200.0, ms, ms]} for m, ms, rtf in (("rolling", 40.0, 0.5), ("joint", 100.0, 0.4))]
    summary = evaluate.summarize(recs, ["rolling", "joint"], ["doll_place"])
    assert summary["joint"]["median_realtime_factor"] == 0.4
    flops = {}
    for m in ("rolling", "joint"):
        (tmp_path / m).mkdir()
        (tmp_path / m / "config.json").write_text(json.dumps({"config": dataclasses.asdict(WamConfig(method=m))}))
        flops[m] = evaluate.cycle_flops(tmp_path / m)
    # two five-chunk evaluations against ten one-chunk ones: about the same arithmetic
    assert 0.5 < flops["joint"] / flops["rolling"] < 1.5
    rows = evaluate.paper_table(summary, {"rolling": None, "joint": None}, flops, "Ran on a test.").split("\n")
    assert rows[0] == "Ran on a test." and "latency / rolling" in rows[2] and "FLOPs / rolling" in rows[2]
    joint = rows[5].split(" | ")
    assert joint[-4] == "2.50x" and joint[-3] == f"{flops['joint'] / flops['rolling']:.2f}x" and joint[-2] == "0.40"
    assert joint[-1] == "10.0 |" and "median episode s" in rows[2]
    assert evaluate.execution_caption(None, False) == ""
    assert "rolling 215 ms, joint 978 ms, fast 548 ms); blocking" in evaluate.execution_caption("paper", False)
    assert "after 50 ms; asynchronous" in evaluate.execution_caption(50.0, True)


@pytest.mark.parametrize("argv, needle", [
    (["--methods", "rolling,fast", "--checkpoint", "runs/x"], "METHOD=DIR"),
    (["--methods", "warp"], "warp"),
    (["--rollouts", "0"], "--rollouts"),
    (["--latency", "slow"], "--latency"),
    (["--checkpoint", "/no/such/run"], "config.json missing"),
])
def test_bad_arguments_name_the_option(argv, needle, tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        evaluate.main(["--out", str(tmp_path / "e")] + argv)
    assert e.value.code == 2 and needle in capsys.readouterr().err


def test_the_window_ablation_tabulates_and_plots_success_and_latency_against_w(tmp_path):
    from rwam_drake import ablate_window
    for W, ok in ((1, 1), (5, 2)):
        recs = [{"method": "rolling", "task": "doll_place", "seed": s, "success": s < ok, "end_reason": "x",
                 "sim_s": 1.0, "replan_compute_ms": [100.0, 10.0 * W, 11.0 * W], "num_steps": 10} for s in range(2)]
        summary = evaluate.summarize(recs, ["rolling"], ["doll_place"])
        (tmp_path / f"W{W}").mkdir()
        (tmp_path / f"W{W}" / "results.json").write_text(json.dumps({"summary": summary, "rollouts": recs}))
    s = ablate_window.summarize_sweep(tmp_path, (1, 5), 10)
    assert [r["W"] for r in s["windows"]] == [1, 5] and [r["success_rate"] for r in s["windows"]] == [0.5, 1.0]
    assert s["windows"][1]["median_steady_replan_ms"] == pytest.approx(52.5)
    assert ablate_window.plot_sweep(s, tmp_path / "w.png") and (tmp_path / "w.png").stat().st_size > 1000


def test_the_window_ablation_refuses_a_baseline_checkpoint(tmp_path, capsys):
    import dataclasses
    from rwam_drake import ablate_window
    from rwam_drake.wam import WamConfig
    (tmp_path / "ck").mkdir()
    (tmp_path / "ck" / "config.json").write_text(json.dumps({"config": dataclasses.asdict(WamConfig(method="joint"))}))
    with pytest.raises(SystemExit):
        ablate_window.main(["--checkpoint", str(tmp_path / "ck"), "--out", str(tmp_path / "o")])
    assert "'method'" in capsys.readouterr().err


def test_a_rerun_with_other_settings_is_refused_rather_than_mixed_into_the_records(tmp_path, capsys):
    out = tmp_path / "eval"
    args = ["--tasks", "doll_place", "--rollouts", "1", "--untrained", "--out", str(out), "--no-progress"]
    assert evaluate.main(args) == 0
    rec = json.loads((out / "rollouts" / "rolling_doll_place_seed000.json").read_text())
    assert rec["settings"]["noise_scale"] == 1.0 and rec["settings"]["time_step_s"] == 0.005
    for extra, field in ((["--noise-scale", "0.5"], "noise_scale"), (["--window", "3"], "window"),
                         (["--latency", "40"], "latency_ms"), (["--time-step-ms", "2"], "time_step_s")):
        with pytest.raises(SystemExit) as e:
            evaluate.main(args + extra)
        err = capsys.readouterr().err
        assert e.value.code == 2 and f"was run with {field}=" in err and "rolling_doll_place_seed000.json" in err
    assert evaluate.main(args) == 0  # the same settings resume


def test_records_from_before_settings_were_kept_are_checked_on_the_fields_they_carry():
    old = {"checkpoint": "runs/a", "untrained": False, "latency_ms": None, "asynchronous": False, "window": 5}
    asked = evaluate.run_settings({"checkpoint": "runs/a", "untrained": False, "latency_ms": None,
                                   "asynchronous": False, "window": None, "num_steps": None, "noise_scale": 1.0}, 0.005)
    assert evaluate.mismatched_setting(old, asked) is None  # its window is the resolved one; noise 1 by default
    assert evaluate.mismatched_setting(dict(old, noise_scale=0.5), asked) == ("noise_scale", 0.5, 1.0)
    assert evaluate.mismatched_setting(dict(old, checkpoint="runs/b"), asked)[0] == "checkpoint"
    assert evaluate.mismatched_setting({"untrained": False}, evaluate.run_settings({}, 0.005)) is None  # the expert
    # a setting added later reads as its default in the records kept before it
    kept = {"settings": evaluate.run_settings({"latency_ms": 215.0, "asynchronous": True}, 0.005)}
    assert evaluate.mismatched_setting(kept, evaluate.run_settings(
        {"latency_ms": 215.0, "asynchronous": True, "align_async": False}, 0.005)) is None
    assert evaluate.mismatched_setting(kept, evaluate.run_settings(
        {"latency_ms": 215.0, "asynchronous": True, "align_async": True}, 0.005)) == ("align_async", False, True)


def test_the_window_sweep_runs_each_w_with_the_papers_step_rule_and_the_same_settings(tmp_path, monkeypatch):
    from rwam_drake import ablate_window
    calls = []

    def fake_evaluate(argv):  # records what each point was asked, and writes a one-rollout result
        calls.append(argv)
        W = int(argv[argv.index("--window") + 1])
        recs = [{"method": "rolling", "task": "doll_place", "seed": 0, "success": W < 3, "end_reason": "x",
                 "sim_s": 1.0, "replan_compute_ms": [90.0, 9.0 * W], "num_steps": int(argv[argv.index("--num-steps") + 1])}]
        out = Path(argv[argv.index("--out") + 1])
        out.mkdir(parents=True)
        (out / "results.json").write_text(json.dumps({"summary": evaluate.summarize(recs, ["rolling"], ["doll_place"]),
                                                      "rollouts": recs}))
        return 0

    monkeypatch.setattr(evaluate, "main", fake_evaluate)
    s = ablate_window.run_sweep("ck", (1, 3, 4), 10, tmp_path / "runs", tmp_path, "doll_place", 1,
                                ("--latency", "paper", "--async"), [5])
    assert [(c[c.index("--window") + 1], c[c.index("--num-steps") + 1]) for c in calls] == [("1", "10"), ("3", "9"), ("4", "8")]
    assert all(c[-3:] == ["--latency", "paper", "--async"] for c in calls)
    assert [r["success_rate"] for r in s["windows"]] == [1.0, 0.0, 0.0] and s["trained_windows"] == [5]
    assert json.loads((tmp_path / "window_ablation.json").read_text())["budget"] == 10
    assert (tmp_path / "window_ablation.png").stat().st_size > 1000


@pytest.mark.parametrize("argv, needle", [
    (["--methods", "joint", "--window-sweep", "1-8"], "needs --methods with rolling"),
    (["--window-sweep", "1-8", "--window", "3"], "drop --window"),
    (["--window-sweep", "0-2"], "--window-sweep"),
])
def test_a_window_sweep_is_refused_where_it_cannot_mean_the_ablation(argv, needle, tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        evaluate.main(["--out", str(tmp_path / "e")] + argv)
    assert e.value.code == 2 and needle in capsys.readouterr().err
