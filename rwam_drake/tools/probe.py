"""Does the frozen frame encoder see what the tasks need? A linear probe from the frame latent to the
objects' positions: ``python -m rwam_drake.tools.probe --data DIR [--vision weights/vision] [--json out.json]``.

For each task in a collected dataset, frames of the training episodes (every ``--stride``-th) are encoded
by the frame encoder; a ridge regression maps the latent (16 x 16 = 256 numbers) to the task objects'
xyz positions (recorded beside the dataset). Held-out episodes (every ``--holdout``-th) measure its
error in millimetres, against the error of always predicting the training mean (what a latent that
cannot locate the objects achieves), over all frames and over the first ``--start-s`` seconds, before
the robot touches anything: there the objects differ only by their seeded placement (about +-1.5 cm),
and the grasps tolerate a few millimetres, so a useful encoder must do far better than the mean."""
from __future__ import annotations

import argparse
import sys

import numpy as np

import rwam_drake  # noqa: F401


def ridge_fit(X: np.ndarray, Y: np.ndarray, alpha: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Standardized ridge regression; returns (mean_x, std_x, W, b) for Y ~ ((X - mean) / std) W + b."""
    mx, sx = X.mean(0), X.std(0) + 1e-6
    Z = (X - mx) / sx
    b = Y.mean(0)
    W = np.linalg.solve(Z.T @ Z + alpha * len(Z) * np.eye(Z.shape[1]), Z.T @ (Y - b))
    return mx, sx, W, b


def probe_task(latents_train, pos_train, latents_test, pos_test, alphas=(1e-4, 1e-3, 1e-2, 1e-1)) -> dict:
    """Errors [mm] of the best ridge probe (alpha chosen on a split of the training episodes' frames)."""
    Xtr, Ytr = latents_train.reshape(len(latents_train), -1), pos_train.reshape(len(pos_train), -1)
    Xte, Yte = latents_test.reshape(len(latents_test), -1), pos_test.reshape(len(pos_test), -1)
    cut = int(0.8 * len(Xtr))
    best = None
    for a in alphas:
        mx, sx, W, b = ridge_fit(Xtr[:cut], Ytr[:cut], a)
        err = np.sqrt(np.mean((((Xtr[cut:] - mx) / sx) @ W + b - Ytr[cut:]) ** 2))
        if best is None or err < best[0]:
            best = (err, a)
    mx, sx, W, b = ridge_fit(Xtr, Ytr, best[1])
    pred = ((Xte - mx) / sx) @ W + b
    err = (pred - Yte).reshape(len(Yte), -1, 3)
    base = (Ytr.mean(0) - Yte).reshape(len(Yte), -1, 3)
    dist, base_dist = np.linalg.norm(err, axis=-1), np.linalg.norm(base, axis=-1)
    return {"alpha": best[1], "test_frames": int(len(Yte)),
            "rms_mm_per_axis": (1000 * np.sqrt(np.mean(err ** 2, axis=(0, 1)))).round(2).tolist(),
            "median_mm": round(float(1000 * np.median(dist)), 2), "p90_mm": round(float(1000 * np.quantile(dist, 0.9)), 2),
            "mean_predictor_median_mm": round(float(1000 * np.median(base_dist)), 2)}


def main(argv=None) -> int:
    from rwam_drake import dataset
    from rwam_drake.io import atomic_write_json, progress_bar
    from rwam_drake.vision import load_vision
    p = argparse.ArgumentParser(prog="python -m rwam_drake.tools.probe", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", required=True, help="a dataset written by rwam_drake.collect")
    p.add_argument("--vision", default=None, help="frame-encoder directory (default: weights/vision)")
    p.add_argument("--stride", type=int, default=5, help="use every n-th frame (default 5)")
    p.add_argument("--holdout", type=int, default=5, help="every n-th episode of a task is held out (default 5)")
    p.add_argument("--start-s", type=float, default=2.0, help="the 'start' frames: before this time (default 2 s)")
    p.add_argument("--json", default=None)
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)
    import torch
    torch.set_num_threads(1)
    vision, _ = load_vision(args.vision)
    by_task: dict[str, dict] = {}
    episodes = dataset.load_episodes(args.data)
    for k, ep in enumerate(progress_bar(not args.no_progress, episodes, desc="encode", unit="episode")):
        names, pos = dataset.object_positions(args.data, ep)
        idx = np.arange(0, len(ep.states), args.stride)
        lat = vision.encode(ep.read_frames(idx))
        task = by_task.setdefault(ep.meta.get("task_name", ep.instruction), {"names": names, "n": 0, "train": [], "test": []})
        split = "test" if task["n"] % args.holdout == args.holdout - 1 else "train"
        task["n"] += 1
        # the beads of bead_pour are many small objects: probe the cup and the glass
        keep = [i for i, n in enumerate(names) if not n.startswith("bead_")]
        task[split].append((lat, pos[idx][:, keep], idx < args.start_s * dataset.FPS))
        task["names"] = [names[i] for i in keep]
    out = {}
    for name, t in by_task.items():
        if not t["train"] or not t["test"]:
            print(f"[probe] {name}: needs at least {args.holdout} episodes (has {t['n']})")
            continue
        cat = lambda parts, i: np.concatenate([x[i] for x in parts])  # noqa: E731
        res = {"objects": t["names"], "episodes": t["n"]}
        for subset in ("all", "start"):
            pick = (lambda parts: cat(parts, 2)) if subset == "start" else (lambda parts: np.ones(len(cat(parts, 0)), bool))
            tr, te = pick(t["train"]), pick(t["test"])
            res[subset] = probe_task(cat(t["train"], 0)[tr], cat(t["train"], 1)[tr], cat(t["test"], 0)[te], cat(t["test"], 1)[te])
            r = res[subset]
            print(f"[probe] {name} ({subset} frames): object position error median {r['median_mm']} mm (p90 {r['p90_mm']}), "
                  f"per axis RMS {r['rms_mm_per_axis']} mm; the mean predictor: {r['mean_predictor_median_mm']} mm")
        out[name] = res
    if args.json:
        atomic_write_json(args.json, {"data": str(args.data), "vision": args.vision or "weights/vision",
                                      "stride": args.stride, "holdout": args.holdout, "start_s": args.start_s, "tasks": out})
    return 0


if __name__ == "__main__":
    sys.exit(main())
