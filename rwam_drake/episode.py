"""Run one episode of a task in its diagram, judged every 0.1 s, ending with a reason."""
from __future__ import annotations

import hashlib
import time
from dataclasses import asdict, dataclass

import numpy as np
from pydrake.systems.analysis import Simulator

from rwam_drake.world import PolicyConfig, World, WorldConfig, build_world, initialize

MONITOR_PERIOD_S = 0.1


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

    def line(self) -> str:
        return (f"task={self.task} seed={self.seed} success={self.success} reason={self.reason} "
                f"sim_s={self.sim_s:.1f} wall_s={self.wall_s:.1f}")

    def to_json(self) -> dict:
        d = asdict(self)
        d["final_object_poses"] = {k: np.asarray(v).tolist() for k, v in self.final_object_poses.items()}
        return d


def digests(world: World, root_context) -> dict:
    """Digests of an episode: ``final_state_sha256`` (the plant's full [q; v], float64 bytes) and, for a
    learned policy, ``actions_sha256`` (the executed 78-d action log, float64, one row per 0.1 s),
    the number of logged actions and the replanning records (compute and applied latency)."""
    pc = world.plant.GetMyContextFromRoot(root_context)
    out = {"final_state_sha256": hashlib.sha256(world.plant.GetPositionsAndVelocities(pc).tobytes()).hexdigest()}
    if world.action_logger is not None:
        data = np.ascontiguousarray(world.action_logger.FindLog(root_context).data().T, dtype=np.float64)
        out["actions_sha256"] = hashlib.sha256(data.tobytes()).hexdigest()
        out["actions_logged"] = int(data.shape[0])
        recs = world.policy.replans if world.policy is not None else []
        out["replans"] = [{"t": r.t, "cycle": r.cycle, "mode": r.mode, "compute_ms": round(r.compute_ms, 3),
                           "latency_ms": round(r.latency_ms, 3)} for r in recs]
        out["replan_compute_ms"] = [round(r.compute_ms, 3) for r in recs]
        if world.policy is None:
            return out
        out["untrained"] = bool(world.extras.get("policy_info", {}).get("untrained", False))
    return out


def run_episode(task: str, seed: int, policy: str = "expert", duration_s: float | None = None,
                config: WorldConfig | None = None, progress: bool = True, world: World | None = None,
                policy_config: PolicyConfig | None = None):
    """Returns (EpisodeResult, World). ``duration_s`` caps the episode below the task's time limit
    (the episode then ends with ``timeout`` unless the task already succeeded). ``policy_config``
    configures a learned policy (see ``rwam_drake.world.PolicyConfig``). ``world.extras["digests"]``
    holds ``digests(world, context)`` afterwards."""
    world = world or build_world(task, seed, config, policy, policy_config=policy_config)
    context = world.diagram.CreateDefaultContext()
    initialize(world, context)
    simulator = Simulator(world.diagram, context)
    simulator.Initialize()
    limit = world.task.time_limit_s if duration_s is None else min(duration_s, world.task.time_limit_s)
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=round(limit, 1), unit="sim s", desc=f"{world.task.name} seed {seed}", leave=False,
                   bar_format="{desc}: {n:.1f}/{total:.1f} sim s [{elapsed}<{remaining}]")
    success_since, reason, success = None, None, False
    t, wall0 = 0.0, time.perf_counter()
    steps = int(round(limit / MONITOR_PERIOD_S))
    for k in range(1, steps + 1):
        t = k * MONITOR_PERIOD_S
        try:
            simulator.AdvanceTo(t)
        except Exception as e:  # the solver failed (e.g. SAP did not converge)
            reason, success = "sim_error", False
            world.extras["sim_error"] = repr(e)
            break
        if bar is not None:
            bar.update(MONITOR_PERIOD_S)
        poses = world.object_poses(context)
        verdict = world.task.judge(t, world.robot_summary(context), poses, success_since)
        success_since = (success_since if success_since is not None else t) if verdict.success else None
        if verdict.done:
            reason, success = verdict.reason, verdict.success
            break
    if reason is None:  # a --duration shorter than the task's time limit ran out
        success = world.task.is_success(world.object_poses(context))
        reason = "success" if success else "timeout"
    wall = time.perf_counter() - wall0
    if bar is not None:
        bar.close()
    result = EpisodeResult(world.task.name, int(seed), policy, bool(success), reason, float(context.get_time()),
                           wall, float(context.get_time()) / max(wall, 1e-9), world.object_poses(context))
    world.extras["context"] = context
    world.extras["digests"] = digests(world, context)
    return result, world
