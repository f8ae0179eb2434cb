"""Closed-loop evaluation: records per rollout written as they finish, a rerun resumes, results.json and a
markdown table per task and on average; clear errors (an untrained policy is never a silent default)."""
import json
from pathlib import Path

import pytest

from rwam_drake import evaluate, evaluation, reports, stats
from rwam_drake.evaluation import EvalConfig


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
    assert res["code_versions"] == [rec["code_version"]] and rec["code_version"]
    capsys.readouterr()
    recs[1].write_text(json.dumps(dict(json.loads(recs[1].read_text()), code_version="0" * 40)))  # another checkout's
    assert evaluate.main(args) == 0
    assert "2 rollouts (2 already done)" in capsys.readouterr().out
    res = json.loads((out / "results.json").read_text())  # a resume across code versions says so
    assert res["code_versions"] == sorted(["0" * 40, rec["code_version"]])
    assert "from 2 code versions" in (out / "results.md").read_text()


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
    assert evaluation.denoiser_evals(tmp_path / "ck", window=3) == {"init": 9, "steady": 3}
    assert evaluation.denoiser_evals(tmp_path / "ck", window=8, num_steps=16) == {"init": 16, "steady": 2}


def test_paper_latencies_apply_per_method(tmp_path):
    out = tmp_path / "eval"
    assert evaluate.main(["--tasks", "bead_pour", "--methods", "fast", "--rollouts", "1", "--untrained", "--latency", "paper",
                          "--out", str(out), "--no-progress"]) == 0
    rec = json.loads((out / "rollouts" / "fast_bead_pour_seed000.json").read_text())
    assert rec["latency_ms"] == evaluation.PAPER_LATENCY_MS["fast"] == 548.0


def test_success_intervals_are_wilson_intervals():
    assert stats.wilson_interval(20, 20)[0] == pytest.approx(0.839, abs=1e-3)
    lo, hi = stats.wilson_interval(17, 20)
    assert lo == pytest.approx(0.640, abs=1e-3) and hi == pytest.approx(0.948, abs=1e-3)
    assert stats.wilson_interval(0, 20) == (0.0, pytest.approx(0.161, abs=1e-3))


def test_denoiser_evaluations_per_cycle_follow_the_method(tmp_path):
    import dataclasses
    from rwam_drake.wam import WamConfig
    for method, want in (("rolling", {"init": 10, "steady": 2}), ("joint", {"init": 10, "steady": 10})):
        d = tmp_path / method
        d.mkdir()
        (d / "config.json").write_text(json.dumps({"config": dataclasses.asdict(WamConfig(method=method))}))
        assert evaluation.denoiser_evals(d) == want


def test_the_table_puts_latency_and_flop_ratios_over_rolling_beside_success(tmp_path):
    import dataclasses
    from rwam_drake.wam import WamConfig
    recs = [{"method": m, "task": "doll_place", "seed": 0, "success": True, "end_reason": "success", "sim_s": 10.0,
             "realtime_factor": rtf, "replan_compute_ms": [200.0, ms, ms]} for m, ms, rtf in (("rolling", 40.0, 0.5), ("joint", 100.0, 0.4))]
    summary = stats.summarize(recs, ["rolling", "joint"], ["doll_place"])
    assert summary["joint"]["median_realtime_factor"] == 0.4
    flops = {}
    for m in ("rolling", "joint"):
        (tmp_path / m).mkdir()
        (tmp_path / m / "config.json").write_text(json.dumps({"config": dataclasses.asdict(WamConfig(method=m))}))
        flops[m] = evaluation.cycle_flops(tmp_path / m)
    # two five-chunk evaluations against ten one-chunk ones: about the same arithmetic
    assert 0.5 < flops["joint"] / flops["rolling"] < 1.5
    rows = reports.paper_table(summary, {"rolling": None, "joint": None}, flops, "Ran on a test.").split("\n")
    assert rows[0] == "Ran on a test." and "latency / rolling" in rows[2] and "FLOPs / rolling" in rows[2]
    joint = rows[5].split(" | ")
    assert joint[-4] == "2.50x" and joint[-3] == f"{flops['joint'] / flops['rolling']:.2f}x" and joint[-2] == "0.40"
    assert joint[-1] == "10.0 |" and "median episode s" in rows[2]
    assert evaluation.execution_caption(None, False) == ""
    assert "rolling 215 ms, joint 978 ms, fast 548 ms); blocking" in evaluation.execution_caption("paper", False)
    assert "after 50 ms; asynchronous" in evaluation.execution_caption(50.0, True)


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


