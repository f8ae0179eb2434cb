"""Demonstration datasets in the LeRobotDataset v3.0 layout (Drake-free).

    DIR/meta/info.json                     codebase_version v3.0, fps 10, robot_type, features
    DIR/meta/tasks.parquet                 the instructions (task_index)
    DIR/meta/episodes/chunk-000/file-000.parquet   one row per episode (+ seed, success, end_reason)
    DIR/meta/stats.json                    min / max / mean / std / count (+ quantiles) per feature
    DIR/data/chunk-CCC/file-FFF.parquet    one file per episode: state, action, timestamp, indices
    DIR/videos/observation.images.head/chunk-CCC/file-FFF.mp4   one AV1 video per episode
    DIR/meta/rwam_collection.json          this project's record: the plan, every staged episode, the failed ones
    DIR/staging/                           finished episodes as collected (the source the tables are built from;
                                           also the objects' positions per frame, for probes: ``object_positions``)

A file's (chunk, file) index is the episode's position in the collection plan, so it never changes
when episodes finish out of order; ``episode_index`` and the global ``index`` count the episodes kept
(successful ones, in plan order). ``publish`` rebuilds every table from ``staging/``: a resumed
collection gives the same dataset as an uninterrupted one. LeRobot's own ``LeRobotDataset(repo_id,
root=DIR, video_backend="pyav")`` reads it; ``load_episodes`` reads it here, and also reads a G1
recording in this layout made elsewhere.
"""
from __future__ import annotations

import fcntl
import json
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rwam_drake import g1
from rwam_drake.io import atomic_save_npy, atomic_write, atomic_write_json

CODEBASE_VERSION = "v3.0"
FPS = 10
ROBOT_TYPE = "unitree_g1_dex3"
IMAGE_KEY, STATE_KEY, ACTION_KEY = "observation.images.head", "observation.state", "action"
ON_PLAN_KEY = "action.on_plan"  # perturbed collections: the expert's action had it followed the plan
COMMAND_KEY = "observation.command"  # the decoder's body command (29 targets) each decision saw
PLAN_TARGETS_KEY = "action.plan_targets"  # perturbed or --plan-labels: the true plan's joint targets (labels)
CHUNKS_SIZE = 1000
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
COLLECTION = "meta/rwam_collection.json"
TRAIN_SEED_START = 1000          # demonstrations: seeds 1000 upward
EVAL_SEEDS = range(0, 100)       # closed-loop evaluation: seeds 0-99 (never collected)
# Of those: development seeds serve every choice (recipe, checkpoint, flag); test seeds are run once per
# released model, at the end, and never to choose.
SEED_SETS = {"dev": range(0, 40), "test": range(40, 80)}
QUANTILES = (0.01, 0.10, 0.50, 0.90, 0.99)

ACTION_NAMES = [f"motion_latent_{k}" for k in range(g1.LATENT_SIZE)] + [n.replace("_joint", "") for n in g1.HAND_JOINTS]


@dataclass(frozen=True)
class ExtraFeature:
    """A per-frame feature an episode may carry: its LeRobot key, the ``Demonstration`` / ``EpisodeData``
    attribute holding it, its staging-file suffix and its names."""
    key: str
    attr: str
    stage_suffix: str
    names: tuple[str, ...]


# One collection has each of them for all its episodes or for none.
OPTIONAL_FEATURES = (
    ExtraFeature(ON_PLAN_KEY, "on_plan_actions", "action_on_plan", tuple(ACTION_NAMES)),
    ExtraFeature(COMMAND_KEY, "commands", "command", tuple(g1.BODY_JOINTS)),
    ExtraFeature(PLAN_TARGETS_KEY, "plan_targets", "plan_targets", tuple(g1.ROBOT_JOINTS)),
)


