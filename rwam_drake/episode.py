"""Run one judged episode of a scenario: its diagram simulated, judged every 0.1 s, ending with a reason."""
from __future__ import annotations

import hashlib
import time
from dataclasses import asdict, dataclass

import numpy as np
from pydrake.systems.analysis import Simulator

from rwam_drake import g1
from rwam_drake.io import progress_bar
from rwam_drake.scenario import Scenario
from rwam_drake.world import World, build_world, initialize

MONITOR_PERIOD_S = g1.CONTROL_PERIOD_S


@dataclass
class EpisodeResult:
    task: str
    seed: int
    policy: str
    success: bool
    reason: str
    sim_s: float
    wall_s: float
    realtime_factor: float
    final_object_poses: dict
    sim_error: str | None = None  # the solver's message when reason == "sim_error"

    def line(self) -> str:
        return (f"task={self.task} seed={self.seed} success={self.success} reason={self.reason} "
                f"sim_s={self.sim_s:.1f} wall_s={self.wall_s:.1f}")

    def to_json(self) -> dict:
        d = asdict(self)
        d["final_object_poses"] = {k: np.asarray(v).tolist() for k, v in self.final_object_poses.items()}
        return d


@dataclass
class Episode:
    result: EpisodeResult
    world: World
    context: object  # the diagram's root Context at the end
    digests: dict    # see ``digests``


def action_log(world: World, root_context) -> np.ndarray:
    """The executed 78-d actions, (samples, 78) float64, one row per 0.1 s (the first is before any action)."""
    return np.ascontiguousarray(world.action_logger.FindLog(root_context).data().T, dtype=np.float64)


def digests(world: World, root_context) -> dict:
    """Digests of an episode: ``final_state_sha256`` (the plant's full [q; v], float64 bytes) and, for a
    commander that emits 78-d actions, ``actions_sha256`` (the executed action log) and the number of
    logged actions; for a learned policy also its sampler cycles (compute and applied latency)."""
    pc = world.plant.GetMyContextFromRoot(root_context)
    out = {"final_state_sha256": hashlib.sha256(world.plant.GetPositionsAndVelocities(pc).tobytes()).hexdigest()}
    if world.action_logger is not None:
        data = action_log(world, root_context)
        out["actions_sha256"] = hashlib.sha256(data.tobytes()).hexdigest()
        out["actions_logged"] = int(data.shape[0])
    if world.policy is not None:
        from rwam_drake.systems.policy import replan_records
        recs = replan_records(world.policy.runtime, world.replan_logger.FindLog(root_context).data(),
                              world.policy.get_policy_state(world.policy.GetMyContextFromRoot(root_context)))
        out["replans"] = [{"t": r.t, "cycle": r.cycle, "mode": r.mode, "compute_ms": round(r.compute_ms, 3),
                           "latency_ms": round(r.latency_ms, 3)} for r in recs]
        out["replan_compute_ms"] = [round(r.compute_ms, 3) for r in recs]
        out["untrained"] = bool((world.policy_info or {}).get("untrained", False))
    return out


def run_episode(scenario: Scenario, duration_s: float | None = None, progress: bool = True,
                world: World | None = None, on_tick=None) -> Episode:
    """Simulate ``scenario`` (or an already built ``world`` of it) from a fresh Context.
    ``duration_s`` caps the episode below the task's time limit (the episode then ends with ``timeout``
    unless the task already succeeded). ``on_tick(world, context)`` is called after every monitor period
    (0.1 s), e.g. to read a port the loggers do not keep. The progress bar shows itself only on a terminal."""
    world = world or build_world(scenario)
    context = world.diagram.CreateDefaultContext()
    initialize(world, context)
    simulator = Simulator(world.diagram, context)
    simulator.Initialize()
    limit = world.task.time_limit_s if duration_s is None else min(duration_s, world.task.time_limit_s)
    bar = progress_bar(progress, total=round(limit, 1), unit="sim s", leave=False,
                       desc=f"{world.task.name} seed {scenario.seed}",
                       bar_format="{desc}: {n:.1f}/{total:.1f} sim s [{elapsed}<{remaining}]")
    success_since, reason, success, sim_error = None, None, False, None
    wall0 = time.perf_counter()
    for k in range(1, int(round(limit / MONITOR_PERIOD_S)) + 1):
        t = k * MONITOR_PERIOD_S
        try:
            simulator.AdvanceTo(t)
        except Exception as e:  # the solver failed (e.g. SAP did not converge)
            reason, success, sim_error = "sim_error", False, repr(e)
            break
        bar.update(MONITOR_PERIOD_S)
        if on_tick is not None:
            on_tick(world, context)
        verdict = world.task.judge(t, world.robot_summary(context), world.object_poses(context), success_since)
        success_since = (success_since if success_since is not None else t) if verdict.success else None
        if verdict.done:
            reason, success = verdict.reason, verdict.success
            break
    if reason is None:  # a --duration shorter than the task's time limit ran out
        success = world.task.is_success(world.object_poses(context))
        reason = "success" if success else "timeout"
    wall = time.perf_counter() - wall0
    bar.close()
    sim_s = float(context.get_time())
    result = EpisodeResult(world.task.name, int(scenario.seed), scenario.name, bool(success), reason, sim_s,
                           wall, sim_s / max(wall, 1e-9), world.object_poses(context), sim_error)
    return Episode(result, world, context, digests(world, context))


