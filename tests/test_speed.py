"""The speed benchmark's smoke variant writes every figure it promises (no speed is asserted: benchmarks
measure speed, tests check behaviour)."""
import json

from rwam_drake.experiments import speed


def test_the_tiny_benchmark_reports_the_loop_training_and_cycle_side_by_side(tmp_path, capsys):
    assert speed.main(["--tiny", "--out", str(tmp_path), "--threads", "1", "--commanders", "expert,rolling"]) == 0
    r = json.loads((tmp_path / "speed.json").read_text())
    assert [row["commander"] for row in r["loop"]] == ["expert", "rolling"]
    for row in r["loop"]:
        assert row["realtime_factor"] > 0 and row["ms_per_sim_s"]["plant_geometry_and_framework"] >= 0
    assert {"policy", "policy.sampler_cycle", "decoder", "whole_body.update"} <= set(r["loop"][1]["ms_per_sim_s"])
    assert set(r["training"]["median_s"]) == {"data", "forward", "backward", "optimizer"}
    assert set(r["cycle"]["methods"]) == {"rolling", "joint", "fast"} and r["cycle"]["matmul_peak_gflops_per_s"] > 0
    assert all(0 < v["share_of_matmul_peak"] for v in r["cycle"]["methods"].values())
    md = (tmp_path / "speed.md").read_text()
    assert "| rolling |" in md and "Training" in md and "not a measurement" in md
