"""Load a dataset with LeRobot itself and dump every item (run with a LeRobot venv's python, not the project's).

    python scripts/lerobot_dump.py --root DIR --out dump.npz

Uses LeRobotDataset(repo_id, root=DIR, video_backend="pyav") (LeRobot's torchcodec decoder needs system
FFmpeg libraries this machine lacks). Saves, per item, the SHA-256 of the image as uint8 (H, W, 3) bytes,
the state, the action, the indices and the task string, for scripts/compare_lerobot_dump.py."""
import argparse
import hashlib

import numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset

p = argparse.ArgumentParser()
p.add_argument("--root", required=True)
p.add_argument("--repo-id", default="local/rwam_g1")
p.add_argument("--out", required=True)
args = p.parse_args()
ds = LeRobotDataset(args.repo_id, root=args.root, video_backend="pyav")
print(f"LeRobotDataset: {ds.num_episodes} episodes, {ds.num_frames} frames, fps {ds.fps}")
out = {k: [] for k in ("observation.images.head", "observation.state", "action", "episode_index", "frame_index", "task")}
for i in range(len(ds)):
    item = ds[i]
    img = (item["observation.images.head"].permute(1, 2, 0).numpy() * 255).round().astype(np.uint8)
    out["observation.images.head"].append(hashlib.sha256(np.ascontiguousarray(img).tobytes()).hexdigest())
    for k in ("observation.state", "action"):
        out[k].append(item[k].numpy())
    for k in ("episode_index", "frame_index"):
        out[k].append(int(item[k]))
    out["task"].append(item["task"])
np.savez(args.out, **{k: np.asarray(v) for k, v in out.items()})
print(f"wrote {args.out}")
