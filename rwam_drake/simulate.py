"""Run one episode: ``python -m rwam_drake.simulate --task plate_stack [--policy expert] [--seed S]
[--duration SECONDS] [--video out.mp4] [--meshcat] [--json out.json]``.

Without ``--policy`` it runs the shipped trained Rolling-WAM (``weights/policy``) when there is one, and
says so; until one is shipped it runs the scripted expert (and says that). ``--policy expert`` always runs
the scripted expert.

Learned policies: ``--policy {rolling,joint,fast} --checkpoint DIR [--latency {none,measured,MS}]``;
without a checkpoint the shipped policy runs when it was trained for that method, and otherwise a learned
policy runs only with ``--untrained`` (a seeded random initialisation, and the output says so).
``--json`` then adds ``actions_sha256`` (the executed 78-d action log), ``final_state_sha256`` and the
replanning latencies.

``--scenario run.yaml`` runs a scenario file, the flags given beside it overriding its fields
(``--save-scenario`` writes one).

Shows simulated time advancing (on a terminal) and ends with one line: task, seed, success, reason, simulated
seconds, wall seconds. Bad arguments exit with status 2 and list the valid choices."""
from __future__ import annotations

import argparse
import os
import sys

import rwam_drake  # noqa: F401  (sets LCM_DEFAULT_URL before pydrake loads)
from rwam_drake.cli import (add_frozen_parts_args, add_latency_arg, seed_int, add_threads_arg, add_window_args, add_time_step_arg, positive_seconds, set_threads,
                            shipped_checkpoint, time_step_s)
from rwam_drake.io import checkpoint_method, shipped_policy
from rwam_drake.scenario import LEARNED_POLICIES, POLICIES, PolicyConfig, Scenario, WorldConfig, commander_for, plant_config