def features(optional: tuple[str, ...] = ()) -> dict:
    """The LeRobot feature table of a G1 demonstration, with the ``OPTIONAL_FEATURES`` keys in
    ``optional`` (``action.on_plan``: the perturbed expert's on-plan actions beside the corrective
    ``action`` labels; ``observation.command``: the decoder's body command each decision saw;
    ``action.plan_targets``: the true plan's joint targets, the ``joint_targets`` labels where recorded)."""
    scalar = lambda dtype: {"dtype": dtype, "shape": [1], "names": None}  # noqa: E731
    return {
        IMAGE_KEY: {"dtype": "video", "shape": [g1.IMAGE_HEIGHT, g1.IMAGE_WIDTH, 3], "names": ["height", "width", "channels"],
                    "info": {"video.height": g1.IMAGE_HEIGHT, "video.width": g1.IMAGE_WIDTH, "video.codec": "av1",
                             "video.pix_fmt": "yuv420p", "video.is_depth_map": False, "video.fps": FPS,
                             "video.channels": 3, "has_audio": False}},
        STATE_KEY: {"dtype": "float32", "shape": [g1.STATE_DIM], "names": list(g1.ROBOT_JOINTS)},
        ACTION_KEY: {"dtype": "float32", "shape": [g1.ACTION_SIZE], "names": ACTION_NAMES},
        "timestamp": scalar("float32"), "frame_index": scalar("int64"), "episode_index": scalar("int64"),
        "index": scalar("int64"), "task_index": scalar("int64"),
    } | {o.key: {"dtype": "float32", "shape": [len(o.names)], "names": list(o.names)}
         for o in OPTIONAL_FEATURES if o.key in optional}


