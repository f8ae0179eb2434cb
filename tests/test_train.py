"""Training: the shipped recipe by default, a typed config that flags override and a run saves, resume to the
same weights (and only with the same recipe), two DDP replicas that agree, a checkpoint that records where it
came from and refuses another sampling method."""
import dataclasses
import json
import os
import subprocess
import shutil
import sys

import numpy as np
import pytest
import torch
from safetensors.torch import load_file

from rwam_drake import collect, simulate, train, training
from rwam_drake.io import weights_dir
from rwam_drake.windows import WindowData

TINY = ["--method", "rolling", "--preset", "WAM-T", "--steps", "12", "--batch", "4", "--ckpt-every", "4",
        "--log-every", "2", "--no-progress", "--threads", "1"]
# the paper's action and state, no weight average: what most tests below check against
TRAIN = TINY + ["--action-space", "latent", "--no-command-state", "--ema", "0", "--lr", "1e-4"]


@pytest.fixture(scope="module")
def demos(tmp_path_factory):
    root = tmp_path_factory.mktemp("train") / "demos"
    assert collect.main(["--tasks", "plate_stack,bead_pour", "--episodes", "1", "--duration", "0.8", "--keep-failed",
                         "--no-progress", "--out", str(root)]) == 0
    return root


@pytest.fixture(scope="module")
def trained(demos, tmp_path_factory):
    run = tmp_path_factory.mktemp("train") / "run"
    assert train.main(["--data", str(demos), "--out", str(run)] + TRAIN) == 0
    return run


def trained_whole_and_resumed(args, tmp_path):
    """Train ``args`` once straight through and once stopped at step 6 and resumed; the two must end with the
    same weights. Returns (whole run, resumed run, the whole run's weights)."""
    whole, halves = tmp_path / "whole", tmp_path / "halves"
    assert train.main(args + ["--out", str(whole)]) == 0
    assert train.main(args + ["--out", str(halves), "--stop-after", "6"]) == 0
    with open(halves / "train_log.jsonl", "a") as f:  # as if steps past the checkpoint were logged, then lost
        f.write(json.dumps({"step": 7, "loss": 0.0}) + "\n")
    assert train.main(args + ["--out", str(halves)]) == 0
    a, b = load_file(whole / "model.safetensors"), load_file(halves / "model.safetensors")
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    steps = [[json.loads(row)["step"] for row in (r / "train_log.jsonl").read_text().splitlines()] for r in (whole, halves)]
    assert steps[0] == steps[1]  # the log of the resumed run has each step once, as an uninterrupted one
    return whole, halves, a


def test_the_learning_rate_warms_up_linearly_for_5_percent_then_decays_by_a_cosine():
    lrs = [training.lr_at(s, 100, 1e-4) for s in range(100)]
    np.testing.assert_allclose(lrs[:5], [2e-5, 4e-5, 6e-5, 8e-5, 1e-4])
    assert all(a >= b for a, b in zip(lrs[5:], lrs[6:])) and lrs[-1] < 1e-6


def test_the_checkpoint_records_what_runs_the_policy_and_where_it_came_from(trained, demos):
    meta = json.loads((trained / "config.json").read_text())
    extra = meta["extra"]
    assert meta["config"]["method"] == "rolling" and (extra["window"], extra["num_steps"], extra["chunk_len"]) == (5, 10, 4)
    assert len(extra["normalization"]["action_mean"]) == 78 and len(extra["normalization"]["state_std"]) == 43
    assert len(extra["dataset"]["sha256"]) == 64 and extra["dataset"]["episodes"] == 2 and extra["seed"] == 0
    assert extra["code_version"] and extra["recipe"]["optimizer"] == "AdamW" and extra["recipe"]["beta"] == 0.8
    rows = [json.loads(line) for line in (trained / "train_log.jsonl").read_text().splitlines()]
    assert [r["step"] for r in rows] == [2, 4, 6, 8, 10, 12] and {"loss_video", "loss_action"} <= set(rows[0])
    assert (trained / "loss.png").stat().st_size > 1000


def test_a_resumed_run_reaches_the_same_weights(trained, demos, tmp_path):
    run = tmp_path / "run"
    assert train.main(["--data", str(demos), "--out", str(run), "--stop-after", "6"] + TRAIN) == 0
    assert not (run / "model.safetensors").exists() and torch.load(run / "trainer_state.pt")["step"] == 6
    assert train.main(["--data", str(demos), "--out", str(run)] + TRAIN) == 0
    a, b = load_file(trained / "model.safetensors"), load_file(run / "model.safetensors")
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def test_the_trainer_state_carries_its_recipe_and_refuses_another_one_beside_a_rewritten_config(demos, tmp_path, capsys):
    run = tmp_path / "run"
    assert train.main(["--data", str(demos), "--out", str(run), "--stop-after", "6"] + TRAIN) == 0
    state = torch.load(run / "trainer_state.pt", weights_only=False)
    saved = training.TrainConfig.load(run / "train_config.yaml")
    assert state["train_config"]["lr"] == saved.lr and len(state["inputs"]["data_sha256"][0]) == 64
    other = dataclasses.replace(saved, lr=saved.lr / 2)
    (run / "train_config.yaml").write_text(other.to_yaml())  # as if another run's config landed here
    with pytest.raises(SystemExit) as e:
        train.main(["--data", str(demos), "--out", str(run)] + TRAIN + ["--lr", str(other.lr)])
    err = capsys.readouterr().err
    assert e.value.code == 2 and "trainer_state.pt was trained with lr=" in err


def test_ema_writes_the_averaged_weights_resumes_exactly_and_snapshots_the_run(demos, tmp_path):
    args = ["--data", str(demos)] + TRAIN + ["--ema", "0.9", "--snapshot-every", "4", "--action-width", "8"]
    whole, halves, a = trained_whole_and_resumed(args, tmp_path)
    state = torch.load(whole / "trainer_state.pt", weights_only=False)
    assert not all(torch.equal(state["model"][k], state["ema"][k]) for k in state["ema"])  # an average, not the last step
    assert all(torch.equal(state["ema"][k], a[k]) for k in a)
    meta = json.loads((whole / "config.json").read_text())
    assert meta["extra"]["ema"] == 0.9 and meta["config"]["action_width"] == 8 and meta["extra"]["trained_steps"] == 12
    snaps = sorted(p.name for p in (whole / "snapshots").iterdir())
    assert snaps == ["step_000004", "step_000008"]
    assert json.loads((whole / "snapshots" / "step_000008" / "config.json").read_text())["extra"]["trained_steps"] == 8
    with pytest.raises(SystemExit):  # a run started with --ema is not resumed without it
        train.main(["--data", str(demos), "--out", str(halves)] + TRAIN + ["--action-width", "8"])