def test_the_window_ablation_refuses_a_baseline_checkpoint(tmp_path, capsys):
    import dataclasses
    from rwam_drake.experiments import ablate_window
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
    from rwam_drake.scenario import PHYSICS_VERSION
    assert rec["settings"]["time_step_s"] == 0.01 and rec["settings"]["window"] is None
    assert rec["settings"]["physics"] == PHYSICS_VERSION
    for extra, field in ((["--window", "3"], "window"),
                         (["--latency", "40"], "latency_ms"), (["--time-step-ms", "2"], "time_step_s")):
        with pytest.raises(SystemExit) as e:
            evaluate.main(args + extra)
        err = capsys.readouterr().err
        assert e.value.code == 2 and f"was run with {field}=" in err and "rolling_doll_place_seed000.json" in err
    assert evaluate.main(args) == 0  # the same settings resume


def test_a_record_is_checked_on_every_setting_it_was_run_with():
    asked = evaluation.run_settings({"checkpoint": "runs/a", "untrained": False, "latency_ms": None,
                                     "asynchronous": False, "window": None, "num_steps": None}, 0.005)
    assert evaluation.mismatched_setting({"settings": asked}, asked) is None
    assert evaluation.mismatched_setting({"settings": dict(asked, window=3)}, asked) == ("window", 3, None)
    assert evaluation.mismatched_setting({"settings": asked}, dict(asked, align_async=True)) == ("align_async", None, True)
    assert evaluation.mismatched_setting({"seed": 0}, asked)[0] == "settings"  # a record of unknown settings
    before = {k: v for k, v in asked.items() if k != "physics"}  # recorded before the field: physics 1
    assert evaluation.mismatched_setting({"settings": before}, asked) == ("physics", 1, asked["physics"])
    assert evaluation.mismatched_setting({"settings": before}, dict(asked, physics=1)) is None


def test_a_resumed_evaluation_knows_its_checkpoint_by_content_not_by_path(tmp_path):
    import hashlib
    import shutil

    def save(d, weights: bytes):  # as save_weights_dir writes them: config.json names its weights' digest
        (d / "model.safetensors").write_bytes(weights)
        (d / "config.json").write_text(json.dumps({"weights_sha256": hashlib.sha256(weights).hexdigest()}))
    a = tmp_path / "checkout_a" / "policy"
    a.mkdir(parents=True)
    save(a, b"weights")
    b = tmp_path / "checkout_b" / "policy"
    shutil.copytree(a, b)
    fields = {"checkpoint": str(a), "untrained": False, "window": None}
    recorded = {"settings": evaluation.run_settings(fields, 0.005)}
    moved = evaluation.run_settings(dict(fields, checkpoint=str(b)), 0.005)
    assert evaluation.mismatched_setting(recorded, moved) is None  # the same weights, another checkout
    save(a, b"retrained")  # other weights at the same path
    name, _, _ = evaluation.mismatched_setting(recorded, evaluation.run_settings(fields, 0.005))
    assert name == "checkpoint_sha256"
    old = {"settings": {k: v for k, v in recorded["settings"].items() if k != "checkpoint_sha256"}}
    assert evaluation.mismatched_setting(old, evaluation.run_settings(fields, 0.005)) is None  # before digests
    assert evaluation.mismatched_setting(old, moved)[0] == "checkpoint"  # ... the path decides


