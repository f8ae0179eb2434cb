"""Demonstration collection: a LeRobotDataset v3.0 layout, atomic episodes, resume to the same content,
worker processes and shards, failed episodes left out and listed, clear errors."""
import hashlib
import json

import numpy as np
import pytest

from rwam_drake import collect, dataset
from rwam_drake.episode import demonstration, run_episode
from rwam_drake.scenario import ExpertLatentConfig, Scenario, WorldConfig

ARGS = ["--tasks", "plate_stack,doll_place", "--episodes", "1", "--duration", "0.5", "--keep-failed", "--no-progress"]


def digest_tree(root):
    """SHA-256 of every dataset file (the collection log's wall times, and so its checksum, excluded)."""
    out = {}
    for p in sorted(root.rglob("*")):
        if p.is_file() and not p.name.startswith((".lock", ".writer-")):  # locks are bookkeeping, not data
            data = p.read_bytes()
            if p.name == "rwam_collection.json" or (p.parent.name == "staging" and p.suffix == ".json"):
                d = json.loads(data)
                for e in d.get("episodes", [d]):
                    e.pop("wall_s", None)
                data = json.dumps(d, sort_keys=True).encode()
            elif p.name == "checksums.json":  # it vouches for the log too, wall times and all (compared above)
                d = json.loads(data)
                d["sha256"].pop("meta/rwam_collection.json")
                data = json.dumps(d, sort_keys=True).encode()
            out[str(p.relative_to(root))] = hashlib.sha256(data).hexdigest()
    return out


@pytest.fixture(scope="module")
def collected(tmp_path_factory):
    root = tmp_path_factory.mktemp("ds") / "demos"
    assert collect.main(ARGS + ["--out", str(root)]) == 0
    return root


