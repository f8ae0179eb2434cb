"""Record scripted-expert demonstrations as a LeRobotDataset v3.0:
``python -m rwam_drake.collect --tasks all --episodes 50 --workers 2 --out DIR [--shard I/N]``.

Each episode is the task's scripted expert acting through the motion-latent codec (``expert_latent``), so
the recorded 78-d actions are the ones the decoder executes. Every 10 Hz decision gives one frame: the
head-camera RGB (320x224), the 43 joint positions, the action and the instruction. Each episode records
its task, seed, success and end reason. Failed expert episodes are kept out of the training data and
listed in ``meta/rwam_collection.json`` (``--keep-failed`` keeps them).

Seeds: training episodes use seeds ``--seed-start`` (default 1000) upward, disjoint from the evaluation
seeds 0-99 (``rwam_drake.dataset.EVAL_SEEDS``).

Recovery data (``--perturb ARMS,WAIST,LEGS``, DART-style): the expert executes its plan plus smooth
per-joint noise of these amplitudes (``rwam_drake.scenario.MotionPerturbation``) while the recorded action
stays the clean expert's, the latent that brings the robot back onto the plan. ``--layout-shift M``: the
body follows the plan made for the objects shifted by up to M metres (seeded per episode), faded back to
the true plan on the way into each grasp, while the labels stay the true plan's, among them its joint
targets (``action.plan_targets``, what ``joint_targets`` training learns from such episodes): states that
point at the wrong layout, with only the frame to show the right one.

Writes are atomic per episode and a rerun resumes: each finished episode is staged under ``DIR/staging``
(its record written last), and the dataset's tables are rebuilt from the staged episodes in plan order
(``rwam_drake.dataset.publish``), so a resumed run gives the same dataset as an uninterrupted one.
``--workers N`` runs the episodes in N worker processes, each replaced after a few episodes (pydrake
never frees Python systems);
``--shard I/N`` takes every N-th episode of the plan, for a cluster job array sharing DIR."""
from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import rwam_drake  # noqa: F401  (LCM_DEFAULT_URL before pydrake)
from rwam_drake.cli import (add_threads_arg, add_time_step_arg, add_workers_arg, parse_tasks, positive_int,
                            positive_seconds, set_threads, shard_arg, time_step_s)
from rwam_drake.workers import run_jobs


def plan_episodes(tasks: list[str], episodes: int, seed_start: int) -> list[tuple[int, str, int]]:
    """[(plan position, task, seed)]: each task's seeds in turn, task by task."""
    return [(i * episodes + k, task, seed_start + k) for i, task in enumerate(tasks) for k in range(episodes)]


@dataclass(frozen=True)
class DemoSettings:
    """What every demonstration of one collection shares (picklable: it goes to the worker processes,
    where each episode's Scenario is built; pydrake's configs do not pickle)."""
    time_step_s: float | None  # None: each task's own
    duration_s: float | None = None
    threads: int = 1
    perturb_rad: tuple = (0.0, 0.0, 0.0)
    codec_dir: str | None = None
    layout_shift_m: float = 0.0
    plan_labels: bool = False

    def scenario(self, task: str, seed: int):
        """One demonstration: the expert acting through the codec, the camera recording."""
        from rwam_drake.scenario import ExpertLatentConfig, MotionPerturbation, Scenario, WorldConfig, plant_config
        arms, waist, legs = self.perturb_rad
        perturbation = MotionPerturbation(arms_rad=arms, waist_rad=waist, legs_rad=legs,
                                          layout_shift_m=self.layout_shift_m)
        commander = ExpertLatentConfig(perturbation=perturbation, codec_dir=self.codec_dir, plan_labels=self.plan_labels)
        return Scenario(task=task, seed=seed, commander=commander,
                        world=WorldConfig(keep_frames=True, plant=plant_config(task, self.time_step_s)))


def collect_episode(root: str, pos: int, task: str, seed: int, settings: DemoSettings) -> dict:
    """Run one demonstration and stage it under ``root`` at plan position ``pos``."""
    from rwam_drake import dataset
    from rwam_drake.episode import demonstration, run_episode
    set_threads(settings.threads)
    scenario = settings.scenario(task, seed)
    ep = run_episode(scenario, settings.duration_s, progress=False)
    record = {"pos": pos, "task": task, "seed": seed, "instruction": ep.world.task.instruction,
              "success": ep.result.success, "end_reason": ep.result.reason, "sim_s": ep.result.sim_s,
              "wall_s": round(ep.result.wall_s, 2), "layout_scale": 1.0, "scenario": scenario.to_yaml()}
    if settings.layout_shift_m > 0:  # where the body's plan thought the objects were (the labels don't use it)
        record["layout_shift_xy_m"] = list(scenario.commander.perturbation.layout_offset_m(seed))
    dataset.stage_episode(root, record, demonstration(ep))
    return record


def _parse_perturb(text: str) -> tuple[float, float, float]:
    try:
        vals = tuple(float(v) for v in text.split(","))
    except ValueError:
        vals = ()
    if len(vals) != 3 or min(vals) < 0:
        raise argparse.ArgumentTypeError(f"--perturb {text!r}: expected ARMS,WAIST,LEGS in rad (>= 0), e.g. 0.04,0.02,0.01")
    return vals