def test_the_ablation_options_reach_the_checkpoint_config(demos, tmp_path, capsys):
    run = tmp_path / "ablation"
    assert train.main(["--data", str(demos), "--out", str(run), "--a2a", "--noise-mix", "constant", "--noise-mix-p", "0.5",
                       "--no-video", "--steps", "2"] + TRAIN[:4] + TRAIN[6:]) == 0
    cfg = json.loads((run / "config.json").read_text())["config"]
    assert (cfg["a2a_bidirectional"], cfg["noise_mix"], cfg["noise_mix_p"], cfg["future_video"]) == (True, "constant", 0.5, False)
    with pytest.raises(SystemExit):  # WamConfig's own check, reported as a usage error
        train.main(["--data", str(demos), "--out", str(tmp_path / "bad"), "--noise-mix-p", "1.5"] + TRAIN)
    lag = tmp_path / "lag"  # the imagination lever (noisier actions than video) beside the copycat one (state noise)
    assert train.main(["--data", str(demos), "--out", str(lag), "--action-lag-p", "0.25", "--action-lag", "2",
                       "--state-noise", "0.2", "--steps", "2"] + TRAIN[:4] + TRAIN[6:]) == 0
    cfg = json.loads((lag / "config.json").read_text())["config"]
    assert (cfg["action_lag_p"], cfg["action_lag"], cfg["future_video"], cfg["state_noise"]) == (0.25, 2, True, 0.2)
    with pytest.raises(SystemExit):
        train.main(["--data", str(demos), "--out", str(tmp_path / "bad1"), "--state-noise", "-1"] + TRAIN)
    assert "TrainConfig.state_noise" in capsys.readouterr().err
    for bad in (["--action-lag-p", "0.5", "--no-video"],  # the lever needs video to be cleaner than
                ["--action-lag", "2"],  # a lag without a share does nothing
                ["--action-lag-p", "0.5", "--action-lag", "2", "--windows", "2-5"]):  # W = 2: all pure noise
        with pytest.raises(SystemExit):
            train.main(["--data", str(demos), "--out", str(tmp_path / "bad2")] + TRAIN + bad)
        assert "TrainConfig.action_lag" in capsys.readouterr().err
    with pytest.raises(SystemExit):  # rolling's ablation, not a silent video-less baseline
        train.main(["--data", str(demos), "--out", str(tmp_path / "bad3")] + TRAIN + ["--method", "joint", "--no-video"])
    assert "TrainConfig.future_video" in capsys.readouterr().err
    with pytest.raises(SystemExit):  # a source named twice would count each of its episodes twice
        train.main(["--data", str(demos), f"{demos}@doll_place", "--out", str(tmp_path / "twice")] + TRAIN)
    assert "name the same episodes" in capsys.readouterr().err
    for bad in (["--noise-mix", "random"], ["--noise-mix-p", "0.5"],  # either alone would train the default objective
                ["--a2a", "--method", "joint"]):  # one chunk: nothing for either to change
        with pytest.raises(SystemExit):
            train.main(["--data", str(demos), "--out", str(tmp_path / "bad3")] + TRAIN + bad)
        assert "TrainConfig." in capsys.readouterr().err


def test_a_compiled_run_trains_the_same_model_to_rounding_and_resumes_only_compiled(trained, demos, tmp_path, capsys):
    run = tmp_path / "compiled"
    assert train.main(["--data", str(demos), "--out", str(run), "--compile"] + TRAIN) == 0
    assert "compile: true" in (run / "train_config.yaml").read_text()
    eager, fused = load_file(trained / "model.safetensors"), load_file(run / "model.safetensors")
    assert eager.keys() == fused.keys()
    for k in eager:  # the same recipe, fused kernels: equal to rounding, not to the bit
        torch.testing.assert_close(fused[k], eager[k], rtol=1e-3, atol=1e-4)
    with pytest.raises(SystemExit):  # its rounding is part of the run
        train.main(["--data", str(demos), "--out", str(run)] + TRAIN)
    assert "compile=True" in capsys.readouterr().err


def _moved(a: dict, b: dict) -> float:
    """The distance between two state dicts' weights, all of them as one vector."""
    return float(torch.sqrt(sum(((a[k].float() - b[k].float()) ** 2).sum() for k in a)))


def test_a_bf16_run_trains_near_the_fp32_model_resumes_exactly_and_is_refused_without_bf16_units(
        trained, demos, tmp_path, capsys, monkeypatch):
    from rwam_drake.wam import MoTDenoiser
    from rwam_drake.wam.checkpoint import load_checkpoint
    assert isinstance(training.bf16_supported(torch.device("cpu")), bool)  # this CPU's answer, whatever it is
    monkeypatch.setattr(training, "bf16_supported", lambda device: True)  # any CPU: autocast emulates bf16
    args = ["--data", str(demos), "--precision", "bf16"] + TRAIN
    whole, _, weights = trained_whole_and_resumed(args, tmp_path)
    assert "precision: bf16" in (whole / "train_config.yaml").read_text()
    fp32 = load_file(trained / "model.safetensors")
    torch.manual_seed(0)  # the runs' initial weights (TrainConfig.seed 0)
    init = MoTDenoiser(load_checkpoint(trained)[1]).state_dict()
    assert all(weights[k].dtype == torch.float32 for k in weights)  # the weights stay fp32; the forward rounds
    # near the fp32 run, measured against how far that run moved (garbage or no gradients would be ~1x)
    assert 0 < _moved(weights, fp32) < 0.1 * _moved(fp32, init)
    fused = tmp_path / "compiled"  # the combination the issue 36 scripts use
    assert train.main(args + ["--out", str(fused), "--compile"]) == 0
    assert _moved(load_file(fused / "model.safetensors"), weights) < 0.1 * _moved(fp32, init)
    with pytest.raises(SystemExit):  # its rounding is part of the run
        train.main(["--data", str(demos), "--out", str(whole)] + TRAIN)
    assert "precision='bf16'" in capsys.readouterr().err
    monkeypatch.setattr(training, "bf16_supported", lambda device: False)
    with pytest.raises(SystemExit):
        train.main(args + ["--out", str(tmp_path / "refused")])
    assert "bf16 needs bf16 arithmetic units" in capsys.readouterr().err and not (tmp_path / "refused").exists()


