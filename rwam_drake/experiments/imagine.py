"""Imagined against observed video for one closed-loop rollout (the paper's qualitative figure):
``python -m rwam_drake.experiments.imagine --task T --seed S --out F.mp4 [--checkpoint DIR] [--still F.png] [--json F]``.

At every replanning cycle (time t) the policy predicts the clean video latents of its window's chunks:
chunk j ends, and its frame is due, at t + (j + 1) K / 10 s. This command decodes them with the frame
autoencoder and sets them above the camera frames that then came, cycle by cycle:

    now (reconstructed) | imagined +1.6 s | imagined +3.2 s | ...      (top row)
    now (camera)        | observed +1.6 s | observed +3.2 s | ...      (bottom row)

Each cycle's panel is held for the K control periods its chunk runs, so the mp4 plays at simulated time.
It also reports how far the imagination is from what came: the mean squared error between each imagined
latent and the frame encoder's latent of the frame that came, per horizon, beside the same error of a
policy that imagines nothing moves (the current frame's latent held: ``hold`` in ``--json``, the
baseline imagination has to beat). ``--still`` writes
one panel as a PNG (``--still-cycle``, default the second cycle: the first rolling one).

The policy is the shipped ``weights/policy`` unless ``--checkpoint`` names a run; Fast-WAM predicts no
video and is refused."""
from __future__ import annotations

import argparse
import sys

import numpy as np

import rwam_drake  # noqa: F401
from rwam_drake.cli import add_threads_arg, positive_seconds, seed_int, set_threads

TILE = (160, 112)  # width, height of one panel tile (half the camera's 320 x 224)


