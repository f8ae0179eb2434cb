"""Training ablations: each variant's row says what its training changed (read from its config.json), gives
its success against the reference row's, and bad variants are refused with the argument named."""
import dataclasses
import json

import pytest

from rwam_drake import ablate, evaluate
from rwam_drake.wam import WamConfig


def write_run(path, extra=None, **cfg):
    path.mkdir(parents=True)
    meta = {"config": dataclasses.asdict(WamConfig(**cfg)), "extra": extra or {}}
    (path / "config.json").write_text(json.dumps(meta))
    return meta


def write_results(path, successes: int, n: int = 4):
    recs = [{"method": "rolling", "task": "doll_place", "seed": s, "success": s < successes, "end_reason": "x",
             "sim_s": 1.0, "replan_compute_ms": [90.0, 40.0, 41.0]} for s in range(n)]
    path.mkdir(parents=True)
    (path / "results.json").write_text(json.dumps({"summary": evaluate.summarize(recs, ["rolling"], ["doll_place"]),
                                                   "rollouts": recs}))


def test_a_variant_is_described_in_the_papers_words_with_its_fine_tune():
    fine = {"init_from": {"path": "runs/rolling_jt_v1"}, "recipe": {"steps": 1500}}
    describe = lambda extra=None, **cfg: ablate.training_variant(  # noqa: E731
        {"config": dataclasses.asdict(WamConfig(**cfg)), "extra": extra or {}})
    assert describe(fine) == "full rolling (w/o A2A); fine-tuned 1500 steps from rolling_jt_v1"
    assert describe(fine, a2a_bidirectional=True).startswith("w/ A2A;")
    assert describe(noise_mix="random", noise_mix_p=0.5) == "Random (p=0.5)"
    assert describe(noise_mix="constant", noise_mix_p=0.2) == "Constant (p=0.2)"
    assert describe({"train_windows": list(range(1, 9)), "recipe": {"steps": 9000}}) == \
        "W drawn per batch from 1-8; 9000 steps"


def test_the_table_gives_each_variant_against_the_reference(tmp_path):
    metas = {"control": write_run(tmp_path / "runs" / "control"),
             "a2a": write_run(tmp_path / "runs" / "a2a", a2a_bidirectional=True)}
    write_results(tmp_path / "out" / "control", successes=3)
    write_results(tmp_path / "out" / "a2a", successes=2)
    variants = {"control": str(tmp_path / "runs" / "control"), "a2a": str(tmp_path / "runs" / "a2a")}
    s = ablate.summarize_variants(tmp_path / "out", variants, metas)
    assert s["reference"] == "control"
    assert [r["success_rate"] for r in s["variants"]] == [0.75, 0.5]
    assert s["variants"][1]["delta_vs_reference"] == pytest.approx(-0.25)
    assert s["variants"][1]["median_steady_replan_ms"] == pytest.approx(40.5)
    lines = ablate.markdown(s).splitlines()
    assert lines[0].startswith("4 rollouts per task and variant")
    assert lines[2].startswith("| variant | what its training changed | doll_place | average (95% CI) | vs control |")
    assert lines[5].startswith("| a2a | w/ A2A | 50% |") and "(2/4)" in lines[5] and "-25 pts" in lines[5]
    assert "| -25 pts | 1 / 0 (p = 1) |" in lines[5]  # seed 2: solved by the control only
    assert ablate.plot_variants(s, tmp_path / "a.png") and (tmp_path / "a.png").stat().st_size > 1000


@pytest.mark.parametrize("variant, needle", [
    ("nameonly", "NAME=RUN"),
    ("a=/no/such/run", "config.json missing"),
    ("a=JOINT", "'method' is 'joint'"),
])
def test_bad_variants_are_refused_with_the_argument_named(variant, needle, tmp_path, capsys):
    write_run(tmp_path / "joint", method="joint")
    with pytest.raises(SystemExit) as e:
        ablate.main(["--variant", variant.replace("JOINT", str(tmp_path / "joint")), "--out", str(tmp_path / "o")])
    assert e.value.code == 2 and needle in capsys.readouterr().err


def test_a_variant_name_is_given_once(tmp_path, capsys):
    write_run(tmp_path / "r")
    with pytest.raises(SystemExit):
        ablate.main(["--variant", f"a={tmp_path / 'r'}", "--variant", f"a={tmp_path / 'r'}", "--out", str(tmp_path / "o")])
    assert "once" in capsys.readouterr().err