@dataclass
class Demonstration:
    """What an episode looked like at each 10 Hz decision k (time k * 0.1 s): the head-camera frame the
    commander saw, the robot's 43 joint positions then, and the 78-d action it emitted."""
    frames: np.ndarray   # (N, 224, 320, 3) uint8 RGB
    states: np.ndarray   # (N, 43) float32
    actions: np.ndarray  # (N, 78) float32
    times_s: np.ndarray  # (N,)
    object_names: list[str]       # the task's free objects
    object_positions: np.ndarray  # (N, objects, 3) float32 world positions [m] (privileged: for probes, not policies)
    on_plan_actions: np.ndarray | None = None  # (N, 78) perturbed expert: the actions had it followed the plan
    commands: np.ndarray | None = None  # (N, 29) the decoder's body command [rad] each decision saw
    plan_targets: np.ndarray | None = None  # (N, 43) perturbed expert: the true plan's joint targets (labels)


def demonstration(ep: Episode) -> Demonstration:
    """The per-decision record of an episode run with kept frames and a commander that emits actions."""
    world, ctx = ep.world, ep.context
    if world.recorder is None or not world.recorder.keep:
        raise ValueError("demonstration: the episode kept no camera frames (WorldConfig.keep_frames must be true)")
    if world.action_logger is None:
        raise ValueError(f"demonstration: commander {world.scenario.name!r} emits no 78-d actions "
                         "(use expert_latent or a learned policy)")
    frames = np.stack(world.recorder.frames(ctx))
    n = len(frames)
    states = world.state_logger.FindLog(ctx).data().T  # row k: the state at time k * 0.1 s
    # row k + 1: the action emitted at time k * 0.1 s; the expert's clean label where it has one
    # (equal to the executed action unless the scenario perturbs the motion)
    labels = world.label_logger if world.label_logger is not None else world.action_logger
    actions = np.ascontiguousarray(labels.FindLog(ctx).data().T, dtype=np.float64)
    if len(states) < n or len(actions) < n + 1:
        raise ValueError(f"demonstration: {n} frames but {len(states)} states and {len(actions)} action rows")
    _, _, q, _, _ = world.layer.layout.split(states[:n].T)
    times = np.asarray(world.recorder.times(ctx))
    plant, scratch = world.plant, world.plant.CreateDefaultContext()
    names, positions = None, []
    for x in world.plant_state_logger.FindLog(ctx).data().T[:n]:
        plant.SetPositionsAndVelocities(scratch, x)
        poses = world.task.object_poses(plant, scratch)
        names = names or sorted(poses)
        positions.append([poses[k][:3, 3] for k in names])
    on_plan = plan_targets = None
    if world.on_plan_logger is not None:
        on_plan = world.on_plan_logger.FindLog(ctx).data().T[1:n + 1].astype(np.float32)
    if world.plan_target_logger is not None:
        plan_targets = world.plan_target_logger.FindLog(ctx).data().T[1:n + 1].astype(np.float32)
    commands = None
    if world.target_logger is not None:
        # the 50 Hz log's row at time k * 0.1 s holds the command before that instant's update: the one
        # the decision at k saw (the expert reads it on its ``current_command_rad`` port)
        stride = int(round(g1.CONTROL_PERIOD_S / world.decoder.period_s))
        log = world.target_logger.FindLog(ctx).data().T[::stride]
        if len(log) < n:
            raise ValueError(f"demonstration: {n} frames but {len(log)} logged body commands")
        commands = log[:n].astype(np.float32)
    return Demonstration(frames, np.ascontiguousarray(q.T, np.float32), actions[1:n + 1].astype(np.float32), times,
                         names, np.asarray(positions, np.float32), on_plan, commands, plan_targets)


def judged_episode(task: str, seed: int, policy: str, time_step_s: float | None, duration_s, offset_m, progress: bool,
                   threads: int, layout_scale: float = 1.0, grip_slack_m: float = 0.0, grip_yaw_rad: float = 0.0):
    """One judged episode of a scripted expert (``expert`` or ``expert_latent``) -> (its result line, its JSON
    row): the job that ``tools.expert_eval`` and ``experiments.grasp_tolerance`` run in workers."""
    from rwam_drake.scenario import WorldConfig, commander_for, plant_config
    from rwam_drake.wam import set_torch_threads
    set_torch_threads(threads)
    commander = commander_for(policy, plan_offset_m=list(offset_m), grip_slack_m=grip_slack_m, grip_yaw_rad=grip_yaw_rad)
    scenario = Scenario(task=task, seed=seed, commander=commander, layout_scale=layout_scale,
                        world=WorldConfig(keep_frames=False, plant=plant_config(task, time_step_s)))
    result = run_episode(scenario, duration_s, progress=progress).result
    return f"{result.line()} rtf={result.realtime_factor:.2f}", result.to_json()
