"""Label noise against layout signal in a plan-labelled collection (collect --plan-labels), in the shipped
policy's normalized units: how far the recorded-command joint-target labels lie from the plan's own, per
joint group (the noise the codec adds), and how much of the plan labels the layout explains across
episodes, per time window (a least-squares fit on the objects' initial x, y: the signal a policy must read
from the frame).
    .venv/bin/python scripts/label_gap.py datasets/plate_clean30 > gap.json"""
import json
import sys
from dataclasses import replace

import numpy as np

from rwam_drake import dataset
from rwam_drake.windows import target_labels

root = sys.argv[1]
std = np.array(json.load(open("weights/policy/config.json"))["extra"]["normalization"]["action_std"])
eps = dataset.load_episodes(root)
if any(e.plan_targets is None for e in eps):
    sys.exit(f"{root}: not every episode records action.plan_targets (collect --plan-labels)")
gap = np.concatenate([(target_labels(e) - target_labels(replace(e, plan_targets=None))) / std for e in eps])
groups = {"legs": slice(0, 12), "waist": slice(12, 15), "arms": slice(15, 29), "hands": slice(29, 43)}
out = {k: {"rms_rad": float(np.sqrt(((gap[:, s] * std[s]) ** 2).mean())),
           "mean_sq_normalized": float((gap[:, s] ** 2).mean())} for k, s in groups.items()}
out.update(all_mean_sq_normalized=float((gap ** 2).mean()), episodes=len(eps), frames=int(len(gap)), data=root)

labels = [target_labels(e) / std for e in eps]
T = min(len(x) for x in labels)
Y = np.stack([x[:T] for x in labels])  # (E, T, 43)
X = np.stack([dataset.object_positions(root, e)[1][0, :, :2].reshape(-1) for e in eps])
X = X - X.mean(0)
out["layout_signal"] = {}
for t0, t1 in ((0.0, 2.0), (5.5, 6.5), (7.3, 8.3)):
    Yw = Y[:, int(t0 * dataset.FPS):int(t1 * dataset.FPS)].mean(1)
    Yw = Yw - Yw.mean(0)
    fit = X @ np.linalg.lstsq(X, Yw, rcond=None)[0]
    out["layout_signal"][f"{t0:g}-{t1:g} s"] = {"explained_mean_sq_normalized": float((fit ** 2).mean()),
                                               "arms_explained": float((fit[:, groups['arms']] ** 2).mean()),
                                               "arms_across_episodes": float((Yw[:, groups['arms']] ** 2).mean())}
print(json.dumps(out, indent=1))