def test_the_window_sweep_runs_each_w_with_the_papers_step_rule_and_the_same_settings(tmp_path, monkeypatch):
    import dataclasses
    from types import SimpleNamespace
    from rwam_drake.wam import WamConfig
    (tmp_path / "ck").mkdir()
    (tmp_path / "ck" / "config.json").write_text(json.dumps({"config": dataclasses.asdict(WamConfig())}))
    calls = []

    def fake_evaluate(cfg):  # records what each point was asked, and returns a one-rollout result
        calls.append(cfg)
        recs = [{"method": "rolling", "task": "doll_place", "seed": 0, "success": cfg.window < 3, "end_reason": "x",
                 "sim_s": 1.0, "replan_compute_ms": [90.0, 9.0 * cfg.window], "num_steps": cfg.num_steps}]
        res = {"summary": stats.summarize(recs, ["rolling"], ["doll_place"]), "rollouts": recs}
        return SimpleNamespace(to_json=lambda: res)

    monkeypatch.setattr(evaluation, "evaluate", fake_evaluate)
    cfg = evaluation.EvalConfig(out="unused", tasks=("doll_place",), rollouts=1, latency="paper", asynchronous=True,
                                checkpoints={"rolling": str(tmp_path / "ck")})
    s = evaluation.window_sweep(cfg, (1, 3, 4), 10, tmp_path / "runs", tmp_path)
    assert [(c.window, c.num_steps) for c in calls] == [(1, 10), (3, 9), (4, 8)]
    assert all(c.latency == "paper" and c.asynchronous and c.out == str(tmp_path / "runs" / f"W{c.window}")
               for c in calls)
    assert [r["success_rate"] for r in s["windows"]] == [1.0, 0.0, 0.0] and s["trained_windows"] == [5]
    assert s["windows"][1]["median_steady_replan_ms"] == pytest.approx(27.0)
    assert json.loads((tmp_path / "window_ablation.json").read_text())["budget"] == 10
    assert (tmp_path / "window_ablation.png").stat().st_size > 1000


def test_shards_of_a_job_array_share_the_output_and_the_last_one_writes_the_results(tmp_path, capsys):
    out = tmp_path / "eval"
    args = ["--tasks", "plate_stack", "--rollouts", "2", "--untrained", "--out", str(out), "--no-progress"]
    assert evaluate.main(args + ["--shard", "1/2"]) == 0
    assert [p.name for p in (out / "rollouts").glob("*.json")] == ["rolling_plate_stack_seed001.json"]
    assert not (out / "results.json").exists() and "1 of 2 rollouts are other shards'" in capsys.readouterr().out
    assert evaluate.main(args + ["--shard", "0/2"]) == 0
    res = json.loads((out / "results.json").read_text())
    assert res["summary"]["rolling"]["tasks"]["plate_stack"]["rollouts"] == 2
    with pytest.raises(SystemExit):
        evaluate.main(args + ["--shard", "2/2"])


@pytest.mark.parametrize("workers", [0, -2, 1.5, True])
def test_a_config_without_a_worker_is_refused_naming_the_field(workers):
    with pytest.raises(ValueError, match="EvalConfig.workers must be None"):
        evaluation.EvalConfig(out="x", workers=workers).validate()