def test_the_dataset_has_the_lerobot_v3_layout_and_the_recorded_frames(collected):
    info = json.loads((collected / "meta/info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["fps"] == 10 and info["total_episodes"] == 2
    assert info["features"]["observation.images.head"]["shape"] == [224, 320, 3]
    assert info["features"]["action"]["shape"] == [78] and info["features"]["observation.state"]["shape"] == [43]
    for name in ("meta/tasks.parquet", "meta/stats.json", "meta/episodes/chunk-000/file-000.parquet",
                 "data/chunk-000/file-000.parquet", "videos/observation.images.head/chunk-000/file-001.mp4"):
        assert (collected / name).is_file(), name
    episodes = dataset.load_episodes(collected)
    assert [e.meta["task_name"] for e in episodes] == ["plate_stack", "doll_place"]
    assert [e.meta["seed"] for e in episodes] == [1000, 1000]
    assert all(len(e.states) == 5 for e in episodes) and episodes[1].meta["end_reason"] == "timeout"
    # the same episode run again gives the recorded state, action and (through AV1) frames
    scenario = Scenario(task="plate_stack", seed=1000, commander=ExpertLatentConfig(), world=WorldConfig(keep_frames=True))
    demo = demonstration(run_episode(scenario, 0.5, progress=False))
    np.testing.assert_array_equal(episodes[0].states, demo.states)
    np.testing.assert_array_equal(episodes[0].actions, demo.actions)
    frames = episodes[0].read_frames()
    assert frames.shape == demo.frames.shape
    psnr = 10 * np.log10(255.0 ** 2 / np.mean((frames.astype(float) - demo.frames) ** 2))
    assert psnr > 30, psnr
    assert episodes[0].instruction == "stack the three plates on the middle plate"
    names, positions = dataset.object_positions(collected, episodes[0])
    assert names == ["plate_left", "plate_middle", "plate_right"] and positions.shape == (5, 3, 3)
    from rwam_drake.tasks import make_task
    start = make_task("plate_stack", 1000).initial_object_poses()
    np.testing.assert_allclose(positions[0], [start[n][:3, 3] for n in names], atol=1e-3)
    stats = json.loads((collected / "meta/stats.json").read_text())
    assert len(stats["action"]["mean"]) == 78 and np.asarray(stats["observation.images.head"]["mean"]).shape == (3, 1, 1)
    assert dataset.ON_PLAN_KEY not in info["features"] and episodes[0].on_plan_actions is None  # unperturbed


def test_each_frame_records_the_decoder_command_its_decision_saw(collected):
    from rwam_drake import g1
    info = json.loads((collected / "meta/info.json").read_text())
    assert info["features"][dataset.COMMAND_KEY]["names"] == list(g1.BODY_JOINTS)
    ep = dataset.load_episodes(collected)[0]
    assert ep.commands.shape == (5, g1.NUM_BODY)
    # the first decision sees the decoder's initial command (the standing pose); later ones the targets
    # of the previous action, which the measured joints track a little behind
    np.testing.assert_allclose(ep.commands[0], g1.default_joint_positions()[:g1.NUM_BODY], atol=1e-6)
    lag = np.abs(ep.commands[1:] - ep.states[1:, :g1.NUM_BODY])
    assert 0 < lag.max() < 0.2, lag.max()
    assert dataset.COMMAND_KEY in json.loads((collected / "meta/stats.json").read_text())


def test_a_perturbed_collection_records_the_on_plan_actions_beside_the_corrective_labels(tmp_path):
    root = tmp_path / "dart"
    argv = ["--tasks", "doll_place", "--episodes", "1", "--duration", "1.0", "--keep-failed", "--no-progress",
            "--perturb", "0.06,0.015,0.005", "--out", str(root)]
    assert collect.main(argv) == 0
    info = json.loads((root / "meta/info.json").read_text())
    assert info["features"][dataset.ON_PLAN_KEY]["shape"] == [78]
    (ep,) = dataset.load_episodes(root)
    assert ep.on_plan_actions.shape == ep.actions.shape == (10, 78)
    assert np.abs(ep.on_plan_actions[5:, :64] - ep.actions[5:, :64]).max() > 0.05  # the corrections differ
    np.testing.assert_array_equal(ep.on_plan_actions[:, 64:], ep.actions[:, 64:])  # hands are not perturbed
    assert dataset.ON_PLAN_KEY in json.loads((root / "meta/stats.json").read_text())


def test_a_layout_shifted_collection_records_the_true_plans_joint_targets_as_its_labels(tmp_path, capsys):
    from rwam_drake.windows import WindowData, target_labels
    root = tmp_path / "shifted"
    argv = ["--tasks", "doll_place", "--episodes", "1", "--duration", "1.0", "--keep-failed", "--no-progress",
            "--layout-shift", "0.015", "--out", str(root)]
    assert collect.main(argv) == 0
    info = json.loads((root / "meta/info.json").read_text())
    assert info["features"][dataset.PLAN_TARGETS_KEY]["shape"] == [43]
    coll = json.loads((root / dataset.COLLECTION).read_text())
    assert coll["layout_shift_m"] == 0.015
    from rwam_drake.scenario import MotionPerturbation  # the offset the body planned for, as the world drew it
    (drawn,) = [e["layout_shift_xy_m"] for e in coll["episodes"]]
    assert drawn == list(MotionPerturbation(layout_shift_m=0.015).layout_offset_m(coll["episodes"][0]["seed"]))
    assert 0 < max(map(abs, drawn)) <= 0.015
    (ep,) = dataset.load_episodes(root)
    assert ep.plan_targets.shape == (10, 43) and ep.on_plan_actions is not None
    np.testing.assert_array_equal(target_labels(ep), ep.plan_targets)  # joint_targets learn the true plan
    lat = [np.zeros((10, 2, 2), np.float32)]
    WindowData([ep], lat, chunk_len=2, window=2, text_vocab=64, text_len=6, action_space="joint_targets")
    with pytest.raises(SystemExit):  # a resume must not mix shifted and unshifted episodes
        collect.main(argv[:-4] + ["--out", str(root)])
    assert "layout_shift_m=0.015" in capsys.readouterr().err
    from rwam_drake.scenario import PHYSICS_VERSION
    assert coll["physics"] == {"version": PHYSICS_VERSION, "time_step_s": {"doll_place": 0.01}}
    with pytest.raises(SystemExit):  # ... nor two plant steps
        collect.main(argv + ["--time-step-ms", "4"])
    assert "physics={'version'" in capsys.readouterr().err


def test_plan_labels_record_the_plans_joint_targets_without_perturbing_the_motion(tmp_path, capsys):
    from rwam_drake import g1
    from rwam_drake.windows import target_labels
    root = tmp_path / "clean"
    argv = ["--tasks", "doll_place", "--episodes", "1", "--duration", "1.0", "--keep-failed", "--no-progress",
            "--plan-labels", "--out", str(root)]
    assert collect.main(argv) == 0
    info = json.loads((root / "meta/info.json").read_text())
    assert dataset.PLAN_TARGETS_KEY in info["features"] and dataset.ON_PLAN_KEY not in info["features"]
    (ep,) = dataset.load_episodes(root)
    np.testing.assert_array_equal(target_labels(ep), ep.plan_targets)
    # the decoder's next command is the plan's target up to the codec's reconstruction error (a few mrad)
    gap = ep.plan_targets[:-1, :g1.NUM_BODY] - ep.commands[1:]
    assert 0 < np.abs(gap).max() < 0.03, np.abs(gap).max()
    with pytest.raises(SystemExit):  # a resume must not mix the two kinds of labels
        collect.main(argv[:-3] + ["--out", str(root)])
    assert "plan_targets=True" in capsys.readouterr().err


def test_an_interrupted_collection_resumes_to_the_same_dataset(collected, tmp_path, monkeypatch):
    root = tmp_path / "demos"
    real = collect.collect_episode
    calls = []

    def crash_on_second(*args):
        calls.append(args)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*args)

    monkeypatch.setattr(collect, "collect_episode", crash_on_second)
    with pytest.raises(KeyboardInterrupt):
        collect.main(ARGS + ["--out", str(root)])
    assert dataset.staged_positions(root) == {0}
    monkeypatch.setattr(collect, "collect_episode", real)
    assert collect.main(ARGS + ["--out", str(root)]) == 0
    assert digest_tree(root) == digest_tree(collected)


def test_worker_processes_and_shards_give_the_same_dataset(collected, tmp_path):
    workers, shards = tmp_path / "workers", tmp_path / "shards"
    assert collect.main(ARGS + ["--out", str(workers), "--workers", "2"]) == 0
    for shard in ("1/2", "0/2"):
        assert collect.main(ARGS + ["--out", str(shards), "--shard", shard]) == 0
    assert digest_tree(workers) == digest_tree(collected) == digest_tree(shards)


def test_failed_expert_episodes_are_left_out_and_listed(tmp_path, capsys):
    root = tmp_path / "demos"
    args = [a for a in ARGS if a != "--keep-failed"]
    assert collect.main(args + ["--out", str(root)]) == 0
    assert json.loads((root / "meta/info.json").read_text())["total_episodes"] == 0
    log = json.loads((root / dataset.COLLECTION).read_text())
    assert [(f["task"], f["seed"], f["end_reason"]) for f in log["failed"]] == [("plate_stack", 1000, "timeout"),
                                                                                ("doll_place", 1000, "timeout")]
    assert "failed: plate_stack seed 1000 (timeout)" in capsys.readouterr().out
    assert not list((root / "data").glob("**/*.parquet"))


@pytest.mark.parametrize("argv, needle", [
    (["--shard", "2/2"], "0 <= I < N"),
    (["--seed-start", "5"], "evaluation seeds"),
    (["--tasks", "plate_stacking"], "plate_stack"),
    (["--layout-scale", "2"], "unrecognized arguments: --layout-scale"),  # retired: evaluation layouts only
])
def test_bad_arguments_name_the_option(argv, needle, tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        collect.main(["--out", str(tmp_path / "x")] + argv)
    assert e.value.code == 2 and needle in capsys.readouterr().err


def test_a_resumed_collection_must_keep_its_plan(collected, capsys):
    with pytest.raises(SystemExit):
        collect.main(ARGS[:3] + ["2"] + ARGS[4:] + ["--out", str(collected)])
    assert "another plan" in capsys.readouterr().err


def test_a_recording_in_lerobots_own_layout_reads_the_same(collected, tmp_path):
    """LeRobot itself concatenates episodes into one data file and one video (an episode's frames start at
    its from_timestamp): such a recording made elsewhere reads the same as ours."""
    import shutil

    import pyarrow as pa
    import pyarrow.parquet as pq

    from rwam_drake.video import write_video
    ours = dataset.load_episodes(collected)
    root = tmp_path / "lerobot_style"
    shutil.copytree(collected / "meta", root / "meta")
    (root / "data/chunk-000").mkdir(parents=True)
    tables = [pq.read_table(dataset.data_path(collected, e.meta["data/file_index"])) for e in ours]
    pq.write_table(pa.concat_tables(tables), root / "data/chunk-000/file-000.parquet")
    write_video(root / "videos/observation.images.head/chunk-000/file-000.mp4",
                np.concatenate([e.read_frames() for e in ours]))
    rows, t = [], 0.0
    for e in ours:
        row = dict(e.meta)
        row.update({"data/file_index": 0, "videos/observation.images.head/file_index": 0,
                    "videos/observation.images.head/from_timestamp": t})
        t += len(e.states) / dataset.FPS
        rows.append(row)
    pq.write_table(pa.Table.from_pylist(rows), root / "meta/episodes/chunk-000/file-000.parquet")
    theirs = dataset.load_episodes(root)
    for a, b in zip(ours, theirs):
        np.testing.assert_array_equal(a.states, b.states)
        np.testing.assert_array_equal(a.actions, b.actions)
        assert a.instruction == b.instruction
        assert np.abs(a.read_frames().astype(int) - b.read_frames().astype(int)).mean() < 3  # re-encoded once more


def test_the_collection_records_the_codec_its_expert_acted_through_and_a_resume_keeps_it(collected, tmp_path, capsys):
    import shutil
    from rwam_drake.codec import codec_weights_digest
    from rwam_drake.io import weights_dir
    assert dataset.collection_field(collected, "codec_sha256") == codec_weights_digest()  # the default: weights/codec
    other = tmp_path / "codec"
    shutil.copytree(weights_dir("codec"), other)
    with open(other / "codec.safetensors", "ab") as f:
        f.write(b"\0")  # other bytes: another codec as far as the digest goes
    with pytest.raises(SystemExit):
        collect.main(ARGS + ["--out", str(collected), "--codec", str(other)])
    assert "another plan" in capsys.readouterr().err and "codec_sha256" in open(collected / dataset.COLLECTION).read()
    with pytest.raises(SystemExit) as e:
        collect.main(ARGS + ["--out", str(tmp_path / "x"), "--codec", str(tmp_path / "missing")])
    assert e.value.code == 2 and "--codec" in capsys.readouterr().err
