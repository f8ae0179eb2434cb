"""Compare what LeRobot returned (scripts/lerobot_dump.py) with what rwam_drake reads from the same dataset.

    .venv/bin/python scripts/compare_lerobot_dump.py DIR dump.npz     # exit status 1 on any difference"""
import hashlib
import sys

import numpy as np

from rwam_drake import dataset

root, dump = sys.argv[1], np.load(sys.argv[2])
episodes = dataset.load_episodes(root)
frame_digests = [hashlib.sha256(np.ascontiguousarray(f).tobytes()).hexdigest() for e in episodes for f in e.read_frames()]
ours = {"observation.state": np.concatenate([e.states for e in episodes]),
        "action": np.concatenate([e.actions for e in episodes]),
        "observation.images.head": np.asarray(frame_digests),
        "episode_index": np.concatenate([np.full(len(e.states), e.episode_index) for e in episodes]),
        "task": np.concatenate([[e.instruction] * len(e.states) for e in episodes])}
ok = True
for key, mine in ours.items():
    same = mine.shape == dump[key].shape and np.array_equal(mine, dump[key])
    ok &= same
    print(f"{key}: {'identical' if same else 'DIFFERENT'} {mine.shape}")
print(f"{len(episodes)} episodes, {len(ours['action'])} frames: {'LeRobot returns the same data' if ok else 'MISMATCH'}")
sys.exit(0 if ok else 1)
