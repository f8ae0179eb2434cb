"""Train the SONIC-style motion-latent codec: ``python -m rwam_drake.tools.train_codec --out runs/frozen/codec``.

Data (all kinematic, no simulator):
  * expert motions: each task's plan through ``rwam_drake.planner.ExpertPlanner`` (``--tasks``, default
    all three, as the shipped weights) sampled at 50 Hz with the pelvis at its nominal pose, for
    ``--train-seeds`` (held out: ``--test-seeds``); no diagram is built;
  * randomized smooth reachable motions: minimum-jerk moves between random postures inside the URDF
    limits (legs and waist near the standing pose, arms over most of their range), random durations.
Training: AdamW, cosine schedule, teacher forcing with noise on the decoder's "last action" and
lagged noisy joint positions/velocities as proprioception. Evaluation: closed-loop reconstruction RMS
(decoder fed its own outputs, ``codec.decode_sequence``) on the held-out expert seeds.

Seeded and single-threaded by default (``--threads 1``): the same command reproduces the same weights.
``--out`` has no default: the shipped ``weights/codec`` (trained on seeds 0-9, which training seeds now
exclude) is only ever replaced on purpose, with the policy trained through it. Expert motions are cached in ``.cache/codec_data``, keyed by what they are sampled from (the
plan's numbers and its IK knots), so edits to source text alone do not invalidate them; the weights'
config records a digest of the motions they were trained on (``expert_motions_sha256``).
"""
from __future__ import annotations

import argparse
import json
import sys
import time

import rwam_drake  # noqa: F401  (LCM_DEFAULT_URL before pydrake)
from rwam_drake import g1
from rwam_drake.cli import add_training_args, seeds_text, training_seeds
from rwam_drake.expert_motion import expert_motion, motions_digest, random_motion

import numpy as np

def windows(seq_norm: np.ndarray):
    """All (last action, next 5) pairs of a normalized (T, 29) sequence."""
    T = len(seq_norm)
    idx = np.arange(1, T - 5 + 1)
    fut = np.stack([seq_norm[idx + k] for k in range(5)], axis=1)  # (n, 5, 29)
    last = seq_norm[idx - 1]
    hist = np.stack([seq_norm[np.maximum(idx - 1 - k, 0)] for k in range(4)], axis=1)  # for lagged q
    return last, fut, hist


def training_windows(codec, train_seqs, n_expert_seqs: int):
    """(last action, next 5 targets, 4 past targets, draw probabilities) over every normalized sequence."""
    import torch
    parts = [windows(codec.normalize(s)) for s in train_seqs]
    # weight expert windows up: they are what the policy will be trained to emit
    w = np.concatenate([np.full(len(pt[0]), 4.0 if i < n_expert_seqs else 1.0) for i, pt in enumerate(parts)])
    last = torch.from_numpy(np.concatenate([pt[0] for pt in parts]).astype(np.float32))
    fut = torch.from_numpy(np.concatenate([pt[1] for pt in parts]).astype(np.float32))
    hist = torch.from_numpy(np.concatenate([pt[2] for pt in parts]).astype(np.float32))
    return last, fut, hist, torch.from_numpy(w / w.sum())


