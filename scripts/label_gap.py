"""How far a collection's recorded-command joint-target labels lie from the plan's own (collect --plan-labels),
in rad and in the shipped policy's normalized units, per joint group: the label noise the codec adds.
    .venv/bin/python scripts/label_gap.py datasets/plate_clean30 > gap.json"""
import json
import sys
from dataclasses import replace

import numpy as np

from rwam_drake import dataset
from rwam_drake.windows import target_labels

std = np.array(json.load(open("weights/policy/config.json"))["extra"]["normalization"]["action_std"])
eps = dataset.load_episodes(sys.argv[1])
if any(e.plan_targets is None for e in eps):
    sys.exit(f"{sys.argv[1]}: not every episode records action.plan_targets (collect --plan-labels)")
gap = np.concatenate([(target_labels(e) - target_labels(replace(e, plan_targets=None))) / std for e in eps])
groups = {"legs": slice(0, 12), "waist": slice(12, 15), "arms": slice(15, 29), "hands": slice(29, 43)}
out = {k: {"rms_rad": float(np.sqrt(((gap[:, s] * std[s]) ** 2).mean())),
           "mean_sq_normalized": float((gap[:, s] ** 2).mean())} for k, s in groups.items()}
out.update(all_mean_sq_normalized=float((gap ** 2).mean()), episodes=len(eps), frames=int(len(gap)),
           data=sys.argv[1])
print(json.dumps(out, indent=1))
