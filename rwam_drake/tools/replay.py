"""Replay dataset episodes open loop through the motion-latent decoder, as recorded, smoothed or noised:
``python -m rwam_drake.tools.replay --data DIR --episodes 0,50,100 [--smooth-actions 5] [--noise-std 0.5] [--workers 2] [--json F]``.

Each episode runs in the scene it was recorded in (its task and seed) with the ``replay`` commander
(``systems.replay.ActionReplay`` -> ``SonicDecoder``). It answers two questions about a dataset's actions:
do they still do the task open loop (a deterministic simulator repeats the recording), and how much
error can they take: ``--smooth-actions N`` averages the motion latent over N centred frames (what
the retired ``train --smooth-actions N`` trained on), ``--noise-std S`` adds white noise of S x the dataset's action std
to it (a policy's error, for scale). ``--targets`` plays the episode's joint targets instead (its next-frame
decoder commands and hand commands, what ``train`` trains on by default), each encoded
against the decoder's command: does that path do the task?"""
from __future__ import annotations

import argparse
import sys

import rwam_drake  # noqa: F401
from rwam_drake.cli import add_smooth_actions_arg, add_threads_arg, add_workers_arg, parse_seeds, set_threads
from rwam_drake.workers import run_jobs


def replay_episode(data: str, episode: int, smooth_actions: int, noise_std: float, threads: int,
                   targets: bool = False) -> dict:
    from rwam_drake import dataset
    from rwam_drake.episode import run_episode
    from rwam_drake.scenario import ReplayConfig, Scenario, WorldConfig, plant_config
    set_threads(threads)
    meta = dataset.load_episodes(data)[episode].meta
    steps = dataset.collection_field(data, "physics", dataset.PHYSICS_1)["time_step_s"] or {}
    plant = plant_config(meta["task_name"], steps.get(meta["task_name"], 0.005))  # the step it was recorded at
    scenario = Scenario(task=meta["task_name"], seed=int(meta["seed"]),
                        layout_scale=float(meta.get("layout_scale", 1.0)),  # the scene it was recorded in
                        world=WorldConfig(camera=False, keep_frames=False, plant=plant),
                        commander=ReplayConfig(data=str(data), episode=episode, smooth_actions=smooth_actions,
                                               noise_std=noise_std, targets=targets))
    result = run_episode(scenario, progress=False).result
    return {"episode": episode, "task": result.task, "seed": result.seed, "targets": targets,
            "smooth_actions": smooth_actions,
            "noise_std": noise_std, "success": result.success, "reason": result.reason, "sim_s": round(result.sim_s, 2)}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m rwam_drake.tools.replay", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", required=True, help="a LeRobotDataset v3.0 directory recorded by rwam_drake.collect")
    p.add_argument("--episodes", type=parse_seeds, default=[0], help="episode indices, e.g. 0,50,100 or 0-9")
    add_smooth_actions_arg(p, "centred N-frame average of the latent (odd)")
    p.add_argument("--noise-std", type=float, default=0.0, metavar="S", help="white latent noise, S x the action std")
    p.add_argument("--targets", action="store_true",
                   help="play the joint targets (next-frame decoder commands) through the codec instead of the latents")
    add_workers_arg(p, "episodes")
    p.add_argument("--json", default=None, help="write the results here")
    add_threads_arg(p)
    args = p.parse_args(argv)
    if args.noise_std < 0:
        p.error("--noise-std must be >= 0")
    if args.targets and (args.smooth_actions != 1 or args.noise_std > 0):
        p.error("--targets plays the joint targets as recorded: drop --smooth-actions and --noise-std")
    from rwam_drake import dataset
    from rwam_drake.io import atomic_write_json
    from rwam_drake.scenario import PHYSICS_VERSION
    version = dataset.collection_field(args.data, "physics", dataset.PHYSICS_1)["version"]
    if version != PHYSICS_VERSION:
        p.error(f"--data {args.data}: collected at physics {version}, and this code runs physics {PHYSICS_VERSION} "
                f"(scenario.PHYSICS_VERSION): its actions would not replay as recorded")
    try:
        n = len(dataset.load_episodes(args.data))
    except (FileNotFoundError, ValueError) as e:
        p.error(str(e))
    bad = [e for e in args.episodes if not 0 <= e < n]
    if bad:
        p.error(f"--episodes {bad}: {args.data} holds episodes 0-{n - 1}")
    rows = []

    def report(row):
        rows.append(row)
        print(f"[replay] episode {row['episode']} {row['task']} seed {row['seed']}: success={row['success']} "
              f"reason={row['reason']} sim_s={row['sim_s']}", flush=True)

    jobs = [(str(args.data), e, args.smooth_actions, args.noise_std, args.threads, args.targets) for e in args.episodes]
    run_jobs(replay_episode, jobs, args.workers, report)
    rows.sort(key=lambda r: r["episode"])
    print(f"[replay] {sum(r['success'] for r in rows)}/{len(rows)} succeed "
          f"({'joint targets' if args.targets else 'latents'}, smooth_actions={args.smooth_actions}, "
          f"noise_std={args.noise_std})")
    if args.json:
        atomic_write_json(args.json, {"data": str(args.data), "targets": args.targets,
                                      "smooth_actions": args.smooth_actions,
                                      "noise_std": args.noise_std, "episodes": rows})
    return 0


if __name__ == "__main__":
    sys.exit(main())