def test_a_model_conditioned_on_the_decoder_command_trains_and_drives_the_diagram(demos, tmp_path, capsys):
    run = tmp_path / "command_state"
    assert train.main(["--data", str(demos), "--out", str(run), "--steps", "2"] + TRAIN[:4] + TRAIN[6:]
                      + ["--command-state"]) == 0
    meta = json.loads((run / "config.json").read_text())
    assert meta["config"]["state_dim"] == 72 and len(meta["extra"]["normalization"]["state_mean"]) == 72
    # in the diagram the policy reads the decoder's body targets on its body_command_rad port
    assert simulate.main(["--task", "plate_stack", "--policy", "rolling", "--checkpoint", str(run),
                          "--duration", "0.5", "--no-progress"]) == 0
    assert "UNTRAINED" not in capsys.readouterr().out


def test_joint_target_labels_are_the_next_frames_decoder_command_and_this_frames_hand_commands(demos):
    from rwam_drake import dataset, g1
    from rwam_drake.windows import target_labels
    ep = dataset.load_episodes(demos)[0]
    y = target_labels(ep)
    assert y.shape == (len(ep.states), g1.TARGET_ACTION_SIZE)
    np.testing.assert_array_equal(y[:-1, g1.TARGET_BODY], ep.commands[1:])
    np.testing.assert_array_equal(y[-1, g1.TARGET_BODY], ep.commands[-1])  # the last frame holds still
    np.testing.assert_array_equal(y[:, g1.TARGET_HANDS], ep.actions[:, g1.ACTION_HANDS])
    lat = [np.zeros((len(e.states), 2, 2), np.float32) for e in [ep]]
    data = WindowData([ep], lat, chunk_len=2, window=2, text_vocab=64, text_len=6, action_space="joint_targets")
    assert data.sample(0)["actions"].shape == (2, 2, g1.TARGET_ACTION_SIZE)
    np.testing.assert_allclose(data.norm.actions_back(data.actions[0]), y, atol=1e-5)
    with pytest.raises(ValueError, match="smooth_actions=5"):
        WindowData([ep], lat, chunk_len=2, window=2, text_vocab=64, text_len=6, action_space="joint_targets",
                   smooth_actions=5)
    from dataclasses import replace
    perturbed = replace(ep, on_plan_actions=ep.actions)  # a perturbed episode's commands carry the noise
    with pytest.raises(ValueError, match="perturbed.*action.plan_targets"):
        WindowData([perturbed], lat, chunk_len=2, window=2, text_vocab=64, text_len=6, action_space="joint_targets")
    # one that records its true plan's targets learns those, whatever its commands did
    plan = np.random.default_rng(0).normal(size=(len(ep.states), g1.TARGET_ACTION_SIZE)).astype(np.float32)
    labelled = replace(perturbed, plan_targets=plan)
    np.testing.assert_array_equal(target_labels(labelled), plan)
    data = WindowData([labelled, ep], lat * 2, chunk_len=2, window=2, text_vocab=64, text_len=6,
                      action_space="joint_targets")
    np.testing.assert_allclose(data.norm.actions_back(data.actions[0]), plan, atol=1e-4)


def test_a_joint_targets_model_trains_and_drives_the_diagram_through_the_codec(demos, tmp_path, capsys):
    run = tmp_path / "joint_targets"
    assert train.main(["--data", str(demos), "--out", str(run), "--steps", "2"] + TRAIN[:4] + TRAIN[6:]
                      + ["--action-space", "joint_targets"]) == 0
    meta = json.loads((run / "config.json").read_text())
    assert meta["config"]["action_space"] == "joint_targets" and meta["config"]["action_dim"] == 43
    assert meta["extra"]["action_space"] == "joint_targets"
    assert simulate.main(["--task", "plate_stack", "--policy", "rolling", "--checkpoint", str(run),
                          "--duration", "0.5", "--no-progress"]) == 0
    assert "UNTRAINED" not in capsys.readouterr().out
    with pytest.raises(SystemExit):  # retired: the label smoothing ended without effect
        train.main(["--data", str(demos), "--out", str(tmp_path / "bad"), "--smooth-actions", "5"] + TRAIN)
    assert "unrecognized arguments: --smooth-actions" in capsys.readouterr().err


def test_replayed_joint_targets_reproduce_the_recorded_latents_through_the_codec(demos):
    from rwam_drake import dataset
    from rwam_drake.episode import action_log, run_episode
    from rwam_drake.scenario import ReplayConfig, Scenario, WorldConfig
    ep = dataset.load_episodes(demos)[0]
    sc = Scenario(task=ep.meta["task_name"], seed=int(ep.meta["seed"]),
                  world=WorldConfig(camera=False, keep_frames=False),
                  commander=ReplayConfig(data=str(demos), episode=0, targets=True))
    run = run_episode(sc, 0.8, progress=False)
    n = len(ep.actions) - 1  # the last frame has no next command
    played = action_log(run.world, run.context)[1:n + 1]
    np.testing.assert_array_equal(played[:, 64:], ep.actions[:n, 64:])  # hands as recorded
    # each body target, encoded against the decoder's command, is the expert's latent to within one FSQ level
    # (the expert encodes its planned ticks, the replay a straight line to the same end)
    assert np.max(np.abs(played[:, :64] - ep.actions[:n, :64])) <= 2 / 31 + 1e-6
    with pytest.raises(ValueError, match="commander.targets"):
        Scenario(task=sc.task, seed=sc.seed,
                 commander=ReplayConfig(data=str(demos), targets=True, smooth_actions=3)).validate()


