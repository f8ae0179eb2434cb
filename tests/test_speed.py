"""The speed benchmark's smoke variant writes every figure it promises (no speed is asserted: benchmarks
measure speed, tests check behaviour)."""
import json

import pytest

from rwam_drake.experiments import speed


def test_the_tiny_benchmark_reports_the_loop_training_and_cycle_side_by_side(tmp_path, capsys):
    assert speed.main(["--tiny", "--out", str(tmp_path), "--threads", "1", "--commanders", "expert,expert+frames,rolling",
                       "--precision", "fp32,bf16"]) == 0
    r = json.loads((tmp_path / "speed.json").read_text())
    assert [row["commander"] for row in r["loop"]] == ["expert", "expert+frames", "rolling"]
    for row in r["loop"]:
        assert row["realtime_factor"] > 0 and row["ms_per_sim_s"]["plant_geometry_and_framework"] >= 0
    assert {"policy", "policy.sampler_cycle", "decoder", "whole_body.update"} <= set(r["loop"][2]["ms_per_sim_s"])
    # the camera renders for a collection's recording (+frames), not for an expert that keeps no frames
    assert "frame_recorder" in r["loop"][1]["ms_per_sim_s"] and "frame_recorder" not in r["loop"][0]["ms_per_sim_s"]
    assert set(r["training"]["median_s"]) == {"data", "forward", "backward", "optimizer"}
    assert r["training"]["share_of_matmul_peak_3x_forward"] > 0  # training's ceiling on this machine
    assert [t["precision"] for t in r["training_variants"]] == ["fp32", "bf16"]  # each against its own peak
    for t in r["training_variants"]:
        assert t["matmul_peak_gflops_per_s"] > 0
        assert t["share_of_matmul_peak_3x_forward"] == pytest.approx(
            t["train_gflops_per_s_3x_forward"] / t["matmul_peak_gflops_per_s"], rel=0.05, abs=2e-3)
    assert set(r["cycle"]["methods"]) == {"rolling", "joint", "fast"} and r["cycle"]["matmul_peak_gflops_per_s"] > 0
    assert all(0 < v["share_of_matmul_peak"] for v in r["cycle"]["methods"].values())
    md = (tmp_path / "speed.md").read_text()
    assert "| rolling |" in md and "| eager bf16 |" in md and "not a measurement" in md


def test_an_unknown_precision_is_refused_by_name(capsys):
    with pytest.raises(SystemExit):
        speed.main(["--tiny", "--out", "unused", "--precision", "fp32,fp16"])
    assert "expected a comma-separated list of fp32, bf16, got 'fp32,fp16'" in capsys.readouterr().err


def test_the_caption_names_the_cpus_family_vector_unit_and_clock():
    from rwam_drake.io import cpu_name
    info = ("processor\t: 0\nvendor_id\t: AuthenticAMD\ncpu family\t: 23\nmodel\t\t: 1\nmodel name\t: AMD EPYC\n"
            "cpu MHz\t\t: 1996.249\nflags\t\t: fpu sse2 avx fma avx2\n\nprocessor\t: 1\nmodel name\t: other\n")
    assert cpu_name(info) == "AMD EPYC (family 23 model 1, AVX2, 2.0 GHz)"
    assert cpu_name(info.replace("avx2", "avx2 avx512f")).endswith("AVX-512, 2.0 GHz)")
