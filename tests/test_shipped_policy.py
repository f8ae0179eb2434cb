"""The trained Rolling-WAM shipped in weights/policy: what it is, and that the commands run it by default."""
import json

import numpy as np
import pytest
import torch

from rwam_drake import simulate
from rwam_drake.io import weights_dir
from rwam_drake.policy import check_interface, load_policy_model

torch.set_num_threads(1)
SHIPPED = weights_dir("policy")


def test_shipped_policy_is_a_trained_rolling_wam_with_joint_target_actions_and_its_provenance():
    model, info = load_policy_model(checkpoint=SHIPPED, method="rolling")
    cfg = model.config
    assert not info["untrained"] and info["normalization"] is not None
    assert (cfg.method, cfg.action_space, cfg.action_dim, cfg.window, cfg.chunk_len) == ("rolling", "joint_targets", 43, 5, 16)
    check_interface(cfg, "weights/policy")  # the G1 diagram's ports
    extra = json.loads((SHIPPED / "config.json").read_text())["extra"]
    assert len(extra["code_version"]) == 40 and extra["dataset"]["episodes"] > 0  # what made it is recorded
    assert all(np.isfinite(p.detach().numpy()).all() for p in model.parameters())


def test_simulate_runs_the_shipped_policy_without_policy_or_checkpoint_and_says_so(tmp_path, capsys):
    js = tmp_path / "out.json"
    assert simulate.main(["--task", "doll_place", "--duration", "0.3", "--json", str(js), "--no-progress"]) == 0
    cap = capsys.readouterr()
    assert "shipped trained rolling policy" in cap.err and "policy=rolling replans=" in cap.out
    assert "UNTRAINED" not in cap.out and json.loads(js.read_text())["untrained"] is False


@pytest.mark.parametrize("argv", [["--policy", "rolling"], ["--policy", "expert"]])
def test_policy_rolling_uses_the_shipped_weights_and_expert_stays_the_scripted_expert(argv, capsys):
    assert simulate.main(["--task", "doll_place", *argv, "--duration", "0.2", "--no-progress"]) == 0
    assert ("policy=rolling" in capsys.readouterr().out) == (argv[1] == "rolling")


def test_evaluate_takes_the_shipped_policy_for_rolling_only_and_names_it_for_another_method(tmp_path, capsys):
    from rwam_drake import evaluate
    with pytest.raises(SystemExit) as e:
        evaluate.main(["--tasks", "plate_stack", "--methods", "joint", "--rollouts", "1", "--out", str(tmp_path / "e")])
    assert e.value.code == 2 and "the shipped policy is rolling" in capsys.readouterr().err


def test_hand_tracks_takes_the_shipped_policy_for_rolling_only_and_names_it_for_another_method(tmp_path, capsys):
    from rwam_drake.experiments import hand_tracks
    with pytest.raises(SystemExit) as e:
        hand_tracks.main(["--task", "plate_stack", "--seeds", "0", "--policy", "fast", "--out", str(tmp_path / "f.png")])
    assert e.value.code == 2 and "the shipped policy is rolling" in capsys.readouterr().err