def test_a_fine_tuned_run_starts_from_the_given_runs_weights_and_normalization(trained, demos, tmp_path, capsys):
    run = tmp_path / "fine_tuned"
    # with a learning rate of 0 (AdamW's decay scales with it too) the weights stay exactly the initial ones
    assert train.main(["--data", str(demos), "--out", str(run), "--init-from", str(trained),
                       "--steps", "2"] + TRAIN[:4] + TRAIN[6:] + ["--lr", "0"]) == 0
    a, b = load_file(trained / "model.safetensors"), load_file(run / "model.safetensors")
    assert all(torch.equal(a[k], b[k]) for k in a)
    old, new = (json.loads((r / "config.json").read_text())["extra"] for r in (trained, run))
    assert new["normalization"] == old["normalization"]
    assert new["init_from"]["path"] == str(trained) and new["init_from"]["trained_steps"] == 12
    assert len(new["init_from"]["sha256"]) == 64
    with pytest.raises(SystemExit, match="2"):  # another architecture: the error names the field
        train.main(["--data", str(demos), "--out", str(tmp_path / "wider"), "--init-from", str(trained),
                    "--action-width", "8"] + TRAIN)
    assert "'action_width' is 16, expected 8" in capsys.readouterr().err
    source = tmp_path / "source"  # a fine-tune resumed after its source changed would mix two starting points
    shutil.copytree(trained, source)
    tuned = ["--data", str(demos), "--out", str(tmp_path / "tuned"), "--init-from", str(source)] + TRAIN
    assert train.main(tuned + ["--stop-after", "2"]) == 0
    shutil.rmtree(source)  # the source retrained in place: other weights at the same path
    assert train.main(["--data", str(demos), "--out", str(source), "--seed", "1"] + TRAIN) == 0
    with pytest.raises(SystemExit):
        train.main(tuned)
    assert "init_from_sha256" in capsys.readouterr().err
    for flags, needle in ((["--no-video"], "future_video=True"), (["--method", "fast"], "method='rolling'")):
        with pytest.raises(SystemExit):  # the same architecture, trained to do something else
            train.main(["--data", str(demos), "--out", str(tmp_path / "other"), "--init-from", str(trained)] + TRAIN + flags)
        assert needle in capsys.readouterr().err


def test_the_ema_decay_starts_short_and_reaches_the_requested_value():
    assert training.ema_decay_at(0, 0.999) == pytest.approx(0.1) and training.ema_decay_at(10_000, 0.999) == 0.999


def test_two_distributed_replicas_agree(demos, tmp_path):
    run = tmp_path / "ddp"
    cmd = [sys.executable, "-m", "torch.distributed.run", "--nproc_per_node", "2", "--master_port", "29517",
           "-m", "rwam_drake.train", "--data", str(demos), "--out", str(run), "--method", "rolling", "--preset", "WAM-T",
           "--steps", "4", "--batch", "4", "--no-progress", "--threads", "1"]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert out.returncode == 0, out.stderr[-3000:]
    digests = [(run / f"replica_{r}.sha256").read_text() for r in (0, 1)]
    assert digests[0] == digests[1] and (run / "model.safetensors").exists()


def test_windows_hold_w_chunks_of_k_actions_and_the_frame_at_each_chunks_end(demos):
    from rwam_drake import dataset
    eps = dataset.load_episodes(demos)
    lat = [np.arange(len(e.states), dtype=np.float32)[:, None, None] * np.ones((1, 2, 2), np.float32) for e in eps]
    data = WindowData(eps, lat, chunk_len=2, window=3, text_vocab=64, text_len=6)
    s = data.sample(1)  # episode 0, frame 1 (8 frames)
    assert s["actions"].shape == (3, 2, 78) and s["video"].shape == (3, 2, 2)
    np.testing.assert_array_equal(s["video"][:, 0, 0], [3, 5, 7])   # frames 1 + 2, 1 + 4, 1 + 6
    np.testing.assert_array_equal(s["actions"][2, 1], data.actions[0][6])
    end = data.sample(7)  # the last frame: the robot holds still
    np.testing.assert_array_equal(end["actions"][2, 1], data.actions[0][7])
    np.testing.assert_array_equal(end["video"][:, 0, 0], [7, 7, 7])


def test_training_with_the_window_drawn_per_step_covers_the_set_and_runs_at_any_window(demos, tmp_path):
    draws = [training.window_for_step((1, 2, 3, 4, 5, 6, 7, 8), 0, s) for s in range(200)]
    assert set(draws) == set(range(1, 9)) and draws == [training.window_for_step(tuple(range(1, 9)), 0, s) for s in range(200)]
    run = tmp_path / "anyw"
    assert train.main(["--data", str(demos), "--out", str(run), "--windows", "1,3,5"] + TRAIN) == 0
    meta = json.loads((run / "config.json").read_text())
    assert meta["extra"]["train_windows"] == [1, 3, 5] and meta["config"]["window"] == 5  # run-time default unchanged
    from rwam_drake.policy import WamPolicy, load_policy_model
    from rwam_drake.vision import load_vision
    from rwam_drake.wam.sampler import Observation
    model, _ = load_policy_model(str(run))
    for W, N in ((3, 9), (1, 10)):  # N = W floor(10 / W)
        pol = WamPolicy(model, load_vision()[0], "stack the plates", window=W)
        assert (pol.sampler.W, pol.sampler.N) == (W, N)
        chunk = pol.sampler.next_chunk(Observation(np.zeros((model.config.video_tokens, model.config.video_dim), np.float32),
                                                   np.zeros(43, np.float32), "stack the plates"))
        assert chunk.shape == (model.config.chunk_len, 78) and np.isfinite(chunk).all()
    for bad in ("0-3", "1-3"):  # no window 0; a set without W = 5, at which the model runs by default
        with pytest.raises(SystemExit):
            train.main(["--data", str(demos), "--out", str(tmp_path / "x"), "--windows", bad] + TRAIN)


