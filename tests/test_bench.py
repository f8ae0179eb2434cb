"""The latency benchmark runs on a tiny config and reports the documented fields (no timing assertions)."""

import json

from rwam_drake.wam.presets import WAM_T
from rwam_drake.experiments import bench
from rwam_drake.wam.flops import flops_per_cycle
from rwam_drake.wam import WamConfig


def test_bench_writes_json_with_per_method_fields_and_exact_eval_counts(tmp_path, capsys):
    out = tmp_path / "bench.json"
    bench.main(["--tiny", "--cycles", "3", "--warmup", "1", "--threads", "1", "--json", str(out),
                "--sweep-windows", "1,5", "--quiet", "--plot", str(tmp_path / "sweep.png")])
    assert (tmp_path / "sweep.png").stat().st_size > 1000
    res = json.loads(out.read_text())
    for m in ("rolling", "joint", "fast"):
        r = res["methods"][m]
        for key in ("median_ms", "p90_ms", "model_evals_per_cycle", "flops_per_cycle"):
            assert key in r, (m, key)
        assert r["median_ms"] > 0 and r["p90_ms"] >= r["median_ms"] and r["cycles_timed"] == 3
    assert res["methods"]["rolling"]["model_evals_per_cycle"] == 2  # N / W
    assert res["methods"]["joint"]["model_evals_per_cycle"] == 10  # N
    assert res["methods"]["fast"]["model_evals_per_cycle"] == 10
    for k in ("joint_over_rolling", "fast_over_rolling"):
        assert set(res["ratios"][k]) >= {"measured_median", "flop_predicted"}
        assert res[k] > 0 and res[k + "_flops"] > 0
    sweep = {s["W"]: s for s in res["window_sweep"]}
    assert sweep[1]["N"] == 16 and sweep[5]["N"] == 15
    assert sweep[5]["methods"]["rolling"]["model_evals_per_cycle"] == 3
    assert sweep[5]["methods"]["joint"]["model_evals_per_cycle"] == 15
    assert "rolling" in capsys.readouterr().out


def test_bench_times_a_checkpoints_own_model(tmp_path):
    from rwam_drake.wam import MoTDenoiser, save_checkpoint
    cfg = WAM_T(action_width=8)
    save_checkpoint(tmp_path / "ck", MoTDenoiser(cfg), cfg, {})
    res = bench.main(["--checkpoint", str(tmp_path / "ck"), "--cycles", "2", "--warmup", "1", "--threads", "1",
                      "--sweep-windows", "none", "--quiet"])
    assert res["config"]["action_width"] == 8 and res["checkpoint"] == str(tmp_path / "ck")


def test_flop_model_predicts_evals_of_each_method():
    cfg = WamConfig()
    assert flops_per_cycle(cfg, "rolling", 5, 10)[0] == 2
    assert flops_per_cycle(cfg, "joint", 1, 10)[0] == 10
    roll, joint = flops_per_cycle(cfg, "rolling", 5, 10)[1], flops_per_cycle(cfg, "joint", 1, 10)[1]
    assert roll > 0 and joint > 0
