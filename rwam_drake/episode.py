"""Run one episode of a task in its diagram, judged every 0.1 s, ending with a reason."""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass

import numpy as np
from pydrake.systems.analysis import Simulator

from rwam_drake.world import World, WorldConfig, build_world, initialize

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


def run_episode(task: str, seed: int, policy: str = "expert", duration_s: float | None = None,
                config: WorldConfig | None = None, progress: bool = True, world: World | None = None):
    """Returns (EpisodeResult, World). ``duration_s`` caps the episode below the task's time limit
    (the episode then ends with ``timeout`` unless the task already succeeded)."""
    world = world or build_world(task, seed, config, policy)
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
    return result, world