def test_a_batch_keeps_the_first_w_chunks_of_each_sample(demos):
    from rwam_drake import dataset
    eps = dataset.load_episodes(demos)
    lat = [np.zeros((len(e.states), 2, 2), np.float32) for e in eps]
    data = WindowData(eps, lat, chunk_len=2, window=4, text_vocab=64, text_len=6)
    full, two = data.batch([1, 3]), data.batch([1, 3], window=2)
    assert two["actions"].shape[1] == two["video"].shape[1] == 2
    assert torch.equal(two["actions"], full["actions"][:, :2]) and torch.equal(two["state"], full["state"])
    with pytest.raises(ValueError, match="window"):
        data.batch([1], window=5)


def test_a_perturbed_episodes_chunk_is_one_correction_then_the_on_plan_actions():
    from rwam_drake.windows import chunk_labels
    labels = np.arange(6, dtype=np.float32)[:, None] * np.ones((1, 2), np.float32)
    on_plan = labels + 100
    np.testing.assert_array_equal(chunk_labels(labels, on_plan, 2, 5)[:, 0], [2, 103, 104, 105, 105])
    np.testing.assert_array_equal(chunk_labels(labels, None, 2, 5)[:, 0], [2, 3, 4, 5, 5])  # unperturbed
    assert on_plan[3, 0] == 103  # the label array is not written into


def test_a_trained_checkpoint_drives_the_diagram_and_refuses_another_method(trained, capsys):
    assert simulate.main(["--task", "plate_stack", "--policy", "rolling", "--checkpoint", str(trained),
                          "--duration", "0.5", "--no-progress"]) == 0
    assert "UNTRAINED" not in capsys.readouterr().out
    assert simulate.main(["--task", "plate_stack", "--policy", "fast", "--checkpoint", str(trained),
                          "--duration", "0.5", "--no-progress"]) == 2
    assert "'method'" in capsys.readouterr().err


def test_offline_eval_scores_a_run_on_its_demonstrations_per_task(trained, demos, tmp_path, capsys):
    from rwam_drake.experiments import offline_eval
    out = tmp_path / "offline.json"
    assert offline_eval.main(["--checkpoint", str(trained), "--data", str(demos), "--every", "1",
                              "--json", str(out), "--threads", "1"]) == 0
    rec = json.loads(out.read_text())
    assert set(rec["summary"]) == {"plate_stack", "bead_pour", "all"}
    for task in ("plate_stack", "bead_pour"):
        s = rec["summary"][task]
        assert s["episodes"] == 1 and s["cycles"] >= 1 and np.isfinite(s["latent_mse"]) and s["latent_mse"] > 0
    # the same seed gives the same numbers
    again = tmp_path / "again.json"
    offline_eval.main(["--checkpoint", str(trained), "--data", str(demos), "--every", "1", "--json", str(again), "--threads", "1"])
    assert json.loads(again.read_text())["summary"] == rec["summary"]
    swap = tmp_path / "swap.json"  # one episode per task: no pair to swap, so no task rows
    assert offline_eval.main(["--checkpoint", str(trained), "--data", str(demos), "--frame-swap", "2", "--json", str(swap)]) == 0
    assert json.loads(swap.read_text())["frame_swap"] == {}
    with pytest.raises(SystemExit):  # the layout gain reads body targets: a latent model has none
        offline_eval.main(["--checkpoint", str(trained), "--data", str(demos), "--layout-gain", "0.5"])
    assert "reads body targets" in capsys.readouterr().err
    for bad in (["--layout-gain", "-1"], ["--regression-baseline", "--seeds", "1000"]):
        with pytest.raises(SystemExit):
            offline_eval.main((["--checkpoint", str(trained)] if "--layout-gain" in bad else []) + ["--data", str(demos)] + bad)
    assert "positive" in (err := capsys.readouterr().err) and "--regression-baseline takes every episode" in err
    other = tmp_path / "other_vision"  # another frame encoder than the run's: its latents would mean something else
    shutil.copytree(weights_dir("vision"), other)
    blob = bytearray((other / "vision.safetensors").read_bytes())
    blob[-1] ^= 1
    (other / "vision.safetensors").write_bytes(bytes(blob))
    with pytest.raises(SystemExit):
        offline_eval.main(["--checkpoint", str(trained), "--data", str(demos), "--vision", str(other)])
    assert "vision_sha256" in capsys.readouterr().err


def test_smoothed_labels_average_the_motion_latent_over_centred_frames_and_leave_the_hands():
    from rwam_drake import g1
    from rwam_drake.windows import smooth_latents
    rng = np.random.default_rng(0)
    a = rng.normal(size=(20, g1.ACTION_SIZE))
    s = smooth_latents(a, 5)
    np.testing.assert_allclose(s[7, g1.ACTION_LATENT], a[5:10, g1.ACTION_LATENT].mean(0))
    np.testing.assert_allclose(s[0, g1.ACTION_LATENT], (3 * a[0] + a[1] + a[2])[g1.ACTION_LATENT] / 5)  # ends repeat
    np.testing.assert_array_equal(s[:, g1.ACTION_HANDS], a[:, g1.ACTION_HANDS])
    assert smooth_latents(a, 1) is a
    with pytest.raises(ValueError, match="odd"):
        smooth_latents(a, 4)


def test_a_replayed_episode_repeats_its_recorded_actions_and_states(demos):
    from rwam_drake import dataset
    from rwam_drake.episode import action_log, run_episode
    from rwam_drake.scenario import ReplayConfig, Scenario, WorldConfig
    ep = dataset.load_episodes(demos)[0]
    sc = Scenario(task=ep.meta["task_name"], seed=int(ep.meta["seed"]),
                  world=WorldConfig(camera=False, keep_frames=False), commander=ReplayConfig(data=str(demos), episode=0))
    run = run_episode(sc, 0.8, progress=False)
    n = len(ep.actions)
    np.testing.assert_allclose(action_log(run.world, run.context)[1:n + 1], ep.actions, atol=1e-6)
    states = run.world.state_logger.FindLog(run.context).data().T[:n]
    _, _, q, _, _ = run.world.layer.layout.split(states.T)
    np.testing.assert_allclose(q.T, ep.states, atol=1e-5)  # the simulator repeats the recording
    wrong = Scenario(task=sc.task, seed=sc.seed + 1, commander=sc.commander)
    with pytest.raises(ValueError, match="recorded in"):
        run_episode(wrong, 0.1, progress=False)