def test_seed_sets_select_the_seeds_and_the_results_name_the_set(tmp_path, capsys):
    assert evaluation.EvalConfig(out="x").seed_list() == list(range(20))  # dev: 0-39, the first 20
    assert evaluation.EvalConfig(out="x", seeds="test", rollouts=40).seed_list() == list(range(40, 80))
    assert evaluation.EvalConfig(out="x", seeds="5,7").seed_list() == [5, 7]  # a list given: its seeds, all of them
    with pytest.raises(ValueError, match="EvalConfig.rollouts 50: the seed set 'dev' holds 40 seeds"):
        evaluation.EvalConfig(out="x", rollouts=50).validate()
    for bad in ("tset", "95-105", "3,3"):
        with pytest.raises(ValueError, match="EvalConfig.seeds"):
            evaluation.EvalConfig(out="x", seeds=bad).validate()
    out = tmp_path / "eval"
    assert evaluate.main(["--tasks", "doll_place", "--seeds", "test", "--rollouts", "1", "--untrained", "--out", str(out),
                          "--no-progress"]) == 0
    assert "never choose on them" in capsys.readouterr().out
    res = json.loads((out / "results.json").read_text())
    assert res["seed_set"] == "test" and res["seeds"] == [40] and res["rollouts"][0]["seed"] == 40
    assert (out / "rollouts" / "rolling_doll_place_seed040.json").exists()


def test_the_still_world_imagination_reaches_the_rollouts_and_is_a_setting_of_the_records(tmp_path, capsys):
    out = tmp_path / "still"
    args = ["--tasks", "doll_place", "--rollouts", "1", "--untrained", "--out", str(out), "--no-progress"]
    assert evaluate.main(args + ["--imagination", "still"]) == 0
    path = out / "rollouts" / "rolling_doll_place_seed000.json"
    assert json.loads(path.read_text())["settings"]["imagination"] == "still"
    with pytest.raises(SystemExit):
        evaluate.main(args)  # carried, into the still world's records
    assert "imagination" in capsys.readouterr().err
    rec = json.loads(path.read_text())
    rec["settings"].pop("imagination")  # a record from before the setting existed ran with the carried video
    path.write_text(json.dumps(rec))
    assert evaluate.main(args) == 0 and "(1 already done" in capsys.readouterr().out


def test_a_checkpoint_beside_another_codec_or_frame_encoder_is_refused_before_any_rollout(tmp_path):
    import shutil
    from rwam_drake.io import weights_dir
    for field in ("codec_sha256", "vision_sha256"):
        ck = tmp_path / field
        shutil.copytree(weights_dir("policy"), ck)
        meta = json.loads((ck / "config.json").read_text())
        meta["extra"][field] = "0" * 64  # as if trained with another one
        (ck / "config.json").write_text(json.dumps(meta))
        out = tmp_path / f"eval_{field}"
        with pytest.raises(ValueError, match=f"config.json: field '{field}'"):
            evaluation.evaluate(EvalConfig(out=str(out), tasks=("doll_place",), rollouts=1,
                                           checkpoints={"rolling": str(ck)}, progress=False))
        assert not (out / "rollouts").exists()
    settings = evaluation.run_settings(EvalConfig(out="x", codec_dir="weights/codec").policy_fields("rolling", None), 0.005)
    assert settings["codec_dir"] == str(weights_dir("codec").resolve()) and settings["vision_dir"] is None


def test_rollouts_are_handed_to_the_workers_longest_task_first_in_seed_order(tmp_path, monkeypatch):
    """Two workers finish together when the last jobs are short: tasks by their time limit, longest first
    (each rollout is the same whenever it runs)."""
    from rwam_drake import workers
    from rwam_drake.tasks import TASKS
    handed = []
    monkeypatch.setattr(workers, "run_jobs", lambda fn, jobs, n, report: handed.extend(jobs))  # none runs
    cfg = EvalConfig(out=str(tmp_path / "e"), tasks=("doll_place", "plate_stack", "bead_pour"), rollouts=2,
                     untrained=True, progress=False)
    evaluation.evaluate(cfg)
    order = [(job[2], job[3]) for job in handed]
    by_limit = sorted(cfg.tasks, key=lambda t: -TASKS[t].time_limit_s)
    assert order == [(t, s) for t in by_limit for s in (0, 1)] and by_limit[-1] == "doll_place"
