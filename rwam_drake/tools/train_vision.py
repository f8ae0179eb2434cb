"""Train the head-camera frame autoencoder: ``python -m rwam_drake.tools.train_vision --data DIR --out runs/frozen/vision``.

Frames: with ``--data`` (how ``scripts/rebuild_frozen.sh`` makes it; the shipped ``weights/vision`` was trained on renders), every ``--stride``-th frame of a demonstration
dataset's episodes, every ``--holdout``-th episode of each task held out (``tools.probe``'s split), so the
reported PSNR is on layouts the encoder never saw. Without it, frames are rendered kinematically (no
dynamics): the task's diagram with its head camera, the robot posed along the scripted expert's motion and
along random smooth motions (``rwam_drake.expert_motion``), the plates at their seeded poses (``--seeds``,
training seeds only) or scattered on the table; rendered frames are cached in ``.cache/vision_frames``,
keyed by the sources they depend on (``render_source_key``). Seeded, single-threaded: the same command
reproduces the same weights. The weights' config records the seeds of the layouts trained on. ``--out`` has
no default: the shipped ``weights/vision`` is only ever replaced on purpose, with the policy trained on it.
"""
from __future__ import annotations

import argparse
import json
import sys
import time

import rwam_drake  # noqa: F401
from rwam_drake import g1
from rwam_drake.cli import add_training_args, seeds_text, training_seeds
from rwam_drake.io import REPO_ROOT, atomic_save_npy, cache_root
import numpy as np

CACHE = cache_root() / "vision_frames"


def render_source_key(task: str) -> str:
    """Hash of the sources the rendered frames depend on: robot (meshes), camera, task scene, planner."""
    import hashlib
    src = REPO_ROOT / "rwam_drake"
    files = [src / "robots.py", src / "systems" / "camera.py", src / "scenario.py", src / "tasks" / "base.py",
             src / "tasks" / f"{task}.py",
             src / "planner.py", src / "kinematics.py"]
    return hashlib.sha256(b"".join(f.read_bytes() for f in files)).hexdigest()[:12]


def render_frames(task: str, seeds: list[int], per_seed: int, rng: np.random.Generator) -> np.ndarray:
    from pydrake.math import RigidTransform
    from rwam_drake.g1 import BODY_JOINTS, ROBOT_JOINTS, default_joint_positions
    from rwam_drake.robots import urdf_limits
    from rwam_drake.scenario import Scenario, WorldConfig
    from rwam_drake.tasks.base import TABLE_TOP_Z
    from rwam_drake.expert_motion import expert_motion, random_motion
    from rwam_drake.world import build_world, initialize

    lim = urdf_limits()
    lower = np.array([lim[n]["lower"] for n in BODY_JOINTS])
    upper = np.array([lim[n]["upper"] for n in BODY_JOINTS])
    frames = []
    for seed in seeds:
        world = build_world(Scenario(task=task, seed=seed, world=WorldConfig(camera=True, keep_frames=False)))
        ctx = world.diagram.CreateDefaultContext()
        initialize(world, ctx)
        plant, pc = world.plant, world.plant.GetMyMutableContextFromRoot(ctx)
        cam = world.diagram.GetSubsystemByName("head_camera")
        cc = cam.GetMyContextFromRoot(ctx)
        motion = expert_motion(task, seed)
        rand = random_motion(rng, lower, upper, default_joint_positions()[g1.BODY], seconds=20.0)
        poses0 = world.task.initial_object_poses()
        joints = [plant.GetJointByName(n, world.instance) for n in ROBOT_JOINTS]
        for k in range(per_seed):
            use_expert = k % 2 == 0
            src = motion if use_expert else rand
            q = default_joint_positions()
            q[g1.BODY] = src[rng.integers(len(src))]
            q[g1.HANDS] = rng.uniform(-0.3, 0.3, g1.NUM_HAND) + np.where(rng.random() < 0.5, 0.0, 1.0) * q[g1.HANDS]
            for j, v in zip(joints, q):
                j.set_angle(pc, float(np.clip(v, j.position_lower_limits()[0], j.position_upper_limits()[0])))
            for name, T in poses0.items():
                T = T.copy()
                if not use_expert or rng.random() < 0.3:  # scatter the objects on the table
                    T[:2, 3] = [rng.uniform(0.28, 0.55), rng.uniform(-0.3, 0.3)]
                    T[2, 3] = TABLE_TOP_Z + 0.0125 + (0.05 if rng.random() < 0.5 else 0.0)
                plant.SetFreeBodyPose(pc, plant.GetBodyByName(name), RigidTransform(T))
            img = cam.color_image_output_port().Eval(cc)
            frames.append(np.array(img.data[:, :, :3], copy=True))
    return np.stack(frames)