def _tile(rgb: np.ndarray | None, label: str) -> np.ndarray:
    import cv2
    if rgb is None:  # the episode ended before this frame was due
        img = np.full((TILE[1], TILE[0], 3), 60, np.uint8)
        cv2.putText(img, "not reached", (30, TILE[1] // 2), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (200, 200, 200), 1, cv2.LINE_AA)
    else:
        img = cv2.resize(np.ascontiguousarray(rgb), TILE, interpolation=cv2.INTER_AREA)
    cv2.rectangle(img, (0, 0), (TILE[0], 14), (0, 0, 0), -1)
    cv2.putText(img, label, (3, 11), cv2.FONT_HERSHEY_SIMPLEX, 0.38, (255, 255, 255), 1, cv2.LINE_AA)
    return img


def panels(cycles: list[dict], frames: list[np.ndarray], times: list[float], vision, chunk_s: float) -> tuple[list, list]:
    """One (2 x (1 + C)) image per cycle, and per cycle the latent MSE of each horizon (None: not reached),
    of the imagined latents and of the current one held (the still-world baseline)."""
    images, errors, held = [], [], []
    times = np.asarray(times)

    def frame_at(t):
        if len(times) == 0 or t > times[-1] + 1e-6:
            return None
        return frames[int(np.argmin(np.abs(times - t)))]

    for c in cycles:
        t = c["t"]
        imagined = vision.decode(c["predicted_video"])
        top = [_tile(vision.decode(c["observation_latent"]), f"t={t:.1f}s reconstructed")]
        bottom = [_tile(frame_at(t), f"t={t:.1f}s camera")]
        errs, hold = [], []
        for j, img in enumerate(imagined):
            due = t + (j + 1) * chunk_s
            seen = frame_at(due)
            top.append(_tile(img, f"imagined +{(j + 1) * chunk_s:.1f}s"))
            bottom.append(_tile(seen, f"observed t={due:.1f}s"))
            z = None if seen is None else vision.encode(seen)
            errs.append(None if z is None else float(np.mean((z - c["predicted_video"][j]) ** 2)))
            hold.append(None if z is None else float(np.mean((z - c["observation_latent"]) ** 2)))
        images.append(np.concatenate([np.concatenate(top, 1), np.concatenate(bottom, 1)], 0))
        errors.append(errs)
        held.append(hold)
    return images, errors, held


def horizon_means(per_cycle: list[list]) -> list:
    """Mean over cycles of each horizon's error (None where no cycle reached it)."""
    cols = [[e[j] for e in per_cycle if j < len(e) and e[j] is not None] for j in range(max(map(len, per_cycle)))]
    return [float(np.mean(v)) if v else None for v in cols]


def main(argv=None) -> int:
    from rwam_drake.tasks import TASKS
    p = argparse.ArgumentParser(prog="python -m rwam_drake.experiments.imagine", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", required=True, choices=sorted(TASKS))
    p.add_argument("--seed", type=seed_int, default=0, help="scene randomization seed (default 0)")
    p.add_argument("--method", default="rolling", choices=("rolling", "joint"), help="a method that predicts video")
    p.add_argument("--checkpoint", default=None, help="a trained run directory (default: the shipped weights/policy)")
    p.add_argument("--untrained", action="store_true", help="a randomly initialised policy (a pipeline check only)")
    p.add_argument("--duration", type=positive_seconds, default=None, help="stop after this many simulated seconds")
    p.add_argument("--out", required=True, help="the mp4 to write")
    p.add_argument("--still", default=None, help="also write one cycle's panel as a PNG")
    p.add_argument("--still-cycle", type=int, default=1, help="which cycle --still shows (default 1, the first rolling one)")
    p.add_argument("--json", default=None, help="write the rollout's result and the imagination error per horizon")
    add_threads_arg(p)
    args = p.parse_args(argv)
    set_threads(args.threads)

    from rwam_drake import g1
    from rwam_drake.episode import run_episode
    from rwam_drake.cli import shipped_checkpoint
    from rwam_drake.io import atomic_write, atomic_write_json
    from rwam_drake.scenario import PolicyConfig, Scenario, WorldConfig
    from rwam_drake.systems.camera import write_mp4
    from rwam_drake.vision import load_vision

    checkpoint = args.checkpoint
    if checkpoint is None and not args.untrained:
        checkpoint = shipped_checkpoint(p, args.method, "pass --checkpoint RUN (or --untrained)")
    if checkpoint is not None and args.untrained:
        p.error("--untrained and --checkpoint exclude each other")
    scenario = Scenario(task=args.task, seed=args.seed,
                        commander=PolicyConfig(method=args.method, checkpoint=checkpoint, untrained=args.untrained),
                        world=WorldConfig(keep_frames=True))
    cycles: list[dict] = []

    def record_cycle(world, context):  # a new cycle ran in the last 0.1 s: keep what it imagined
        s = world.policy.get_policy_state(world.policy.GetMyContextFromRoot(context))
        if s.cycle > len(cycles):
            cycles.append({"t": float(s.replan_t_s), "predicted_video": s.predicted_video.astype(np.float32),
                           "observation_latent": s.observation_latent.astype(np.float32)})

    try:
        ep = run_episode(scenario, duration_s=args.duration, on_tick=record_cycle)
    except (FileNotFoundError, ValueError) as e:
        p.error(str(e))
    r = ep.result
    K = ep.world.policy.runtime.K
    chunk_s = K * g1.CONTROL_PERIOD_S
    vision = load_vision(scenario.commander.vision_dir)[0]
    images, errors, held = panels(cycles, ep.world.recorder.frames(ep.context), ep.world.recorder.times(ep.context),
                            vision, chunk_s)
    if not images:
        p.error("the rollout ended before the policy's first cycle")
    write_mp4(args.out, [img for img in images for _ in range(K)], fps=1.0 / g1.CONTROL_PERIOD_S)
    if args.still:
        import cv2
        i = min(max(args.still_cycle, 0), len(images) - 1)
        atomic_write(args.still, lambda tmp: cv2.imwrite(tmp, cv2.cvtColor(images[i], cv2.COLOR_RGB2BGR)), suffix=".png")
    mse, mse_hold = horizon_means(errors), horizon_means(held)
    print(f"[imagine] {args.task} seed {args.seed}: success={r.success} reason={r.reason} sim_s={r.sim_s:.1f}; "
          f"{len(cycles)} cycles -> {args.out}")
    def fmt(m):
        return ", ".join(f"+{(j + 1) * chunk_s:.1f}s {v:.3f}" if v is not None else f"+{(j + 1) * chunk_s:.1f}s -"
                         for j, v in enumerate(m))
    print(f"[imagine] imagined-vs-observed latent MSE per horizon: {fmt(mse)}")
    print(f"[imagine] the current frame held (nothing moves):     {fmt(mse_hold)}")
    if args.json:
        atomic_write_json(args.json, {"task": args.task, "seed": args.seed, "method": args.method, "checkpoint": checkpoint,
                                      "success": r.success, "end_reason": r.reason, "sim_s": r.sim_s, "cycles": len(cycles),
                                      "chunk_s": chunk_s, "latent_mse_per_horizon": mse,
                                      "latent_mse_per_cycle": errors, "hold_latent_mse_per_horizon": mse_hold,
                                      "hold_latent_mse_per_cycle": held})
    return 0


if __name__ == "__main__":
    sys.exit(main())