def test_the_regression_baseline_scores_held_out_episodes(demos, tmp_path):
    from rwam_drake.experiments import offline_eval
    out = tmp_path / "baseline.json"
    assert offline_eval.main(["--regression-baseline", "--data", str(demos), "--every", "2", "--json", str(out),
                              "--baseline-steps", "20", "--threads", "1"]) == 0
    res = json.loads(out.read_text())["regression_baseline"]
    assert res["test_frames"] > 0 and res["train_frames"] > 0 and np.isfinite(res["latent_mse"])


def test_the_frame_swap_tells_a_policy_that_looks_from_one_that_does_not():
    from types import SimpleNamespace

    from rwam_drake.experiments import offline_eval
    from rwam_drake.windows import Normalization
    rng = np.random.default_rng(0)
    K = 4
    eps = [SimpleNamespace(actions=rng.normal(size=(12, 78)).astype(np.float32), states=np.zeros((12, 43), np.float32),
                           commands=None, instruction="stack", meta={"task_name": "plate_stack"}) for _ in range(4)]
    lats = [np.full((12, 2, 3), float(i), np.float32) for i in range(4)]  # each episode's frames name it

    class Sampler:  # predicts the labels of the episode whose frame it is shown, or ignores the frame
        config = SimpleNamespace(chunk_len=K, state_dim=43)

        def __init__(self, looks):
            self.looks = looks

        def reset(self, seed):
            pass

        def next_chunk(self, obs):
            i = int(obs.latent.flat[0]) if self.looks else 0
            return eps[i].actions[self.k:self.k + K]

    for looks in (True, False):
        sampler = Sampler(looks)
        sampler.k = 5
        res = offline_eval.frame_swap(sampler, Normalization.identity(78, 43), lats, eps, [5], seed=0)
        r = res["plate_stack"]["5"]
        assert r["pairs"] == 2 and r["label_difference"] > 0
        if looks:
            assert r["fit_error"] == 0 and np.isclose(r["frame_response"], r["label_difference"])
            assert np.isclose(r["frame_cosine"], 1.0)
        else:
            assert r["frame_response"] == 0 and r["frame_and_state_response"] == 0


def test_a_policys_sampling_spread_runs_one_layout_once_per_noise_seed(trained, tmp_path):
    from rwam_drake.experiments import hand_tracks
    js = tmp_path / "spread.json"
    assert hand_tracks.main(["--task", "plate_stack", "--seeds", "0", "--checkpoint", str(trained), "--noise-seeds", "0-1",
                             "--at", "0.3", "--duration", "0.4", "--out", str(tmp_path / "s.png"), "--json", str(js)]) == 0
    rec = json.loads(js.read_text())
    runs = [t for t in rec["tracks"] if t["commander"] == "rolling"]
    assert [t["noise_seed"] for t in runs] == [0, 1] and {t["seed"] for t in rec["tracks"]} == {0}
    assert not np.allclose(runs[0]["palms"]["left"], runs[1]["palms"]["left"], rtol=0, atol=1e-9)  # other noise, other motion
    assert all(v >= 0 for v in rec["sampling_spread"]["left"]["sd_m"])


def test_a_model_with_shorter_chunks_trains_and_replans_once_per_chunk(demos, tmp_path, capsys):
    run = tmp_path / "k2"
    assert train.main(["--data", str(demos), "--out", str(run), "--chunk-len", "2"] + TRAIN) == 0
    meta = json.loads((run / "config.json").read_text())
    assert meta["config"]["chunk_len"] == 2 and meta["extra"]["chunk_len"] == 2
    js = tmp_path / "k2.json"
    assert simulate.main(["--task", "plate_stack", "--policy", "rolling", "--checkpoint", str(run), "--duration", "0.6",
                          "--no-progress", "--json", str(js)]) == 0
    rec = json.loads(js.read_text())
    assert [r["t"] for r in rec["replans"]] == [0.0, 0.2, 0.4]  # 10 Hz actions, two per chunk: a cycle every 0.2 s


def test_data_dir_at_tasks_trains_on_those_tasks_only_and_records_the_choice(demos, tmp_path, capsys):
    run = tmp_path / "bead_only"
    assert train.main(["--data", f"{demos}@bead_pour", "--out", str(run), "--steps", "2"] + TRAIN[:4] + TRAIN[6:]) == 0
    ds = json.loads((run / "config.json").read_text())["extra"]["dataset"]
    assert ds["episodes"] == 1
    assert ds["sources"] == [{"path": str(demos), "sha256": ds["sources"][0]["sha256"], "episodes": 1, "physics": 2, "tasks": ["bead_pour"]}]
    assert ds["sha256"] != ds["sources"][0]["sha256"]  # the task filter is part of the training set's digest
    with pytest.raises(SystemExit):  # a task the dataset does not hold: the error names what it holds
        train.main(["--data", f"{demos}@doll_place", "--out", str(tmp_path / "x")] + TRAIN)
    assert "no episodes of task doll_place; it holds bead_pour, plate_stack" in capsys.readouterr().err


# what a run's config.json records of its recipe, and how weights/policy's records it
RECIPE_CONFIG = ("method", "action_space", "action_dim", "state_dim", "window", "num_steps", "rho", "beta",
                 "a2a_bidirectional", "noise_mix", "noise_mix_p", "lambda_video", "lambda_action", "weighting")
RECIPE_EXTRA = ("action_space", "window", "num_steps", "seed", "smooth_actions", "ema", "train_windows",
                "task_weights")
SIZE = ("depth", "heads", "video_width", "action_width", "mlp_ratio", "action_mlp_ratio", "state_tokens", "chunk_len")


