"""Where in an episode does the head frame still show the plates' layout? A ridge probe (tools.probe's) from
the frame latent to the objects' initial positions, fitted on the frames of one time window in training
episodes and tested on the same window of held-out ones, per axis, against the mean predictor.
    .venv/bin/python scripts/probe_by_time.py --train datasets/plate_clean30 datasets/plate_shift30 \
        --test datasets/plate_val12 > probe_by_time.json"""
import argparse
import json

import numpy as np

from rwam_drake import dataset
from rwam_drake.tools.probe import probe_task
from rwam_drake.vision import load_vision

WINDOWS_S = ((0.0, 2.0), (5.5, 6.5), (7.3, 8.3))
p = argparse.ArgumentParser()
p.add_argument("--train", nargs="+", required=True)
p.add_argument("--test", required=True)
p.add_argument("--vision", default=None)
args = p.parse_args()
import torch  # noqa: E402
torch.set_num_threads(1)
vision, _ = load_vision(args.vision)


def frames(roots):
    out = {w: ([], []) for w in WINDOWS_S}
    for root in roots:
        for ep in dataset.load_episodes(root):
            _, pos = dataset.object_positions(root, ep)
            for w in WINDOWS_S:
                idx = np.arange(int(w[0] * dataset.FPS), int(w[1] * dataset.FPS))
                out[w][0].append(vision.encode(ep.read_frames(idx)))
                out[w][1].append(np.repeat(pos[:1], len(idx), 0))  # the layout: where the objects began
    return {w: (np.concatenate(a), np.concatenate(b)) for w, (a, b) in out.items()}


tr, te = frames(args.train), frames([args.test])
res = {f"{w[0]:g}-{w[1]:g} s": probe_task(tr[w][0], tr[w][1], te[w][0], te[w][1]) for w in WINDOWS_S}
print(json.dumps({"train": args.train, "test": args.test, "vision": args.vision or "weights/vision",
                  "windows": res}, indent=1))
