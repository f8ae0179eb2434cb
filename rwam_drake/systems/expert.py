"""Scripted experts: task-space plans executed through the whole-body IK at the 10 Hz decision rate.

A plan is a list of ``Waypoint``s (palm poses to reach after ``duration_s``). ``ScriptedExpert``
interpolates palm poses between waypoints with a minimum-jerk profile, solves the whole-body IK from
the measured pelvis pose every 0.1 s, and outputs 29 body + 14 hand joint targets for the
whole-body layer: the same inputs a learned policy drives (through the decoder)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import LeafSystem

from rwam_drake import robots
from rwam_drake.robots import NUM_BODY, NUM_JOINTS
from rwam_drake.systems.whole_body import PALMS, WholeBodyIK

PALM_CENTER_X = 0.045     # palm centre along the palm link's x axis [m]
PALM_HALF_THICKNESS = 0.02
# Palms facing each other (the G1's natural wrist orientation), fingers forward tipped 0.1 rad up.
_c, _s = np.cos(0.1), np.sin(0.1)
R_SQUEEZE = np.array([[_c, 0.0, -_s], [0.0, 1.0, 0.0], [_s, 0.0, _c]])
SQUEEZE_FREE_AXIS = np.array([0.0, 1.0, 0.0])  # a squeeze fixes the palm normal; pitch about it is soft


@dataclass
class Waypoint:
    duration_s: float
    palms: dict[str, np.ndarray] | None  # {palm frame: 4x4 world pose}; None = the standing pose
    hands: np.ndarray | None = None      # 14 hand joint targets; None = open
    joint_space: bool = False            # reach it by joint interpolation (large reorientations)


def paddle_hands() -> np.ndarray:
    """14 hand targets that make each Dex3 hand a flat paddle: index and middle fingers straight (in
    the palm plane), thumb folded along the palm (it then stands ~2.7 cm off the palm face at
    mid-height instead of ~9 cm)."""
    right = np.array([0.0, -1.047, -0.436, 0.0, 0.0, 0.0, 0.0])
    left = np.array([0.0, 1.047, 0.436, 0.0, 0.0, 0.0, 0.0])  # the left hand's thumb joints are mirrored
    return np.r_[left, right]


def grip_hands() -> np.ndarray:
    """14 hand targets: index and middle fingers straight (pushed against their joint limits by a
    squeeze, so they act rigid), thumb swung to the upper half of the palm and curled back, so the palm's
    front, the finger roots and the thumb root form the gripping face (for objects as tall as the palm;
    ``paddle_hands`` suits thin ones, whose top edge the folded thumb hooks over)."""
    left = np.array([-1.047, 1.047, 1.745, 0.0, 0.0, 0.0, 0.0])
    right = np.array([-1.047, -1.047, -1.745, 0.0, 0.0, 0.0, 0.0])
    return np.r_[left, right]


def squeeze_palms(center, half_width: float, above_m: float = 0.042) -> dict[str, np.ndarray]:
    """Palm-link poses for a two-hand squeeze: palm faces at center_y +- half_width, facing each other,
    palm centres at the object's x and ``above_m`` above its centre. With the thumbs folded along the
    palms (``paddle_hands``) each thumb then lies just over the object's top edge like a hook, and the
    palms reach barely below the object, so it can be set down on another one."""
    c = np.asarray(center, float)
    out = {}
    for frame, side in zip(PALMS, (+1.0, -1.0)):
        T = np.eye(4)
        T[:3, :3] = R_SQUEEZE
        T[:3, 3] = c + R_SQUEEZE @ [-PALM_CENTER_X, 0.0, 0.0] + [0.0, side * (half_width + PALM_HALF_THICKNESS), above_m]
        out[frame] = T
    return out


def min_jerk(s: float) -> float:
    s = min(max(s, 0.0), 1.0)
    return s**3 * (10 - 15 * s + 6 * s * s)


class ScriptedExpert(LeafSystem):
    """Plays a task's plan. Input: ``robot_state`` (G1 instance state). Outputs:
    ``body_targets_rad`` (29), ``hand_targets_rad`` (14). Discrete state: the last joint targets."""

    IK_ARGS = dict(free_axis=SQUEEZE_FREE_AXIS, free_axis_weight=0.4)

    def __init__(self, plant, instance, plan: list[Waypoint], period_s: float = 0.1):
        super().__init__()
        self.layout = robots.G1StateLayout.from_plant(plant, instance)
        self.pin = robots.G1Pinocchio()
        self.ik = WholeBodyIK(self.pin)
        self.plan = plan
        self.q_home = robots.default_joint_positions()
        self.t_knots = np.cumsum([0.0] + [w.duration_s for w in plan])
        self.duration_s = float(self.t_knots[-1])
        self.DeclareVectorInputPort("robot_state", self.layout.nq + self.layout.nv)
        self._targets = self.DeclareDiscreteState(self.q_home.copy())
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareVectorOutputPort("body_targets_rad", NUM_BODY,
                                     lambda c, o: o.SetFromVector(c.get_discrete_state(self._targets).value()[:NUM_BODY]))
        self.DeclareVectorOutputPort("hand_targets_rad", NUM_JOINTS - NUM_BODY,
                                     lambda c, o: o.SetFromVector(c.get_discrete_state(self._targets).value()[NUM_BODY:]))
        self.knots = None  # joint configuration per waypoint, solved on first use
        self.knot_errors: list[float] = []
        self.last_ik_error = 0.0

    def _solve_knots(self, xyz, quat) -> list[np.ndarray]:
        """Joint configuration at every waypoint, from the nominal pelvis pose. Each IK is warm-started
        from the previous knot (one continuous branch); where that stalls, seeded restarts near it are
        tried and the closest accurate one kept. Deterministic: the restarts use a fixed seed."""
        rng = np.random.default_rng(0)
        knots, q = [], self.q_home.copy()
        for wp in self.plan:
            if wp.palms is None:
                q = self.q_home.copy()
            else:
                seed = q.copy()
                if wp.hands is not None:
                    seed[NUM_BODY:] = wp.hands
                best, err = self.ik.solve(xyz, quat, seed, wp.palms, iters=300, **self.IK_ARGS)
                for _ in range(12 if err > 2e-3 else 0):
                    trial = seed.copy()
                    trial[self.ik.free] += rng.uniform(-0.4, 0.4, len(self.ik.free))
                    cand, e = self.ik.solve(xyz, quat, trial, wp.palms, iters=300, **self.IK_ARGS)
                    if e < err - 1e-4 or (e < 2e-3 and err < 2e-3 and np.linalg.norm(cand - seed) < np.linalg.norm(best - seed)):
                        best, err = cand, e
                q = best
                self.knot_errors.append(err)
            knots.append(q.copy())
        return knots

    def targets_at(self, t: float, xyz, quat, seed: np.ndarray) -> np.ndarray:
        """Joint targets for time t since the start of the plan (also usable without a simulator).

        Joint-space interpolation between the waypoint knots (smooth and repeatable); on task-space
        segments a few IK iterations from there pull the palms onto the straight-line path from the
        measured pelvis pose."""
        if self.knots is None:
            self.knots = self._solve_knots(xyz, quat)
        k = int(np.searchsorted(self.t_knots, t, side="right")) - 1
        if k >= len(self.plan):
            return self.q_home.copy()
        wp = self.plan[k]
        prev = self.plan[k - 1] if k > 0 else Waypoint(0.0, None)
        q_prev = self.knots[k - 1] if k > 0 else self.q_home
        s = min_jerk((t - self.t_knots[k]) / max(wp.duration_s, 1e-9))
        hands_a = prev.hands if prev.hands is not None else self.q_home[NUM_BODY:]
        hands_b = wp.hands if wp.hands is not None else self.q_home[NUM_BODY:]
        self.last_ik_error = 0.0
        q = (1 - s) * q_prev + s * self.knots[k]
        if not (wp.palms is None or prev.palms is None or wp.joint_space):
            goal = {}
            for f in PALMS:
                A, B = prev.palms[f], wp.palms[f]
                T = np.eye(4)
                T[:3, 3] = (1 - s) * A[:3, 3] + s * B[:3, 3]
                T[:3, :3] = _blend_rotation(A[:3, :3], B[:3, :3], s)
                goal[f] = T
            refined, err = self.ik.solve(xyz, quat, q, goal, iters=8, **self.IK_ARGS)
            if np.max(np.abs(refined - q)) < 0.2:  # stay on the knots' branch
                q, self.last_ik_error = refined, err
        q[NUM_BODY:] = (1 - s) * hands_a + s * hands_b
        return q

    def _update(self, context, discrete_state):
        xyz, quat, _, _, _ = self.layout.split(self.get_input_port(0).Eval(context))
        seed = context.get_discrete_state(self._targets).value()
        q = self.targets_at(context.get_time(), xyz, quat, seed)
        discrete_state.get_mutable_vector(self._targets).set_value(q)


def _blend_rotation(Ra: np.ndarray, Rb: np.ndarray, s: float) -> np.ndarray:
    """Geodesic interpolation Ra -> Rb."""
    import pinocchio as pin
    return Ra @ pin.exp3(s * pin.log3(Ra.T @ Rb))