def _writable(path: str) -> str:
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        raise argparse.ArgumentTypeError(f"folder {parent!r} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):  # say so now, not after the whole episode
        raise argparse.ArgumentTypeError(f"folder {parent!r} is not writable")
    return path


def make_parser() -> argparse.ArgumentParser:
    from rwam_drake.tasks import TASKS
    p = argparse.ArgumentParser(prog="python -m rwam_drake.simulate", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", choices=sorted(TASKS), help="which task scene (required unless --scenario)")
    p.add_argument("--scenario", default=None, help="a scenario YAML file (rwam_drake.scenario.Scenario); the "
                   "flags given beside it override its fields (--task, --seed, --policy, --checkpoint, --latency, ...)")
    p.add_argument("--save-scenario", type=_writable, default=None, help="write this run's scenario as YAML")
    p.add_argument("--policy", default=None, choices=POLICIES,
                   help="who drives the robot (default: the shipped trained policy in weights/policy, else expert)")
    p.add_argument("--seed", type=seed_int, default=0, help="scene randomization seed (default 0)")
    p.add_argument("--duration", type=positive_seconds, default=None, help="stop after this many simulated seconds "
                   "(default: the task's time limit)")
    p.add_argument("--video", type=_writable, default=None, help="write the head-camera frames (10 Hz) as mp4")
    p.add_argument("--meshcat", action="store_true", help="serve a Meshcat view on 127.0.0.1")
    p.add_argument("--json", type=_writable, default=None, help="write the result (and real-time factor) as JSON")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (it shows only on a terminal anyway)")
    p.add_argument("--checkpoint", default=None, help="policy checkpoint directory (model.safetensors + config.json)")
    p.add_argument("--untrained", action="store_true", help="allow a learned policy without --checkpoint: "
                   "a randomly initialised (seeded) denoiser")
    add_latency_arg(p)
    add_window_args(p)
    p.add_argument("--instruction", default=None, help="instruction for a learned policy (default: the task's)")
    add_frozen_parts_args(p)  # --codec also drives expert_latent and replay
    add_threads_arg(p)
    add_time_step_arg(p)
    return p


def given_flags(argv) -> set[str]:
    """The flags on the command line (whatever their value: ``--seed 0`` counts): what overrides a
    ``--scenario`` file's fields."""
    p = make_parser()
    for action in p._actions:
        action.default = argparse.SUPPRESS
    return set(vars(p.parse_args(argv)))


def default_policy(checkpoint):
    """(policy, checkpoint) when --policy is not given: the shipped Rolling-WAM, else the scripted expert."""
    if checkpoint is not None:  # the method the checkpoint was trained for (a missing config fails at load)
        return checkpoint_method(checkpoint) or "rolling", checkpoint
    shipped = shipped_policy()
    if shipped is not None:
        print(f"NOTE: running the shipped trained {shipped[0]} policy ({shipped[1]}); --policy expert runs the scripted "
              f"expert", file=sys.stderr)
        return shipped
    print("NOTE: no trained policy is shipped in weights/policy yet: running the scripted expert", file=sys.stderr)
    return "expert", None


# a learned policy's flags -> the PolicyConfig fields they set
POLICY_FLAGS = {"checkpoint": "checkpoint", "untrained": "untrained", "latency": "latency_ms",
                "asynchronous": "asynchronous", "align_async": "align_async", "instruction": "instruction",
                "window": "window", "num_steps": "num_steps", "vision": "vision_dir"}


def scenario_file(parser: argparse.ArgumentParser, args, given: set) -> Scenario:
    """``--scenario FILE``, with every flag in ``given`` (those on the command line) overriding its field."""
    try:
        scenario = Scenario.load(args.scenario)
    except (FileNotFoundError, ValueError) as e:
        parser.error(str(e))
    if "task" in given:
        scenario.task = args.task
    if "seed" in given:
        scenario.seed = args.seed
    if "policy" in given and args.policy != scenario.name:
        if scenario.learned and args.policy in LEARNED_POLICIES:  # another method, the same settings
            scenario.commander.method = args.policy
        else:
            scenario.commander = commander_for(args.policy)
    policy_flags = [f for f in POLICY_FLAGS if f in given]
    if policy_flags and not scenario.learned:
        parser.error(f"{', '.join('--' + f.replace('_', '-') for f in policy_flags)}: these set a learned policy's "
                     f"fields; the scenario's commander is {scenario.name!r}")
    for f in policy_flags:
        setattr(scenario.commander, POLICY_FLAGS[f], getattr(args, f))
    c = scenario.commander
    if "codec" in given:
        if not hasattr(c, "codec_dir"):
            parser.error(f"--codec: the scenario's commander {scenario.name!r} uses no codec")
        c.codec_dir = args.codec
    if scenario.learned and c.checkpoint is None and not c.untrained:
        c.checkpoint = shipped_checkpoint(parser, c.method, "give --checkpoint PATH, or --untrained")
    if "meshcat" in given:
        scenario.world.meshcat = args.meshcat
    if "time_step_ms" in given:
        scenario.world.plant = scenario.plant()  # the file's plant, or the task's: only the step changes
        scenario.world.plant.time_step = args.time_step_ms / 1000
    if args.video is not None:
        if not scenario.world.camera:
            parser.error(f"--video: the scenario {args.scenario} has world.camera false, so there are no frames to write")
        scenario.world.keep_frames = True
    try:
        return scenario.validate()
    except ValueError as e:
        parser.error(f"--scenario {args.scenario}: {e}")


def scenario_from_args(parser: argparse.ArgumentParser, args, given: set = frozenset()) -> Scenario:
    if args.scenario is not None:
        return scenario_file(parser, args, given)
    if args.task is None:
        parser.error("--task is required (or --scenario FILE)")
    if args.policy is None:
        try:
            args.policy, args.checkpoint = default_policy(args.checkpoint)
        except ValueError as e:  # an unreadable config.json
            parser.error(f"--checkpoint: {e}")
    learned = args.policy in LEARNED_POLICIES
    if learned and args.checkpoint is None and not args.untrained:
        args.checkpoint = shipped_checkpoint(parser, args.policy, "pass --checkpoint PATH, or --untrained to run a "
                                                                  "randomly initialised policy")
    if args.asynchronous and args.latency is None:
        parser.error("--async needs --latency (measured or milliseconds)")
    if not learned and (args.checkpoint or args.untrained or args.latency is not None
                        or args.window is not None or args.num_steps is not None):
        parser.error("--checkpoint/--untrained/--latency/--window/--num-steps apply to learned policies "
                     "(rolling, joint, fast) only")
    if args.untrained and args.checkpoint is not None:
        parser.error("--untrained and --checkpoint exclude each other")
    if args.checkpoint is not None and not os.path.isdir(args.checkpoint):
        parser.error(f"--checkpoint {args.checkpoint!r}: no such directory")
    if args.vision is not None and not learned:
        parser.error("--vision applies to learned policies (rolling, joint, fast) only")
    if args.codec is not None and args.policy == "expert":
        parser.error("--codec: the scripted expert uses no codec (expert_latent, replay and the learned policies do)")
    commander = commander_for(args.policy) if args.codec is None else commander_for(args.policy, codec_dir=args.codec)
    if learned:
        commander = PolicyConfig(method=args.policy, checkpoint=args.checkpoint,
                                 untrained=args.untrained, latency_ms=args.latency,
                                 asynchronous=args.asynchronous, align_async=args.align_async,
                                 instruction=args.instruction, window=args.window, num_steps=args.num_steps,
                                 codec_dir=args.codec, vision_dir=args.vision)
    # no --time-step-ms: the plant is left to the task (None), so a saved scenario keeps following its task
    plant = None if args.time_step_ms is None else plant_config(args.task, time_step_s(args))
    world = WorldConfig(keep_frames=args.video is not None, meshcat=args.meshcat, plant=plant)
    return Scenario(task=args.task, seed=args.seed, commander=commander, world=world)


def duration_note(scenario: Scenario, duration_s) -> str | None:
    """A word when ``--duration`` asks past the task's own time limit (the episode ends there)."""
    from rwam_drake.tasks import make_task
    limit = make_task(scenario.task, scenario.seed).time_limit_s
    if duration_s is not None and duration_s > limit:
        return f"NOTE: --duration {duration_s:g} s is past {scenario.task}'s time limit: the episode ends by {limit:g} s"
    return None


def main(argv=None) -> int:
    parser = make_parser()
    args = parser.parse_args(argv)
    given = given_flags(argv)
    scenario = scenario_from_args(parser, args, given)
    set_threads(args.threads)
    if args.save_scenario:
        scenario.save(args.save_scenario)
    from rwam_drake.episode import run_episode
    from rwam_drake.io import atomic_write_json
    from rwam_drake.systems.camera import write_mp4

    if scenario.learned and scenario.commander.untrained:
        print(f"NOTE: --untrained: the {scenario.name} policy is a randomly initialised denoiser "
              f"(seed {scenario.seed}); its actions are not a trained behaviour", file=sys.stderr)
    note = duration_note(scenario, args.duration)
    if note:
        print(note, file=sys.stderr)
    try:
        ep = run_episode(scenario, args.duration, progress=not args.no_progress)
    except (FileNotFoundError, ValueError) as e:  # bad checkpoint / instruction: a clear message, status 2
        print(f"error: {e}", file=sys.stderr)
        return 2
    result, world = ep.result, ep.world
    if world.meshcat is not None:
        print(f"meshcat: {world.meshcat.web_url()}", file=sys.stderr)
    if args.video:
        write_mp4(args.video, world.recorder.frames(ep.context))
    if args.json:
        payload = result.to_json()
        payload["time_step_ms"] = 1000 * scenario.time_step_s
        payload["scenario"] = scenario.resolved().to_yaml()  # the plant it ran, written out
        payload.update(ep.digests)
        atomic_write_json(args.json, payload)
    line = result.line()
    if scenario.learned:
        d = ep.digests
        lat = d["replan_compute_ms"]
        line += (f" policy={scenario.name}{' (UNTRAINED)' if d['untrained'] else ''} replans={len(lat)}"
                 f" median_replan_ms={sorted(lat)[len(lat) // 2] if lat else float('nan'):.1f}")
    print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