def _chunk_file(pos: int) -> dict:
    return {"chunk_index": pos // CHUNKS_SIZE, "file_index": pos % CHUNKS_SIZE}


def video_path(root, pos: int) -> Path:
    return Path(root) / VIDEO_PATH.format(video_key=IMAGE_KEY, **_chunk_file(pos))


def data_path(root, pos: int) -> Path:
    return Path(root) / DATA_PATH.format(**_chunk_file(pos))


# ------------------------------------------------------------------ collection (staging)
@contextmanager
def _locked(root: Path):
    """An exclusive lock on the dataset (shards of a job array share the directory)."""
    root.mkdir(parents=True, exist_ok=True)
    with open(root / ".lock", "w") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


class CollectionBusy(RuntimeError):
    """Another process is collecting the same shard of a dataset."""


@contextmanager
def writer_lock(root, shard: tuple[int, int] = (0, 1)):
    """Held by the one process that collects ``shard`` (I, N) of ``root`` for as long as it runs: a second
    writer of the same shard is refused (``CollectionBusy``, naming the holder's PID) instead of running the same
    episodes beside it. Shards of a job array (other I) take their own locks."""
    import os
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    path = root / f".writer-{shard[0]}-of-{shard[1]}.lock"
    with open(path, "a+") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.seek(0)
            holder = f.read().strip() or "another process"
            raise CollectionBusy(f"{root}: shard {shard[0]}/{shard[1]} is being collected by {holder} "
                               f"({path}); wait for it, or give another --out") from None
        f.seek(0)
        f.truncate()
        f.write(f"pid {os.getpid()}\n")
        f.flush()
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def init_collection(root, plan: list[tuple[int, str, int]], keep_failed: bool = False,
                    perturb_rad: tuple = (0.0, 0.0, 0.0), layout_scale: float = 1.0,
                    codec_sha256: str | None = None, layout_shift_m: float = 0.0, plan_labels: bool = False,
                    physics: dict | None = None) -> None:
    """Create ``root`` for ``plan`` [(position, task, seed)], or check that an existing collection there
    has the same plan, motion perturbation (``perturb_rad``, ``layout_shift_m``), labels, layout scale,
    codec and physics (``{"version": scenario.PHYSICS_VERSION, "time_step_s": ...}``): a resumed run must
    not mix them.
    ``codec_sha256``: the digest of the codec the expert acted through (what the actions are made with)."""
    root = Path(root)
    rec = {"plan": [list(e) for e in plan], "keep_failed": bool(keep_failed),
           "train_seed_start": TRAIN_SEED_START, "eval_seeds": [EVAL_SEEDS.start, EVAL_SEEDS.stop - 1]}
    if any(perturb_rad):
        rec["perturb_rad"] = {"arms": perturb_rad[0], "waist": perturb_rad[1], "legs": perturb_rad[2]}
    if layout_shift_m > 0:
        rec["layout_shift_m"] = float(layout_shift_m)
    if plan_labels or any(perturb_rad) or layout_shift_m > 0:  # a perturbed collection begun before has no such column
        rec["plan_targets"] = True
    if layout_scale != 1.0:
        rec["layout_scale"] = float(layout_scale)
    if codec_sha256 is not None:
        rec["codec_sha256"] = codec_sha256
    if physics is not None:
        rec["physics"] = dict(physics)
    with _locked(root):
        path = root / COLLECTION
        if path.exists():
            old = json.loads(path.read_text())
            keys = ("perturb_rad", "layout_shift_m", "plan_targets", "codec_sha256", "physics")
            if (old["plan"] != rec["plan"] or old["keep_failed"] != rec["keep_failed"]
                    or old.get("layout_scale", 1.0) != rec.get("layout_scale", 1.0)
                    or any(old.get(k) != rec.get(k) for k in keys)):
                codec = old.get("codec_sha256")
                shown = ", ".join(f"{k}={old.get(k)}" for k in keys if k != "codec_sha256")
                raise ValueError(f"{root}: holds a collection with another plan ({len(old['plan'])} episodes, keep_failed="
                                 f"{old['keep_failed']}, {shown}, layout_scale={old.get('layout_scale', 1.0)}, codec_sha256="
                                 f"{codec[:12] + '...' if codec else None}); choose another --out, or resume with the same options")
            return
        atomic_write_json(path, {**rec, "episodes": []})
        (root / "staging").mkdir(exist_ok=True)


PHYSICS_1 = {"version": 1, "time_step_s": None}  # what a collection that records no physics was made at


def collection_field(root, key: str, default=None):
    """A field of a collection's record (``codec_sha256``: the codec its expert acted through; ``physics``),
    or ``default`` where the record has none (made before it was kept, or not by ``rwam_drake.collect``)."""
    path = Path(root) / COLLECTION
    return json.loads(path.read_text()).get(key, default) if path.is_file() else default


def staged_positions(root) -> set[int]:
    return {int(p.stem[1:]) for p in (Path(root) / "staging").glob("p*.json")}


def stage_episode(root, record: dict, demo) -> None:
    """Write one finished episode: its video (in place), its arrays, then its record (which marks it done)."""
    root, pos = Path(root), int(record["pos"])
    n = len(demo.frames)
    if not (len(demo.states) == len(demo.actions) == n) or n == 0:
        raise ValueError(f"episode {pos}: {n} frames, {len(demo.states)} states, {len(demo.actions)} actions")
    from rwam_drake.video import write_video
    write_video(video_path(root, pos), demo.frames, FPS)
    stage = root / "staging"
    atomic_save_npy(stage / f"p{pos:05d}_state.npy", np.asarray(demo.states, np.float32))
    atomic_save_npy(stage / f"p{pos:05d}_action.npy", np.asarray(demo.actions, np.float32))
    atomic_save_npy(stage / f"p{pos:05d}_objects.npy", np.asarray(demo.object_positions, np.float32))
    for o in OPTIONAL_FEATURES:
        x = getattr(demo, o.attr, None)
        if x is None:
            continue
        if np.shape(x) != (n, len(o.names)):
            raise ValueError(f"episode {pos}: {n} frames but {o.attr} of shape {np.shape(x)}, expected {(n, len(o.names))}")
        atomic_save_npy(stage / f"p{pos:05d}_{o.stage_suffix}.npy", np.asarray(x, np.float32))
    atomic_write_json(stage / f"p{pos:05d}.json", {**record, "length": n, "object_names": list(demo.object_names)})


# ------------------------------------------------------------------ publishing the LeRobot tables
def _stats(x: np.ndarray) -> dict:
    """min / max / mean / std / count / quantiles over axis 0 (float64 maths, lists out)."""
    x = np.asarray(x, np.float64)
    out = {"min": x.min(0), "max": x.max(0), "mean": x.mean(0), "std": x.std(0), "count": np.array([len(x)])}
    for q in QUANTILES:
        out[f"q{int(round(q * 100)):02d}"] = np.quantile(x, q, axis=0)
    return {k: v.tolist() for k, v in out.items()}


def _image_pixels(root, rec: dict, per_video: int = 8) -> np.ndarray:
    """(pixels, 3) in [0, 1] from evenly spaced frames of an episode's video."""
    from rwam_drake.video import read_video
    idx = np.unique(np.linspace(0, rec["length"] - 1, min(per_video, rec["length"])).round().astype(int))
    return read_video(video_path(root, rec["pos"]), idx).reshape(-1, 3) / 255.0


def _image_stats(pixels: np.ndarray, frames: int) -> dict:
    """Per-channel statistics in LeRobot's image layout (3, 1, 1); ``count`` is the number of frames sampled."""
    s = _stats(pixels)
    s = {k: np.asarray(v).reshape(-1, 1, 1).tolist() for k, v in s.items()}
    s["count"] = [int(frames)]
    return s


def _tasks_table(tasks: dict[str, int]):
    """meta/tasks.parquet as LeRobot reads it: pandas restores the task string as the index."""
    import pyarrow as pa
    meta = {"index_columns": ["__index_level_0__"], "column_indexes": [],
            "columns": [{"name": "task_index", "field_name": "task_index", "pandas_type": "int64", "numpy_type": "int64",
                         "metadata": None},
                        {"name": None, "field_name": "__index_level_0__", "pandas_type": "unicode", "numpy_type": "object",
                         "metadata": None}],
            "creator": {"library": "pyarrow", "version": pa.__version__}, "pandas_version": "2.2.0"}
    table = pa.table({"task_index": pa.array(list(tasks.values()), pa.int64()),
                      "__index_level_0__": pa.array(list(tasks.keys()), pa.large_string())})
    return table.replace_schema_metadata({b"pandas": json.dumps(meta).encode()})


def _publish_episode(root: Path, stage: Path, e: int, r: dict, start: int, tasks: dict, optional: list):
    """Write one staged episode's data file; return its columns, image pixels, episodes-table row and path."""
    import pyarrow as pa
    pos, n = r["pos"], r["length"]
    cols = {STATE_KEY: np.load(stage / f"p{pos:05d}_state.npy"),
            ACTION_KEY: np.load(stage / f"p{pos:05d}_action.npy"),
            "timestamp": np.arange(n, dtype=np.float32) / np.float32(FPS),
            "frame_index": np.arange(n, dtype=np.int64), "episode_index": np.full(n, e, np.int64),
            "index": start + np.arange(n, dtype=np.int64),
            "task_index": np.full(n, tasks[r["instruction"]], np.int64)}
    for o in optional:
        cols[o.key] = np.load(stage / f"p{pos:05d}_{o.stage_suffix}.npy")
    px = _image_pixels(root, r)
    vec = lambda x, d: pa.array(list(x), type=pa.list_(pa.float32(), d))  # noqa: E731
    table = pa.table({STATE_KEY: vec(cols[STATE_KEY], g1.STATE_DIM), ACTION_KEY: vec(cols[ACTION_KEY], g1.ACTION_SIZE),
                      **{o.key: vec(cols[o.key], len(o.names)) for o in optional},
                      "timestamp": pa.array(cols["timestamp"], pa.float32()),
                      **{k: pa.array(cols[k], pa.int64()) for k in ("frame_index", "episode_index", "index", "task_index")}})
    path = data_path(root, pos)
    atomic_write(path, lambda tmp, t=table: _write_parquet(t, tmp), suffix=".parquet")
    cf = _chunk_file(pos)
    row = {"episode_index": e, "tasks": [r["instruction"]], "length": n,
           "data/chunk_index": cf["chunk_index"], "data/file_index": cf["file_index"],
           "dataset_from_index": start, "dataset_to_index": start + n,
           f"videos/{IMAGE_KEY}/chunk_index": cf["chunk_index"], f"videos/{IMAGE_KEY}/file_index": cf["file_index"],
           f"videos/{IMAGE_KEY}/from_timestamp": 0.0, f"videos/{IMAGE_KEY}/to_timestamp": n / FPS,
           "task_name": r["task"], "seed": r["seed"], "success": r["success"], "end_reason": r["end_reason"],
           "layout_scale": float(r.get("layout_scale", 1.0))}
    for stat, v in _image_stats(px, min(8, n)).items():
        row[f"stats/{IMAGE_KEY}/{stat}"] = v
    for key, x in cols.items():
        for stat, v in _stats(x.reshape(n, -1)).items():
            row[f"stats/{key}/{stat}"] = v
    row["meta/episodes/chunk_index"], row["meta/episodes/file_index"] = 0, 0
    return cols, px, row, path


def publish(root) -> dict:
    """Rebuild the dataset's tables from ``staging/`` (episodes in plan order). Returns a summary."""
    import pyarrow as pa
    root = Path(root)
    with _locked(root):
        coll = json.loads((root / COLLECTION).read_text())
        stage = root / "staging"
        records = [json.loads((stage / f"p{pos:05d}.json").read_text())
                   for pos, _, _ in coll["plan"] if (stage / f"p{pos:05d}.json").exists()]
        kept = [r for r in records if r["success"] or coll["keep_failed"]]
        failed = [r for r in records if not r["success"]]
        tasks: dict[str, int] = {}
        for r in kept:
            tasks.setdefault(r["instruction"], len(tasks))
        optional = []
        for o in OPTIONAL_FEATURES:
            has = {(stage / f"p{r['pos']:05d}_{o.stage_suffix}.npy").exists() for r in kept}
            if len(has) > 1:
                raise ValueError(f"{stage}: some episodes have {o.key!r} and some do not "
                                 "(one collection records it for every episode or for none)")
            if has == {True}:
                optional.append(o)
        keep_paths = set()
        episodes, columns, pixels, start = [], {}, [], 0
        for e, r in enumerate(kept):
            cols, px, row, path = _publish_episode(root, stage, e, r, start, tasks, optional)
            for k, v in cols.items():
                columns.setdefault(k, []).append(v)
            pixels.append(px)
            keep_paths.add(path)
            episodes.append(row)
            start += r["length"]
        for stale in (root / "data").glob("chunk-*/file-*.parquet"):  # e.g. left by a --keep-failed change
            if stale not in keep_paths:
                stale.unlink()
        n_frames = start
        if episodes:
            atomic_write(root / "meta/episodes/chunk-000/file-000.parquet",
                         lambda tmp: _write_parquet(pa.Table.from_pylist(episodes), tmp), suffix=".parquet")
            atomic_write(root / "meta/tasks.parquet", lambda tmp: _write_parquet(_tasks_table(tasks), tmp), suffix=".parquet")
            stats = {IMAGE_KEY: _image_stats(np.concatenate(pixels), sum(min(8, r["length"]) for r in kept))}
            stats.update({k: _stats(np.concatenate(v).reshape(n_frames, -1)) for k, v in columns.items()})
            atomic_write_json(root / "meta/stats.json", stats)
        info = {"codebase_version": CODEBASE_VERSION, "robot_type": ROBOT_TYPE, "total_episodes": len(episodes),
                "total_frames": n_frames, "total_tasks": len(tasks), "chunks_size": CHUNKS_SIZE,
                "data_files_size_in_mb": 100, "video_files_size_in_mb": 200, "fps": FPS,
                "splits": {"train": f"0:{len(episodes)}"}, "data_path": DATA_PATH, "video_path": VIDEO_PATH,
                "features": features(tuple(o.key for o in optional))}
        atomic_write_json(root / "meta/info.json", info)
        keys = ("pos", "task", "seed", "instruction", "success", "end_reason", "length", "sim_s", "wall_s")
        coll["episodes"] = [{k: r[k] for k in (*keys, "layout_shift_xy_m") if k in r} for r in records]
        coll["failed"] = [{k: r[k] for k in ("pos", "task", "seed", "end_reason")} for r in failed]
        atomic_write_json(root / COLLECTION, coll)
        atomic_write_json(root / CHECKSUMS, {"sha256": _file_digests(root)})  # last: it vouches for the rest
    return {"episodes": len(episodes), "frames": n_frames, "failed": coll["failed"],
            "missing": len(coll["plan"]) - len(records)}


CHECKSUMS = "meta/checksums.json"  # sha256 of every data, video and metadata file (this project's, beside LeRobot's)
_META_JSON = ("meta/info.json", "meta/stats.json", COLLECTION)


def _write_parquet(table, path) -> None:
    import pyarrow.parquet as pq
    pq.write_table(table, path, write_page_checksum=True)  # a flipped byte is an error when read, not a value


def _file_digests(root: Path) -> dict[str, str]:  # the collection record too: training reads its codec digest
    import hashlib
    files = [*root.glob("data/chunk-*/file-*.parquet"), *root.glob("videos/*/chunk-*/file-*.mp4"),
             *root.glob("meta/episodes/chunk-*/file-*.parquet"), root / "meta/tasks.parquet", *(root / m for m in _META_JSON)]
    return {str(f.relative_to(root)): hashlib.sha256(f.read_bytes()).hexdigest() for f in sorted(files) if f.is_file()}


def verify_dataset(root) -> None:
    """Check every data, video and metadata file of a published dataset against ``meta/checksums.json``;
    a ValueError names the first file that is missing, unlisted or changed."""
    root = Path(root)
    listed_path = root / CHECKSUMS
    listed = json.loads(listed_path.read_text())["sha256"] if listed_path.is_file() else {}
    if not set(_META_JSON) & set(listed):  # none, or one from before it covered the metadata files
        raise ValueError(f"{root}: no {CHECKSUMS}, or one that predates its metadata files' digests (published by an "
                         f"older rwam_drake or not by rwam_drake.collect): rerun collect with the same --out to "
                         f"republish it (nothing is recollected), or skip the check (train --no-verify)")
    have = _file_digests(root)
    for name in sorted(set(listed) | set(have)):
        if name not in have:
            raise ValueError(f"{root / name}: listed in {CHECKSUMS} but missing")
        if name not in listed:
            raise ValueError(f"{root / name}: not listed in {CHECKSUMS} (a file added after publishing)")
        if have[name] != listed[name]:
            raise ValueError(f"{root / name}: its sha256 differs from {CHECKSUMS}: the file changed after publishing")


def _read_parquet(path):
    import pyarrow.parquet as pq
    try:
        return pq.read_table(path, page_checksum_verification=True)
    except (OSError, ValueError) as e:  # pyarrow's errors for a corrupt file or page
        raise ValueError(f"{path}: not a readable parquet file ({e})") from None


# ------------------------------------------------------------------ reading
@dataclass
class EpisodeData:
    episode_index: int
    instruction: str
    states: np.ndarray    # (N, 43) float32
    actions: np.ndarray   # (N, 78) float32
    video: Path           # its frames: read_frames()
    from_timestamp: float
    meta: dict            # the episodes-table row (seed, success, ... when present)
    on_plan_actions: np.ndarray | None = None  # (N, 78) float32, perturbed collections only
    commands: np.ndarray | None = None         # (N, 29) float32 decoder body commands, where recorded
    plan_targets: np.ndarray | None = None     # (N, 43) float32 the true plan's joint targets, perturbed only

    def read_frames(self, indices=None) -> np.ndarray:
        """(N, 224, 320, 3) uint8 RGB frames of this episode (all, or those at ``indices``)."""
        from rwam_drake.video import read_video
        first = int(round(self.from_timestamp * FPS))
        idx = np.arange(len(self.states)) if indices is None else np.asarray(indices)
        return read_video(self.video, first + idx)


def load_episodes(root) -> list[EpisodeData]:
    """The episodes of a LeRobotDataset v3.0 directory with the G1 features (this project's, or made
    elsewhere in the same layout). Errors name the file and the field."""
    root = Path(root)
    info_path = root / "meta/info.json"
    if not info_path.is_file():
        raise FileNotFoundError(f"not a LeRobot dataset: {info_path} missing")
    info = json.loads(info_path.read_text())
    if info.get("codebase_version") != CODEBASE_VERSION:
        raise ValueError(f"{info_path}: codebase_version {info.get('codebase_version')!r}, expected {CODEBASE_VERSION!r}")
    if info.get("fps") != FPS:
        raise ValueError(f"{info_path}: fps {info.get('fps')!r}, the G1 policy runs at {FPS}")
    want = features()
    for key in (IMAGE_KEY, STATE_KEY, ACTION_KEY):
        got = info.get("features", {}).get(key)
        if got is None or list(got.get("shape", [])) != want[key]["shape"]:
            raise ValueError(f"{info_path}: feature {key!r} must have shape {want[key]['shape']}, "
                             f"got {None if got is None else got.get('shape')}")
    task_rows = _read_parquet(root / "meta/tasks.parquet").to_pylist()
    text_key = "task" if task_rows and "task" in task_rows[0] else "__index_level_0__"
    tasks = {int(r["task_index"]): r[text_key] for r in task_rows}
    rows = []
    for f in sorted((root / "meta/episodes").glob("chunk-*/file-*.parquet")):
        rows += _read_parquet(f).to_pylist()
    out = []
    for row in sorted(rows, key=lambda r: r["episode_index"]):
        dpath = root / info["data_path"].format(chunk_index=row["data/chunk_index"], file_index=row["data/file_index"])
        table = _read_parquet(dpath).to_pydict()
        sel = [i for i, e in enumerate(table["episode_index"]) if e == row["episode_index"]]
        states = np.asarray([table[STATE_KEY][i] for i in sel], np.float32)
        actions = np.asarray([table[ACTION_KEY][i] for i in sel], np.float32)
        extra = {}
        for o in OPTIONAL_FEATURES:
            if o.key in info["features"]:
                if o.key not in table:
                    raise ValueError(f"{dpath}: info.json lists {o.key!r} but the data file has no such column")
                extra[o.attr] = np.asarray([table[o.key][i] for i in sel], np.float32)
        vpath = root / info["video_path"].format(video_key=IMAGE_KEY, chunk_index=row[f"videos/{IMAGE_KEY}/chunk_index"],
                                                 file_index=row[f"videos/{IMAGE_KEY}/file_index"])
        task = tasks[table["task_index"][sel[0]]] if sel else row["tasks"][0]
        out.append(EpisodeData(int(row["episode_index"]), task, states, actions, vpath,
                               float(row[f"videos/{IMAGE_KEY}/from_timestamp"]), row, **extra))
    return out


def split_data_spec(spec: str) -> tuple[Path, tuple[str, ...] | None]:
    """``DIR`` or ``DIR@task,task``: a dataset directory and, optionally, the tasks to take from it."""
    root, sep, names = str(spec).rpartition("@")
    if not sep:
        return Path(spec), None
    tasks = tuple(t for t in names.split(",") if t)
    if not root or not tasks:
        raise ValueError(f"{spec!r}: expected DIR or DIR@TASK[,TASK...]")
    return Path(root), tasks


def select_tasks(root, episodes: list[EpisodeData], tasks: tuple[str, ...] | None) -> list[EpisodeData]:
    """The episodes of ``tasks`` (their ``task_name`` column); all of them for None. Errors name the
    dataset, and the tasks it holds when a named one is absent."""
    if tasks is None:
        return episodes
    have = sorted({str(e.meta.get("task_name")) for e in episodes})
    if any("task_name" not in e.meta for e in episodes):
        raise ValueError(f"{root}: its episodes table has no 'task_name' column, so it cannot be split by task")
    missing = [t for t in tasks if t not in have]
    if missing:
        raise ValueError(f"{root}: no episodes of task {', '.join(missing)}; it holds {', '.join(have)}")
    return [e for e in episodes if e.meta["task_name"] in tasks]


def object_positions(root, episode: EpisodeData) -> tuple[list[str], np.ndarray]:
    """The task objects' world positions at each frame of a collected episode, (names, (N, objects, 3)):
    privileged information recorded beside the dataset, for probes and evaluation, never for a policy."""
    root, pos = Path(root), episode.meta.get("data/file_index", 0) + CHUNKS_SIZE * episode.meta.get("data/chunk_index", 0)
    rec = json.loads((root / "staging" / f"p{pos:05d}.json").read_text())
    return rec["object_names"], np.load(root / "staging" / f"p{pos:05d}_objects.npy")