def dataset_frames(roots, stride: int, holdout: int) -> tuple[np.ndarray, np.ndarray, dict]:
    """(training frames, held-out frames, source record) of demonstration datasets: every ``stride``-th
    frame; every ``holdout``-th episode of each task (per dataset) held out, as ``tools.probe`` splits them."""
    from rwam_drake import dataset
    parts, seeds = {"train": [], "test": []}, {"train": [], "test": []}
    episodes = []
    for root in roots:
        count: dict = {}
        for ep in dataset.load_episodes(root):
            task = ep.meta.get("task_name", ep.instruction)
            episodes.append((ep, "test" if count.get(task, 0) % holdout == holdout - 1 else "train"))
            count[task] = count.get(task, 0) + 1
    for ep, split in episodes:
        parts[split].append(ep.read_frames(np.arange(0, len(ep.states), stride)))
        seeds[split].append(int(ep.meta["seed"]))
    if not parts["test"]:
        raise SystemExit(f"--data {' '.join(map(str, roots))}: needs at least {holdout} episodes of a task to hold one out")
    source = {"data": ",".join(map(str, roots)), "stride": stride, "holdout": holdout, "seeds": seeds_text(seeds["train"]),
              "heldout_seeds": seeds_text(seeds["test"]), "dataset_sha256": [_digest(r) for r in roots]}
    return np.concatenate(parts["train"]), np.concatenate(parts["test"]), source


def _digest(root) -> str:
    from rwam_drake.windows import dataset_digest
    return dataset_digest(root)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m rwam_drake.tools.train_vision", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True, help="where to write the weights (e.g. runs/frozen/vision)")
    p.add_argument("--task", default="plate_stack")
    p.add_argument("--seeds", type=training_seeds, default="1000-1005", help="rendered layouts (without --data)")
    p.add_argument("--per-seed", type=int, default=80)
    p.add_argument("--data", nargs="+", default=None, metavar="DIR",
                   help="train on the frames of demonstration datasets (rwam_drake.collect) instead of kinematic "
                        "renders: every --stride-th frame of every episode")
    p.add_argument("--stride", type=int, default=5)
    p.add_argument("--holdout", type=int, default=5, help="with --data: every n-th episode of each task is held out")
    add_training_args(p, steps=1500, batch=16, lr=2e-3)
    args = p.parse_args(argv)
    import torch
    from rwam_drake.vision import FrameAutoencoder, save_vision

    torch.set_num_threads(args.threads)
    t0 = time.perf_counter()
    if args.data is not None:
        train, test, source = dataset_frames(args.data, args.stride, args.holdout)
        source_key = "dataset"
    else:
        source_key = render_source_key(args.task)
        key = f"{args.task}_{seeds_text(args.seeds)}_{args.per_seed}_{args.seed}_{source_key}"
        path = CACHE / f"{key}.npy"
        if path.exists():
            frames = np.load(path)
        else:
            frames = render_frames(args.task, args.seeds, args.per_seed, np.random.default_rng(args.seed))
            atomic_save_npy(path, frames)
        n_test = max(8, len(frames) // 10)  # held-out frames of the same layouts
        perm = np.random.default_rng(args.seed).permutation(len(frames))
        test, train = frames[perm[:n_test]], frames[perm[n_test:]]
        source = {"task": args.task, "seeds": seeds_text(args.seeds), "per_seed": args.per_seed}
    frames_n = len(train) + len(test)
    print(f"[vision] {len(train)} training / {len(test)} held-out frames ready in {time.perf_counter() - t0:.0f} s",
          flush=True)

    gen = torch.Generator().manual_seed(args.seed)
    with torch.random.fork_rng():
        torch.manual_seed(args.seed)
        model = FrameAutoencoder()
    opt = torch.optim.AdamW(model.parameters(), lr=args.lr, weight_decay=1e-4)
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda i: min(1.0, (i + 1) / 50) * 0.5 * (1 + np.cos(np.pi * i / args.steps)))
    for step in range(args.steps):
        idx = torch.randint(0, len(train), (args.batch,), generator=gen)
        x = FrameAutoencoder.to_tensor(train[idx.numpy()])  # frames stay uint8: thousands of them as floats are GBs
        raw = model.encoder(x)
        loss = torch.nn.functional.mse_loss(torch.sigmoid(model.decoder(raw)), x) + 1e-4 * raw.pow(2).mean()
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        sched.step()
        if step % 250 == 0 or step == args.steps - 1:
            print(f"[vision] step {step:5d} mse {loss.item():.5f} t={time.perf_counter() - t0:.0f}s", flush=True)
    model.eval()
    with torch.inference_mode():
        raw = torch.cat([model.encoder(FrameAutoencoder.to_tensor(train[i:i + 64])) for i in range(0, len(train), 64)])
        tok = raw.flatten(2).transpose(1, 2).reshape(-1, model.config.dim)
        model.mean.copy_(tok.mean(0))
        model.std.copy_(tok.std(0).clamp_min(1e-3))
        sq = sum(float(np.sum((model.decode(model.encode(test[i:i + 64])).astype(np.float64) - test[i:i + 64]) ** 2))
                 for i in range(0, len(test), 64))
        test_psnr = float(10 * np.log10(255.0 ** 2 / (sq / test.size)))
    extra = {**source, "frames": int(frames_n),
             "steps": args.steps, "batch": args.batch, "lr": args.lr, "seed": args.seed, "threads": args.threads,
             "render_source_key": source_key, "heldout_psnr_db": round(test_psnr, 2), "wall_s": round(time.perf_counter() - t0, 1)}
    save_vision(args.out, model, extra)
    print(json.dumps(extra, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