def run_shard(args, root: Path, plan) -> None:
    """Run this shard's episodes not yet staged."""
    from rwam_drake import dataset
    from rwam_drake.io import progress_bar
    shard_i, shard_n = args.shard
    done = dataset.staged_positions(root)
    todo = [e for e in plan if e[0] % shard_n == shard_i and e[0] not in done]
    print(f"[collect] {root}: {len(plan)} planned, {len(done)} already staged, {len(todo)} to run "
          f"(shard {shard_i}/{shard_n})", flush=True)
    step_s = time_step_s(args)
    bar = progress_bar(not args.no_progress, total=len(todo), unit="episode", desc="collect")

    def report(rec):
        bar.update(1)
        bar.write(f"[collect] {rec['task']} seed {rec['seed']}: success={rec['success']} reason={rec['end_reason']} "
                  f"sim_s={rec['sim_s']:.1f} wall_s={rec['wall_s']:.0f}")  # a line per episode, bar or not
        sys.stdout.flush()

    settings = DemoSettings(step_s, args.duration, args.threads, args.perturb, args.codec, args.layout_shift,
                            args.plan_labels)
    jobs = [(str(root), pos, task, seed, settings) for pos, task, seed in todo]
    run_jobs(collect_episode, jobs, args.workers, report)
    bar.close()


def main(argv=None) -> int:
    from rwam_drake import dataset
    from rwam_drake.tasks import TASKS
    p = argparse.ArgumentParser(prog="python -m rwam_drake.collect", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tasks", default="all", help=f"comma-separated tasks or 'all' ({', '.join(TASKS)})")
    p.add_argument("--episodes", type=positive_int, default=50, help="episodes per task (default 50)")
    p.add_argument("--seed-start", type=int, default=dataset.TRAIN_SEED_START,
                   help=f"first training seed (default {dataset.TRAIN_SEED_START}; evaluation uses 0-99)")
    p.add_argument("--out", required=True, help="dataset directory (created; an existing one is resumed)")
    add_workers_arg(p, "episodes")
    p.add_argument("--shard", type=shard_arg, default=(0, 1), metavar="I/N", help="take plan positions p with p %% N == I")
    p.add_argument("--duration", type=positive_seconds, default=None, help="cap each episode (smoke runs)")
    p.add_argument("--perturb", type=_parse_perturb, default=(0.0, 0.0, 0.0), metavar="ARMS,WAIST,LEGS",
                   help="recovery data: execute the plan plus smooth joint noise of these amplitudes (rad, std), "
                        "record the clean expert action (default: none)")
    p.add_argument("--layout-shift", type=float, default=0.0, metavar="M",
                   help="recovery data: the body follows the plan for objects shifted by up to M metres in x and y, "
                        "faded out into each grasp; labels stay the true plan's (default 0: none)")
    p.add_argument("--codec", default=None, metavar="DIR",
                   help="the motion-latent codec the expert acts through (default: weights/codec); the dataset "
                        "records its digest, and a policy trained on it runs with that codec")
    p.add_argument("--plan-labels", action="store_true",
                   help="record the plan's joint targets (action.plan_targets) as the joint_targets labels, "
                        "free of the codec's reconstruction error (perturbed collections always do)")
    p.add_argument("--keep-failed", action="store_true", help="keep unsuccessful episodes in the training data")
    p.add_argument("--no-progress", action="store_true")
    add_threads_arg(p)
    add_time_step_arg(p)
    args = p.parse_args(argv)
    tasks = list(parse_tasks(p, args.tasks))
    if not 0.0 <= args.layout_shift <= 0.05:
        p.error(f"--layout-shift {args.layout_shift}: expected metres in [0, 0.05] (the layouts vary by about 0.015)")
    if args.seed_start < dataset.TRAIN_SEED_START:
        p.error(f"--seed-start {args.seed_start}: training seeds must be >= {dataset.TRAIN_SEED_START} "
                f"(seeds below are evaluation seeds)")
    root = Path(args.out)
    from rwam_drake.io import check_writable
    try:
        check_writable(root / "collection.json", "--out")
    except ValueError as e:
        p.error(str(e))
    plan = plan_episodes(tasks, args.episodes, args.seed_start)
    from rwam_drake.codec import codec_weights_digest
    try:
        codec_sha256 = codec_weights_digest(args.codec)
    except FileNotFoundError as e:
        p.error(f"--codec: {e}")
    from rwam_drake.scenario import PHYSICS_VERSION, plant_config
    steps = {t: plant_config(t, time_step_s(args)).time_step for t in tasks}
    try:
        dataset.init_collection(root, plan, keep_failed=args.keep_failed, perturb_rad=args.perturb,
                                codec_sha256=codec_sha256, layout_shift_m=args.layout_shift,
                                plan_labels=args.plan_labels,
                                physics={"version": PHYSICS_VERSION, "time_step_s": steps})
    except ValueError as e:
        p.error(str(e))
    t0 = time.perf_counter()
    try:
        with dataset.writer_lock(root, args.shard):
            run_shard(args, root, plan)
    except dataset.CollectionBusy as e:  # another process collects this shard
        p.error(str(e))
    try:
        summary = dataset.publish(root)
    except OSError as e:  # e.g. a full disk: the episodes stay in staging/, and a rerun publishes them
        p.error(f"{e}; the collected episodes are kept in {root / 'staging'}: free the space and rerun the "
                "same command to publish them (meta/checksums.json, written last, refuses a half-published dataset)")
    print(f"[collect] {summary['episodes']} episodes / {summary['frames']} frames in the dataset, "
          f"{len(summary['failed'])} failed{' (kept)' if args.keep_failed else ' and left out'}, "
          f"{summary['missing']} not yet collected "
          f"({time.perf_counter() - t0:.0f} s)", flush=True)
    for f in summary["failed"]:
        print(f"[collect]   failed: {f['task']} seed {f['seed']} ({f['end_reason']})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
