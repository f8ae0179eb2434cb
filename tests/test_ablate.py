"""Training ablations: each variant's row says what its training changed (read from its config.json), gives
its success against the reference row's, and bad variants are refused with the argument named."""
import dataclasses
import json
from pathlib import Path

import pytest

from rwam_drake import evaluation, stats
from rwam_drake.experiments import ablate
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
    (path / "results.json").write_text(json.dumps({"summary": stats.summarize(recs, ["rolling"], ["doll_place"]),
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


def test_each_variant_is_evaluated_into_its_own_folder_and_the_report_is_written(tmp_path, monkeypatch, capsys):
    """``main`` hands each variant's checkpoint to ``evaluation.evaluate`` with the shared options, then writes the
    report. ``evaluate`` is replaced by a recorder here: the evaluations themselves are tested in test_evaluate."""
    runs = {"control": tmp_path / "control", "rand05": tmp_path / "rand05"}
    write_run(runs["control"]); write_run(runs["rand05"], noise_mix="random", noise_mix_p=0.5)
    calls = []

    def fake_evaluate(cfg):
        calls.append(cfg)
        write_results(Path(cfg.out), successes=4 if cfg.out.endswith("control") else 1)

    monkeypatch.setattr(evaluation, "evaluate", fake_evaluate)
    out = tmp_path / "abl"
    assert ablate.main([f"--variant=control={runs['control']}", f"--variant=rand05={runs['rand05']}", "--rollouts", "4",
                        "--tasks", "doll_place", "--workers", "2", "--out", str(out), "--no-progress"]) == 0
    assert [c.checkpoints for c in calls] == [{"rolling": str(runs["control"])}, {"rolling": str(runs["rand05"])}]
    assert [c.out for c in calls] == [str(out / "control"), str(out / "rand05")]
    assert all(c.rollouts == 4 and not c.progress and c.workers == 2 and c.methods == ("rolling",)
               and c.tasks == ("doll_place",) for c in calls)
    s = json.loads((out / "ablation.json").read_text())
    assert [(r["variant"], r["training"], r["successes"]) for r in s["variants"]] == \
        [("control", "full rolling (w/o A2A)", 4), ("rand05", "Random (p=0.5)", 1)]
    assert s["variants"][1]["lost_vs_reference"] == 3
    assert "| rand05 | Random (p=0.5) |" in (out / "ablation.md").read_text()
    assert (out / "ablation.png").is_file()
    assert "[ablate] rand05: Random (p=0.5)" in capsys.readouterr().out


def test_a_failed_evaluation_stops_the_ablation_without_a_report(tmp_path, monkeypatch):
    write_run(tmp_path / "control")
    def failing(cfg):
        raise ValueError("no checkpoint")
    monkeypatch.setattr(evaluation, "evaluate", failing)
    assert ablate.main([f"--variant=control={tmp_path / 'control'}", "--out", str(tmp_path / "abl")]) == 1
    assert not (tmp_path / "abl" / "ablation.json").exists()
