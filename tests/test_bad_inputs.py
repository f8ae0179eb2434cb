"""Bad input is an error that names what is wrong, never a traceback or a silent wrong result (issue 35's
rows that are handled so far; training's resume rows are in test_train, the scenario's in
test_scenario_and_io)."""
import json
import os
import shutil

import numpy as np
import pytest

from rwam_drake import collect, simulate
from rwam_drake.io import atomic_write_text, weights_dir


def copy_policy(tmp_path):
    ck = tmp_path / "ck"
    shutil.copytree(weights_dir("policy"), ck)
    return ck


def test_a_truncated_weights_file_is_named(tmp_path):
    from rwam_drake.wam import load_checkpoint
    ck = copy_policy(tmp_path)
    data = (ck / "model.safetensors").read_bytes()
    (ck / "model.safetensors").write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="model.safetensors: its sha256 differs"):
        load_checkpoint(ck)
    meta = json.loads((ck / "config.json").read_text())
    del meta["weights_sha256"]  # a checkpoint from before the digest was recorded
    (ck / "config.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="model.safetensors: not a readable safetensors file"):
        load_checkpoint(ck)


def test_an_invalid_or_edited_config_is_named(tmp_path, capsys):
    from rwam_drake.wam import load_checkpoint
    ck = copy_policy(tmp_path)
    meta = json.loads((ck / "config.json").read_text())
    meta["config"]["method"] = "joint"  # edited: extra.method still says rolling
    (ck / "config.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="config.method is 'joint', extra.method is 'rolling'"):
        load_checkpoint(ck)
    (ck / "config.json").write_text("{not json")
    with pytest.raises(SystemExit) as e:
        simulate.main(["--task", "plate_stack", "--checkpoint", str(ck), "--duration", "0.1", "--no-progress"])
    assert e.value.code == 2 and "config.json: not a checkpoint config" in capsys.readouterr().err


def test_the_policy_never_emits_a_non_finite_action_and_refuses_an_absurd_state():
    from rwam_drake import g1
    from rwam_drake.policy import IMAGE_KEY, STATE_KEY, WamPolicy, load_policy_model
    from rwam_drake.vision import load_vision
    model, info = load_policy_model(None, untrained=True, seed=0)
    policy = WamPolicy(model, load_vision()[0], "stack the plates", normalization=info.get("normalization"))
    obs = {IMAGE_KEY: np.zeros((g1.IMAGE_HEIGHT, g1.IMAGE_WIDTH, 3), np.uint8),
           STATE_KEY: np.full(g1.STATE_DIM, 1e30)}
    with pytest.raises(ValueError, match="beyond"):
        policy.select_action(obs)
    obs[STATE_KEY] = g1.default_joint_positions()
    assert np.all(np.isfinite(policy.select_action(obs)))


@pytest.mark.parametrize("argv, needle", [
    (["--seed", "-1"], "--seed: expected a seed"),
    (["--duration", "inf"], "--duration: expected a positive, finite number"),
    (["--duration", "nan"], "--duration"),
])
def test_simulate_names_a_bad_flag(argv, needle, capsys):
    with pytest.raises(SystemExit) as e:
        simulate.main(["--task", "plate_stack", "--policy", "expert"] + argv)
    assert e.value.code == 2 and needle in capsys.readouterr().err


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_outputs_into_a_read_only_folder_are_refused_before_the_run(tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    with pytest.raises(SystemExit):
        simulate.main(["--task", "plate_stack", "--policy", "expert", "--json", str(ro / "r.json")])
    assert "not writable" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        collect.main(["--tasks", "plate_stack", "--episodes", "1", "--out", str(ro / "data")])
    assert "not writable" in capsys.readouterr().err


def test_the_writability_check_names_the_folder(tmp_path, monkeypatch, capsys):
    from rwam_drake import io
    monkeypatch.setattr(io.os, "access", lambda path, mode: False)  # as a read-only folder looks to a user
    with pytest.raises(ValueError, match="not writable"):
        io.check_writable(tmp_path / "data" / "collection.json", "--out")
    with pytest.raises(SystemExit) as e:
        collect.main(["--tasks", "plate_stack", "--episodes", "1", "--out", str(tmp_path / "data")])
    assert e.value.code == 2 and "--out" in capsys.readouterr().err and not (tmp_path / "data").exists()


def test_a_duration_past_the_tasks_limit_says_so():
    from rwam_drake.scenario import Scenario
    from rwam_drake.tasks import make_task
    limit = make_task("doll_place", 0).time_limit_s
    assert "ends by" in simulate.duration_note(Scenario(task="doll_place"), 1e9)
    assert simulate.duration_note(Scenario(task="doll_place"), limit) is None


def test_a_second_writer_of_one_collection_is_refused_and_told_who_holds_it(tmp_path):
    from rwam_drake import dataset
    with dataset.writer_lock(tmp_path / "d"):
        pid = (tmp_path / "d" / ".writer-0-of-1.lock").read_text().strip()
        assert pid == f"pid {os.getpid()}"
        import multiprocessing
        ctx = multiprocessing.get_context("spawn")
        with ctx.Pool(1) as pool:
            err = pool.apply(_try_lock, (str(tmp_path / "d"),))
        assert "is being collected by pid" in err
        with dataset.writer_lock(tmp_path / "d", (1, 2)):  # another shard of a job array is its own writer
            pass
    with dataset.writer_lock(tmp_path / "d"):  # released when the holder ends
        pass


def _try_lock(root):
    from rwam_drake import dataset
    try:
        with dataset.writer_lock(root):
            return "acquired"
    except dataset.CollectionBusy as e:
        return str(e)


def test_a_failed_write_names_the_path_and_leaves_the_old_file(tmp_path):
    target = tmp_path / "r.json"
    atomic_write_text(target, "old")

    def full_disk(tmp):
        raise OSError(28, "No space left on device")
    from rwam_drake.io import atomic_write
    with pytest.raises(OSError, match=f"could not write {target}"):
        atomic_write(target, full_disk)
    assert target.read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["r.json"]


def test_a_trained_model_without_its_normalization_is_not_built(tmp_path):
    from rwam_drake.policy import load_policy
    from rwam_drake.wam import MoTDenoiser, WamConfig, save_checkpoint
    cfg = WamConfig()
    save_checkpoint(tmp_path / "ck", MoTDenoiser(cfg), cfg)  # no extra.normalization
    with pytest.raises(ValueError, match="normalization"):
        load_policy(tmp_path / "ck")
    assert load_policy("weights/policy").normalization is not None


def test_a_policy_refuses_another_codec_than_it_was_trained_with(tmp_path):
    from rwam_drake.policy import load_policy
    ck = copy_policy(tmp_path)
    meta = json.loads((ck / "config.json").read_text())
    meta["extra"]["codec_sha256"] = "0" * 64  # as if trained beside another codec
    (ck / "config.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="codec_sha256"):
        load_policy(ck)


def test_the_shipped_policy_names_its_codec_and_refuses_another(tmp_path):
    from rwam_drake.codec import codec_weights_digest
    from rwam_drake.policy import load_policy
    meta = json.loads((weights_dir("policy") / "config.json").read_text())
    assert meta["extra"]["codec_sha256"] == codec_weights_digest(weights_dir("codec"))
    other = tmp_path / "codec"
    shutil.copytree(weights_dir("codec"), other)
    blob = bytearray((other / "codec.safetensors").read_bytes())
    blob[-1] ^= 1  # one bit of one weight: another codec, loadable
    (other / "codec.safetensors").write_bytes(bytes(blob))
    with pytest.raises(ValueError, match="codec_sha256.*another codec"):
        load_policy(weights_dir("policy"), codec_dir=other)


def test_a_corrupted_dataset_is_refused_naming_the_file(tmp_path, capsys):
    from rwam_drake import dataset, train
    root = tmp_path / "demos"
    assert collect.main(["--tasks", "doll_place", "--episodes", "1", "--duration", "0.4", "--keep-failed",
                         "--no-progress", "--out", str(root)]) == 0
    dataset.verify_dataset(root)  # as published
    record = root / dataset.COLLECTION  # the collection record names the codec a policy trained on it runs with
    text = record.read_text()
    record.write_text(text.replace('"keep_failed": true', '"keep_failed": false'))
    with pytest.raises(ValueError, match="rwam_collection.json: its sha256 differs"):
        dataset.verify_dataset(root)
    record.write_text(text)
    data = next(root.glob("data/chunk-*/file-*.parquet"))
    raw = bytearray(data.read_bytes())
    raw[len(raw) // 3: len(raw) // 3 + 200] = bytes(200)  # 200 bytes zeroed inside the state/action pages
    data.write_bytes(bytes(raw))
    args = ["--data", str(root), "--out", str(tmp_path / "run"), "--preset", "WAM-T", "--steps", "1", "--no-progress"]
    with pytest.raises(SystemExit) as e:
        train.main(args)
    assert e.value.code == 2 and f"{data}: its sha256 differs" in capsys.readouterr().err
    with pytest.raises(SystemExit):  # unchecked, the reader still refuses the corrupt page
        train.main(args + ["--no-verify"])
    assert str(data) in capsys.readouterr().err


def test_a_weights_file_that_is_not_the_one_its_config_names_is_refused(tmp_path):
    from rwam_drake.policy import load_policy
    ck = copy_policy(tmp_path)
    meta = json.loads((ck / "config.json").read_text())
    assert len(meta["weights_sha256"]) == 64  # recorded for the shipped weights too
    meta["weights_sha256"] = "0" * 64  # as if the weights file were swapped for another run's
    (ck / "config.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="weights_sha256"):
        load_policy(ck)
