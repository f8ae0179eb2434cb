"""A long job stopped by SIGINT at a random (seeded) moment, then rerun, ends with the bytes of an
uninterrupted run: collection (the dataset), training (the weights) and evaluation (the records, but for
their wall-clock fields)."""
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import torch
from safetensors.torch import load_file

from test_collect import ARGS, digest_tree

ROOT = Path(__file__).resolve().parents[1]


def interrupted(argv: list[str], started: Path, seed: int) -> int:
    """Run ``python -m argv``; once ``started`` exists (the job is under way), wait a seeded random moment
    and send SIGINT. Returns the exit code."""
    # A job started in the background of a shell (CI under nohup, say) inherits SIGINT ignored, and Python
    # then installs no KeyboardInterrupt handler: give the child the default disposition, as a terminal would.
    proc = subprocess.Popen([sys.executable, "-m", *argv], cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, env={**os.environ, "OMP_NUM_THREADS": "1"},
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 300
    while not started.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(random.Random(seed).uniform(0.0, 0.5))
    proc.send_signal(signal.SIGINT)
    return proc.wait(timeout=300)


def test_a_collection_stopped_by_sigint_and_rerun_is_the_uninterrupted_one(tmp_path):
    from rwam_drake import collect
    whole, halves = tmp_path / "whole", tmp_path / "halves"
    assert collect.main(ARGS + ["--out", str(whole)]) == 0
    rc = interrupted(["rwam_drake.collect", *ARGS, "--out", str(halves)], halves / "staging" / "p00000.json", seed=1)
    assert rc != 0 and not (halves / "staging" / "p00001.json").exists()  # stopped during the second episode
    assert collect.main(ARGS + ["--out", str(halves)]) == 0
    assert digest_tree(halves) == digest_tree(whole)


def test_a_training_run_stopped_by_sigint_and_rerun_reaches_the_uninterrupted_weights(tmp_path):
    from rwam_drake import collect, train
    demos = tmp_path / "demos"
    assert collect.main(["--tasks", "doll_place", "--episodes", "1", "--duration", "0.8", "--keep-failed",
                         "--no-progress", "--out", str(demos)]) == 0
    args = ["--data", str(demos), "--preset", "WAM-T", "--steps", "400", "--batch", "4", "--ckpt-every", "5",
            "--no-progress", "--threads", "1"]
    assert train.main(args + ["--out", str(tmp_path / "whole")]) == 0
    halves = tmp_path / "halves"
    rc = interrupted(["rwam_drake.train", *args, "--out", str(halves)], halves / "trainer_state.pt", seed=2)
    step = torch.load(halves / "trainer_state.pt", weights_only=False)["step"]
    assert rc != 0 and not (halves / "model.safetensors").exists() and 0 < step < 400  # stopped mid-run
    assert train.main(args + ["--out", str(halves)]) == 0
    a, b = (load_file(tmp_path / r / "model.safetensors") for r in ("whole", "halves"))
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


WALL_CLOCK = {"wall_s", "realtime_factor", "replan_compute_ms"}  # how long it took, not what happened


def outcome(path: Path) -> dict:
    """A rollout record without its wall-clock fields."""
    import json
    return {k: v for k, v in json.loads(path.read_text()).items() if k not in WALL_CLOCK}


def test_an_evaluation_stopped_by_sigint_and_rerun_has_the_uninterrupted_records(tmp_path):
    from rwam_drake import evaluate
    args = ["--tasks", "plate_stack", "--rollouts", "2", "--untrained", "--no-progress", "--threads", "1"]
    whole, halves = tmp_path / "whole", tmp_path / "halves"
    assert evaluate.main(args + ["--out", str(whole)]) == 0
    first = halves / "rollouts" / "rolling_plate_stack_seed000.json"
    rc = interrupted(["rwam_drake.evaluate", *args, "--out", str(halves)], first, seed=3)
    done = sorted(p.name for p in (halves / "rollouts").glob("*.json"))
    assert rc != 0 and len(done) < 2 and not (halves / "results.json").exists()  # stopped mid-run
    assert not [p for p in (halves / "rollouts").iterdir() if p.name.endswith(".tmp")]  # no half-written record
    assert evaluate.main(args + ["--out", str(halves)]) == 0
    names = sorted(p.name for p in (whole / "rollouts").glob("*.json"))
    assert names == sorted(p.name for p in (halves / "rollouts").glob("*.json")) and len(names) == 2
    assert all(outcome(whole / "rollouts" / n) == outcome(halves / "rollouts" / n) for n in names)


def test_a_full_disk_during_publish_is_an_error_naming_the_file_and_a_rerun_publishes_the_same_bytes(
        tmp_path, monkeypatch, capsys):
    import pytest
    from rwam_drake import collect, dataset
    from rwam_drake.io import atomic_write
    whole, halves = tmp_path / "whole", tmp_path / "halves"
    assert collect.main(ARGS + ["--out", str(whole)]) == 0
    real = dataset.atomic_write_json

    def full_disk_at_info(path, obj, *args, **kwargs):
        if str(path).endswith("meta/info.json"):  # the data and episode tables are written by now
            def fail(tmp):
                raise OSError(28, "No space left on device")
            return atomic_write(path, fail)
        return real(path, obj, *args, **kwargs)
    with monkeypatch.context() as m:
        m.setattr(dataset, "atomic_write_json", full_disk_at_info)
        with pytest.raises(SystemExit) as e:
            collect.main(ARGS + ["--out", str(halves)])
    err = capsys.readouterr().err
    assert e.value.code == 2 and f"could not write {halves / 'meta/info.json'}" in err and "rerun" in err
    assert not [p for p in halves.rglob("*") if p.name.endswith(".tmp")]  # no half-written file
    with pytest.raises(ValueError, match="checksums"):  # never read half-published
        dataset.verify_dataset(halves)
    assert collect.main(ARGS + ["--out", str(halves)]) == 0  # nothing to collect again: it publishes
    assert digest_tree(halves) == digest_tree(whole)