def test_train_with_only_data_and_out_trains_the_shipped_recipe(demos, tmp_path):
    """The defaults are weights/policy's recipe: checked on the tiny preset (its size and steps aside)."""
    from rwam_drake.io import weights_dir
    from rwam_drake.wam.presets import preset
    run = tmp_path / "default"
    assert train.main(["--data", str(demos), "--out", str(run), "--preset", "WAM-T", "--steps", "2", "--no-progress"]) == 0
    ours, shipped = (json.loads((d / "config.json").read_text()) for d in (run, weights_dir("policy")))
    assert {k: ours["config"][k] for k in RECIPE_CONFIG} == {k: shipped["config"][k] for k in RECIPE_CONFIG}
    assert {k: ours["extra"][k] for k in RECIPE_EXTRA} == {k: shipped["extra"][k] for k in RECIPE_EXTRA}
    recipe = dict(shipped["extra"]["recipe"], steps=2)
    assert ours["extra"]["recipe"] == recipe
    assert ours["extra"]["train_config"]["preset"] == "WAM-T"
    # and the default preset is the shipped size
    assert training.TrainConfig().preset == "WAM-S"
    assert {k: shipped["config"][k] for k in SIZE} == {k: getattr(preset("WAM-S"), k) for k in SIZE}
    assert training.TrainConfig().steps == shipped["extra"]["recipe"]["steps"]


def test_a_config_file_is_read_typed_flags_override_it_and_the_run_saves_what_it_resolved(demos, tmp_path, capsys):
    cfg = tmp_path / "recipe.yaml"
    cfg.write_text(f"data: [{demos}]\npreset: WAM-T\nsteps: 3\nbatch: 4\nlr: 0.0005\nema: 0.0\n")
    run = tmp_path / "from_file"
    assert train.main(["--config", str(cfg), "--out", str(run), "--steps", "2", "--no-progress"]) == 0
    saved = training.TrainConfig.load(run / "train_config.yaml")
    assert (saved.steps, saved.lr, saved.ema, saved.preset, saved.data) == (2, 0.0005, 0.0, "WAM-T", [str(demos)])
    assert json.loads((run / "config.json").read_text())["extra"]["train_config"] == saved.to_dict()
    cfg.write_text("data: [x]\nsteps: ten\n")
    with pytest.raises(SystemExit) as e:
        train.main(["--config", str(cfg), "--out", str(tmp_path / "bad")])
    assert e.value.code == 2 and str(cfg) in capsys.readouterr().err
    cfg.write_text("data: [x]\nlrr: 1\n")
    with pytest.raises(SystemExit):
        train.main(["--config", str(cfg), "--out", str(tmp_path / "bad")])
    assert "lrr" in capsys.readouterr().err


def test_a_run_is_resumed_only_with_its_own_recipe(trained, demos, capsys):
    for extra, field in ((["--lr", "1e-3"], "lr"), (["--seed", "1"], "seed"), (["--batch", "8"], "batch"),
                         (["--method", "joint"], "method")):
        with pytest.raises(SystemExit) as e:
            train.main(["--data", str(demos), "--out", str(trained)] + TRAIN + extra)
        err = capsys.readouterr().err
        assert e.value.code == 2 and f"was trained with {field}=" in err, err
    # how it executes may change: more threads, another logging cadence
    assert train.main(["--data", str(demos), "--out", str(trained)] + TRAIN + ["--log-every", "3"]) == 0


def test_a_state_written_before_a_field_existed_resumes_at_that_fields_default(demos, tmp_path, capsys):
    import torch

    def older_run(name, yaml_value=None):
        run = tmp_path / name
        assert train.main(["--data", str(demos), "--out", str(run)] + TRAIN + ["--stop-after", "2"]) == 0
        state = torch.load(run / "trainer_state.pt", weights_only=False)
        del state["train_config"]["action_lag_p"]  # as written before the field was added
        torch.save(state, run / "trainer_state.pt")
        lines = [l for l in (run / "train_config.yaml").read_text().splitlines() if not l.startswith("action_lag_p")]
        (run / "train_config.yaml").write_text("\n".join(lines + ([f"action_lag_p: {yaml_value}"] if yaml_value else [])) + "\n")
        return run

    run = older_run("older")
    assert train.main(["--data", str(demos), "--out", str(run)] + TRAIN) == 0
    assert "resuming" in capsys.readouterr().out
    run = older_run("older_state", yaml_value=0.5)  # the yaml says 0.5; the state ran at the default
    with pytest.raises(SystemExit):
        train.main(["--data", str(demos), "--out", str(run)] + TRAIN + ["--action-lag-p", "0.5"])
    err = capsys.readouterr().err
    assert "trainer_state.pt was trained with action_lag_p=0.0" in err, err


def test_a_resume_must_see_the_data_it_started_with(demos, tmp_path, capsys):
    import shutil
    data, run = tmp_path / "demos", tmp_path / "run"
    shutil.copytree(demos, data)
    assert train.main(["--data", str(data), "--out", str(run), "--stop-after", "2"] + TRAIN) == 0
    inputs = json.loads((run / "train_inputs.json").read_text())
    assert inputs["ranks"] == 1 and len(inputs["data_sha256"][0]) == 64 and len(inputs["vision_sha256"]) == 64
    shutil.rmtree(data)
    collect.main(["--tasks", "plate_stack", "--episodes", "1", "--duration", "0.4", "--keep-failed", "--no-progress",
                  "--out", str(data)])  # other bytes under the same path
    with pytest.raises(SystemExit) as e:
        train.main(["--data", str(data), "--out", str(run)] + TRAIN)
    assert e.value.code == 2 and "data_sha256" in capsys.readouterr().err


def test_the_checkpoint_records_the_codec_its_demonstrations_were_made_with_and_mixed_codecs_are_refused(
        trained, demos, tmp_path):
    import shutil
    from rwam_drake import dataset
    from rwam_drake.codec import codec_weights_digest
    assert json.loads((trained / "config.json").read_text())["extra"]["codec_sha256"] == codec_weights_digest()
    other = tmp_path / "other"
    shutil.copytree(demos, other)
    record = json.loads((other / dataset.COLLECTION).read_text())
    (other / dataset.COLLECTION).write_text(json.dumps({**record, "codec_sha256": "0" * 64}))
    assert training.data_codec([other]) == "0" * 64
    with pytest.raises(training.TrainError, match="different codecs"):
        training.data_codec([demos, other])


