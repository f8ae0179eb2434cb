"""Kinematic motions the frozen models are trained on, without a simulator: the scripted experts' body
joint targets (``expert_motion``, cached) and randomized smooth reachable motions (``random_motion``).
Shared by ``tools.train_codec`` and ``tools.train_vision``."""
from __future__ import annotations

import hashlib

import numpy as np

from rwam_drake import g1
from rwam_drake.io import atomic_save_npy, cache_root
from rwam_drake.planner import min_jerk

__all__ = ["expert_motion", "random_motion", "motions_digest"]

CACHE = cache_root() / "codec_data"


def expert_motion(task: str, seed: int, rate_hz: float = 50.0) -> np.ndarray:
    """(T, 29) body joint targets of the task's scripted expert, pelvis at the nominal pose (cached)."""
    from rwam_drake.planner import ExpertPlanner
    from rwam_drake.tasks import make_task
    t = make_task(task, seed)
    planner = ExpertPlanner(t.make_expert_plan(t.initial_object_poses()))
    pelvis = (g1.NOMINAL_PELVIS_XYZ, g1.NOMINAL_PELVIS_QUAT_WXYZ)
    knots = planner.solve_knots(*pelvis)
    key = hashlib.sha256(planner.digest().encode() + knots.tobytes() + np.float64(rate_hz).tobytes()).hexdigest()[:16]
    path = CACHE / f"{task}_{seed}_{key}.npy"
    if path.exists():
        return np.load(path)
    arr = np.array([planner.targets_at(float(tk), *pelvis, knots)[g1.BODY]
                    for tk in np.arange(0.0, planner.duration_s, 1.0 / rate_hz)])
    atomic_save_npy(path, arr)
    return arr


def motions_digest(motions: list[np.ndarray]) -> str:
    """SHA-256 of a list of motions (float64 bytes, in order)."""
    h = hashlib.sha256()
    for m in motions:
        h.update(np.ascontiguousarray(m, np.float64).tobytes())
    return h.hexdigest()


def random_motion(rng: np.random.Generator, lower, upper, default, seconds: float = 10.0, rate_hz: float = 50.0):
    """Minimum-jerk moves between random postures inside [lower, upper] (29 body joints)."""
    span = upper - lower
    width = np.full(g1.NUM_BODY, 0.6)
    width[g1.LEGS] = 0.12    # legs near the standing pose
    width[g1.WAIST] = 0.25   # waist
    T = int(seconds * rate_hz)
    out = np.zeros((T, g1.NUM_BODY))
    k = 0
    cur = default.copy()
    while k < T:
        dur = rng.uniform(0.3, 2.5)
        n = max(2, int(dur * rate_hz))
        amp = rng.uniform(0.2, 1.0)
        goal = default + amp * width * span * rng.uniform(-0.5, 0.5, g1.NUM_BODY)
        if rng.random() < 0.3:  # sometimes move only one arm
            side = g1.LEFT_ARM if rng.random() < 0.5 else g1.RIGHT_ARM
            g2 = cur.copy()
            g2[side] = goal[side]
            goal = g2
        if rng.random() < 0.1:
            goal = cur.copy()   # hold still
        goal = np.clip(goal, lower + 0.02, upper - 0.02)
        mj = min_jerk(np.linspace(0, 1, n + 1)[1:])
        seg = cur + mj[:, None] * (goal - cur)
        m = min(n, T - k)
        out[k:k + m] = seg[:m]
        k += m
        cur = goal
    return out