def fit(codec, cfg, data, steps: int, batch: int, lr: float, gen, t0: float) -> None:
    """AdamW with warm-up and cosine decay; teacher forcing with a drifting last command and lagged, noisy
    proprioception, the decoder fed its own outputs over the 5 ticks of each latent."""
    import torch
    from rwam_drake import codec as C
    last, fut, hist, probs = data
    opt = torch.optim.AdamW(codec.parameters(), lr=lr, weight_decay=1e-4)
    warm = max(1, steps // 20)
    sched = torch.optim.lr_scheduler.LambdaLR(
        opt, lambda i: min(1.0, (i + 1) / warm) * 0.5 * (1 + np.cos(np.pi * min(1.0, i / steps))))
    scale = torch.tensor(cfg.arrays()[1], dtype=torch.float32)
    codec.train()
    for step in range(steps):
        idx = torch.multinomial(probs, batch, replacement=True, generator=gen)
        f, l0, h = fut[idx], last[idx], hist[idx]
        # the decoder's current command: the true last target, sometimes off by a drift to correct
        drift = torch.where(torch.rand((len(l0), 1), generator=gen) < 0.3, 0.05, 0.01)
        prev = l0 + drift * torch.randn(l0.shape, generator=gen)
        z = codec.encoder(f, prev).flatten(1)
        loss = 0.0
        seq = torch.cat([h.flip(1), f], dim=1)  # (B, 4 + 5, 29): the 4 past targets, then the 5 future ones
        for k in range(5):
            lag = int(torch.randint(1, 4, (1,), generator=gen))
            q = seq[:, 3 + k - lag + 1 - 1]  # target 'lag' ticks before tick k
            q_prev = seq[:, max(0, 3 + k - lag - 1)]
            # measured joints: lagged and noisy, so the decoder leans on the latent and its last action
            qn = q + 0.05 * torch.randn(q.shape, generator=gen)
            v = (q - q_prev) * scale / C.DT * C.JOINT_VEL_SCALE + 0.05 * torch.randn(q.shape, generator=gen)
            ang = 0.1 * torch.randn((len(q), 3), generator=gen) * C.ANG_VEL_SCALE
            pro = torch.cat([ang, qn, v, prev], dim=1)
            a = codec.decoder(z, torch.full((len(q),), k), pro)
            loss = loss + (((a - f[:, k]) * scale) ** 2).mean()
            # feed its own output forward (closed loop), plus a little noise
            prev = a + 0.005 * torch.randn(a.shape, generator=gen)
        loss = loss / 5
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        sched.step()
        if step % 500 == 0 or step == steps - 1:
            print(f"[codec] step {step:5d} loss(rad^2) {loss.item():.3e} rms {loss.item() ** 0.5:.4f} rad "
                  f"t={time.perf_counter() - t0:.0f}s", flush=True)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m rwam_drake.tools.train_codec", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True, help="where to write the weights (e.g. runs/frozen/codec)")
    p.add_argument("--tasks", default="plate_stack,doll_place,bead_pour",
                   help="comma-separated tasks whose expert motions the codec is trained on")
    p.add_argument("--train-seeds", type=training_seeds, default="1000-1019", help="expert layouts trained on (training seeds: 1000 up)")
    p.add_argument("--test-seeds", type=training_seeds, default="2000-2002", help="held-out expert layouts the reconstruction is scored on")
    p.add_argument("--random-seqs", type=int, default=300)
    add_training_args(p, steps=6000, batch=256, lr=2e-3)
    args = p.parse_args(argv)

    import torch
    from rwam_drake import codec as C
    from rwam_drake.g1 import BODY_JOINTS, default_joint_positions
    from rwam_drake.robots import urdf_limits

    torch.set_num_threads(args.threads)
    t0 = time.perf_counter()
    lim = urdf_limits()
    lower = np.array([lim[n]["lower"] for n in BODY_JOINTS])
    upper = np.array([lim[n]["upper"] for n in BODY_JOINTS])
    default = default_joint_positions()[g1.BODY]
    cfg = C.CodecConfig(default=tuple(default.tolist()), scale=tuple(((upper - lower) / 2).tolist()))
    gen = torch.Generator().manual_seed(args.seed)
    with torch.random.fork_rng():   # seeded init without leaving the global RNG changed
        torch.manual_seed(args.seed)
        codec = C.MotionCodec(cfg)

    tasks = [t.strip() for t in args.tasks.split(",") if t.strip()]
    from rwam_drake.tasks import TASKS
    unknown = [t for t in tasks if t not in TASKS]
    if unknown:
        p.error(f"--tasks: unknown task(s) {unknown}; choose from {sorted(TASKS)}")
    print(f"[codec] expert motions {tasks} seeds {seeds_text(args.train_seeds)} / held out {seeds_text(args.test_seeds)}", flush=True)
    train_seqs = [expert_motion(t, s) for t in tasks for s in args.train_seeds]
    test_seqs = {t: [expert_motion(t, s) for s in args.test_seeds] for t in tasks}
    n_expert_seqs = len(train_seqs)
    n_expert = sum(len(s) for s in train_seqs)
    rng = np.random.default_rng(args.seed)
    train_seqs += [random_motion(rng, lower, upper, default) for _ in range(args.random_seqs)]
    t_data = time.perf_counter() - t0
    print(f"[codec] data ready in {t_data:.0f} s: {n_expert} expert ticks, {len(train_seqs)} sequences", flush=True)

    data = training_windows(codec, train_seqs, n_expert_seqs)
    print(f"[codec] {len(data[0])} training windows", flush=True)
    fit(codec, cfg, data, args.steps, args.batch, args.lr, gen, t0)
    codec.eval()

    def rms(seqs):
        err = [C.decode_sequence(codec, s) - s[1:1 + (len(s) - 1) // 5 * 5] for s in seqs]
        e = np.concatenate(err)
        return float(np.sqrt(np.mean(e ** 2))), float(np.max(np.abs(e)))
    per_task = {t: rms(seqs) for t, seqs in test_seqs.items()}
    test_rms, test_max = rms([s for seqs in test_seqs.values() for s in seqs])
    train_rms, _ = rms(train_seqs[:2])
    wall = time.perf_counter() - t0
    extra = {"tasks": tasks, "train_seeds": seeds_text(args.train_seeds), "test_seeds": seeds_text(args.test_seeds),
             "random_seqs": args.random_seqs, "steps": args.steps, "batch": args.batch, "lr": args.lr,
             "seed": args.seed, "threads": args.threads,
             "expert_motions_sha256": {t: motions_digest([expert_motion(t, s) for s in args.train_seeds])
                                       for t in tasks},
             "heldout_expert_rms_rad": test_rms, "heldout_expert_max_abs_rad": test_max,
             "heldout_expert_rms_rad_per_task": {t: r for t, (r, _) in per_task.items()},
             "train_expert_rms_rad": train_rms, "wall_s": round(wall, 1)}
    C.save_codec(args.out, codec, extra)
    print(json.dumps(extra, indent=2))
    print(f"[codec] held-out expert closed-loop reconstruction RMS {test_rms:.4f} rad (max {test_max:.3f}); "
          f"wrote {args.out} in {wall:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