def test_the_checkpoint_records_the_physics_its_demonstrations_were_collected_at_and_mixed_ones_are_refused(
        trained, demos, tmp_path):
    import shutil
    from rwam_drake import dataset
    from rwam_drake.scenario import PHYSICS_VERSION
    assert json.loads((trained / "config.json").read_text())["extra"]["dataset"]["physics"] == PHYSICS_VERSION
    older = tmp_path / "older"
    shutil.copytree(demos, older)
    record = json.loads((older / dataset.COLLECTION).read_text())
    (older / dataset.COLLECTION).write_text(json.dumps({k: v for k, v in record.items() if k != "physics"}))
    assert training.data_physics([older]) == 1  # collected before the record: physics 1
    with pytest.raises(training.TrainError, match="different physics"):
        training.data_physics([demos, older])


class _Replayer:
    """A stand-in sampler whose chunk at frame k is one episode's own joint targets there (identity
    normalization): the episode named by the frame latent, by the state's first entry, or always the first."""

    def __init__(self, labels: list, K: int, follows: str = "frame"):
        from types import SimpleNamespace
        from rwam_drake import g1
        self.labels, self.K, self.follows = labels, K, follows
        self.config = SimpleNamespace(chunk_len=K, state_dim=g1.STATE_DIM)

    def reset(self, seed):
        self.k = 0

    def next_chunk(self, obs):
        ep = {"frame": lambda: int(obs.latent[0, 0]), "state": lambda: int(round(obs.state[0])),
              "one place": lambda: 0}[self.follows]()
        chunk = self.labels[ep][self.k:self.k + self.K]
        self.k += self.K
        return chunk


def test_the_teacher_forced_layout_gain_is_one_for_the_demonstrations_own_targets_and_zero_for_one_place():
    from types import SimpleNamespace
    from rwam_drake import g1
    from rwam_drake.experiments.offline_eval import teacher_forced_gain
    from rwam_drake.windows import Normalization, target_labels
    rng = np.random.default_rng(0)
    T, K = 40, 8
    episodes, latents = [], []
    for i in range(6):  # each "layout" moves the arms by its own offset, on a reach common to all
        cmd = np.tile(g1.default_joint_positions()[g1.BODY], (T, 1)).astype(np.float32)
        cmd[:, g1.ARMS] += rng.normal(scale=0.05, size=14).astype(np.float32) + np.linspace(0, 0.5, T)[:, None]
        states = np.tile(g1.default_joint_positions(), (T, 1))
        states[:, 0] = i  # a leg joint names the episode (it moves no palm)
        episodes.append(SimpleNamespace(states=states, commands=cmd, meta={"task_name": "plate_stack"}, plan_targets=None,
                                        actions=np.zeros((T, g1.ACTION_SIZE), np.float32), instruction="stack"))
        latents.append(np.full((T, 16, 16), i, np.float32))
    labels = [np.pad(target_labels(ep), ((0, K), (0, 0)), mode="edge") for ep in episodes]
    norm = Normalization.identity(g1.TARGET_ACTION_SIZE, g1.STATE_DIM)
    for at in (21, 16, 8):  # inside a chunk and on its first row: the row of frame T, no other
        follows = teacher_forced_gain(_Replayer(labels, K), norm, latents, episodes, at_frame=at, seed=0)
        assert follows["episodes"] == 6 and follows["at_frame"] == at
        for side in ("left", "right"):
            assert follows[side]["x"] == pytest.approx(1.0) and follows[side]["y"] == pytest.approx(1.0)
            assert follows[side]["rms_error_m"] < 1e-6 and min(follows[side]["spread_m"]) > 1e-3
            assert np.allclose(follows[side]["mean_error_m"], 0.0, atol=1e-6)
    ignores = teacher_forced_gain(_Replayer(labels, K, "one place"), norm, latents, episodes, at_frame=21, seed=0)
    assert abs(ignores["left"]["x"]) < 1e-6 and ignores["left"]["rms_error_m"] > 1e-3
    assert np.linalg.norm(ignores["left"]["mean_error_m"]) <= ignores["left"]["rms_error_m"]  # a bias is part of the rms
    # with each episode run on the next one's states, the gains tell a frame follower from a state follower
    frame = teacher_forced_gain(_Replayer(labels, K, "frame"), norm, latents, episodes, 21, 0, swap_states=True)
    state = teacher_forced_gain(_Replayer(labels, K, "state"), norm, latents, episodes, 21, 0, swap_states=True)
    assert frame["left"]["x"] == pytest.approx(1.0) and state["left"]["state_x"] == pytest.approx(1.0)
    # fitted jointly: what follows one layout does not leak into the other's gain
    assert abs(frame["left"]["state_x"]) < 1e-6 and abs(state["left"]["x"]) < 1e-6
    assert state["right"]["rms_error_m"] > 1e-3 and frame["right"]["rms_error_m"] < 1e-6
    mixed = [SimpleNamespace(**{**vars(ep), "meta": {"task_name": t}}) for ep, t in zip(episodes, ["plate_stack", "bead_pour"] * 3)]
    with pytest.raises(ValueError, match="one task's layouts; the data holds bead_pour, plate_stack"):
        teacher_forced_gain(_Replayer(labels, K), norm, latents, mixed, 21, 0)
    with pytest.raises(ValueError, match="reach frame 45"):
        teacher_forced_gain(_Replayer(labels, K), norm, latents, episodes, at_frame=45, seed=0)


def test_offline_eval_takes_the_episodes_of_the_given_collection_seeds_and_names_the_missing(capsys):
    from types import SimpleNamespace
    from rwam_drake.experiments.offline_eval import select_seeds
    eps = [SimpleNamespace(meta={"seed": str(s)}) for s in (1000, 1001, 1003)]
    assert select_seeds(eps, None, "d") is eps
    assert [e.meta["seed"] for e in select_seeds(eps, [1001, 1002, 1003], "d")] == ["1001", "1003"]
    assert "no episode of seed(s) 1002" in capsys.readouterr().out
    with pytest.raises(ValueError, match="no episode of seeds 5-6 .it holds 1000-1001,1003"):
        select_seeds(eps, [5, 6], "d")


def test_cached_frame_latents_are_not_reused_by_another_decoder_or_encoder_code(monkeypatch):
    import av
    from rwam_drake import windows
    key = windows._encoding_code_key()
    assert windows._encoding_code_key() == key  # stable in one environment: the cache is reused
    monkeypatch.setattr(av, "__version__", av.__version__ + ".other")
    assert windows._encoding_code_key() != key  # another PyAV decodes other pixels: encode again
