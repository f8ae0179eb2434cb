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
R_BACK_SQUEEZE = np.diag([1.0, -1.0, -1.0])  # fingers forward, palm faces outward, back faces inward
SQUEEZE_FREE_AXIS = np.array([0.0, 1.0, 0.0])  # a squeeze fixes the palm normal; pitch about it is free


@dataclass
class Waypoint:
    duration_s: float
    palms: dict[str, np.ndarray] | None  # {palm frame: 4x4 world pose}; None = the standing pose
    hands: np.ndarray | None = None      # 14 hand joint targets; None = open
    joint_space: bool = False            # reach it by joint interpolation (large reorientations)


def curled_fingers() -> np.ndarray:
    """14 hand targets: index and middle fingers curled into the palm, thumb straight. With the palms
    turned outward for a back-of-hand squeeze this keeps the fingers off the table and the object."""
    one = np.array([0.0, 0.0, 0.0, 1.4, 1.2, 1.4, 1.2])  # thumb 0-2, middle 0-1, index 0-1 (right hand)
    return np.r_[-one, one]  # the left hand's finger joints are mirrored (negative flexion)


def back_squeeze_palms(center, half_width: float) -> dict[str, np.ndarray]:
    """Palm-link poses that put the backs of both palms at center_y +- half_width, palm centres at
    the object's x and z."""
    c = np.asarray(center, float)
    out = {}
    for frame, side in zip(PALMS, (+1.0, -1.0)):
        T = np.eye(4)
        T[:3, :3] = R_BACK_SQUEEZE
        T[:3, 3] = c + [-PALM_CENTER_X, side * (half_width + PALM_HALF_THICKNESS), 0.0]
        out[frame] = T
    return out


def min_jerk(s: float) -> float:
    s = min(max(s, 0.0), 1.0)
    return s**3 * (10 - 15 * s + 6 * s * s)


class ScriptedExpert(LeafSystem):
    """Plays a task's plan. Input: ``robot_state`` (G1 instance state). Outputs:
    ``body_targets_rad`` (29), ``hand_targets_rad`` (14). Discrete state: the last joint targets."""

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
        self.last_ik_error = 0.0

    def _solve_knots(self, xyz, quat) -> list[np.ndarray]:
        """Joint configuration at every waypoint, from the nominal pelvis pose, each IK warm-started
        from the previous one (so a plan is one continuous branch of the IK)."""
        knots, q = [], self.q_home.copy()
        for wp in self.plan:
            if wp.palms is None:
                q = self.q_home.copy()
            else:
                q, _ = self.ik.solve(xyz, quat, q, wp.palms, iters=300, free_axis=SQUEEZE_FREE_AXIS, free_axis_weight=0.05)
            knots.append(q.copy())
        return knots

    def targets_at(self, t: float, xyz, quat, seed: np.ndarray) -> np.ndarray:
        """Joint targets for time t since the start of the plan (also usable without a simulator)."""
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
        if wp.palms is None or prev.palms is None or wp.joint_space:
            q = (1 - s) * q_prev + s * self.knots[k]
        else:
            goal = {}
            for f in PALMS:
                A, B = prev.palms[f], wp.palms[f]
                T = np.eye(4)
                T[:3, 3] = (1 - s) * A[:3, 3] + s * B[:3, 3]
                T[:3, :3] = _blend_rotation(A[:3, :3], B[:3, :3], s)
                goal[f] = T
            q, self.last_ik_error = self.ik.solve(xyz, quat, seed, goal, iters=15, free_axis=SQUEEZE_FREE_AXIS, free_axis_weight=0.05)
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
