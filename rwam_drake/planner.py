"""The scripted experts' planner (Drake-free): task-space plans and the joint targets they give.

A plan is a list of ``Waypoint``s: palm poses (and hand joint targets) to reach after
``duration_s``. ``ExpertPlanner`` turns a plan into 43 joint targets at any time:

* ``solve_knots(pelvis)``: one whole-body IK solution per waypoint, from a pelvis pose (the experts
  use the first measured one), warm-started along the plan, with seeded restarts where it stalls;
* ``targets_at(t, pelvis, knots)``: minimum-jerk joint interpolation between the knots; on
  task-space segments a few IK iterations from there pull the palms onto the straight-line path
  from the measured pelvis pose. A pure function of its arguments.

Tasks build their plans from the grasp helpers here (``squeeze_palms``, ``pitched_squeeze_palms``,
``paddle_hands``, ``grip_hands``). ``rwam_drake.systems.expert`` wraps the planner as a Drake system;
training scripts call it directly.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np

from rwam_drake import g1
from rwam_drake.kinematics import WholeBodyIK, blend_rotation

PALM_CENTER_X = 0.045     # palm centre along the palm link's x axis [m]
PALM_HALF_THICKNESS = 0.02
# Palms facing each other (the G1's natural wrist orientation), fingers forward tipped 0.1 rad up.
_c, _s = np.cos(0.1), np.sin(0.1)
R_SQUEEZE = np.array([[_c, 0.0, -_s], [0.0, 1.0, 0.0], [_s, 0.0, _c]])
SQUEEZE_FREE_AXIS = np.array([0.0, 1.0, 0.0])  # a squeeze fixes the palm normal; pitch about it is soft
IK_ARGS = dict(free_axis=SQUEEZE_FREE_AXIS, free_axis_weight=0.4)
KNOT_IK_ITERS = 300       # per waypoint, solved once
PATH_IK_ITERS = 8         # per 0.1 s along a task-space segment
KNOT_RESTARTS = 12        # seeded restarts where the warm-started knot IK stalls above 2 mm
BRANCH_STEP_RAD = 0.2     # a path refinement moving any joint further than this leaves the knots' branch


@dataclass
class Waypoint:
    duration_s: float
    palms: dict[str, np.ndarray] | None  # {palm frame: 4x4 world pose}; None = the standing pose
    hands: np.ndarray | None = None      # 14 hand joint targets; None = the standing pose's (open)
    joint_space: bool = False            # reach it by joint interpolation (large reorientations)
    contact: bool = False                # the hands touch or hold an object here (no arm noise near it)


def min_jerk(s):
    """The minimum-jerk profile 10 s^3 - 15 s^4 + 6 s^5 on s clipped to [0, 1] (scalar or array)."""
    s = np.clip(s, 0.0, 1.0) if isinstance(s, np.ndarray) else min(max(s, 0.0), 1.0)
    return s**3 * (10 - 15 * s + 6 * s * s)


# ------------------------------------------------------------------ hand and palm poses
def paddle_hands() -> np.ndarray:
    """14 hand targets that make each Dex3 hand a flat paddle: index and middle fingers straight (in
    the palm plane), thumb folded along the palm (it then stands ~2.7 cm off the palm face at
    mid-height instead of ~9 cm). Suits thin objects, whose top edge the folded thumb hooks over."""
    right = np.array([0.0, -1.047, -0.436, 0.0, 0.0, 0.0, 0.0])
    left = np.array([0.0, 1.047, 0.436, 0.0, 0.0, 0.0, 0.0])  # the left hand's thumb joints are mirrored
    return np.r_[left, right]


def grip_hands() -> np.ndarray:
    """14 hand targets: index and middle fingers straight (pushed against their joint limits by a
    squeeze, so they act rigid), thumb swung to the upper half of the palm and curled back. The palm's
    front, the finger roots and the thumb root form the gripping face for objects as tall as the palm,
    and the palm's lower half (palm-frame z < -1.5 cm) is a flat, thumb-free strip."""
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
    for frame, side in zip(g1.PALMS, (+1.0, -1.0)):
        T = np.eye(4)
        T[:3, :3] = R_SQUEEZE
        T[:3, 3] = c + R_SQUEEZE @ [-PALM_CENTER_X, 0.0, 0.0] + [0.0, side * (half_width + PALM_HALF_THICKNESS), above_m]
        out[frame] = T
    return out


def rotation_y(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def pitched_squeeze_palms(center, half_width: float, pitch: float, grip_x: float, grip_z: float) -> dict[str, np.ndarray]:
    """Palm-link poses for a two-hand squeeze across world y (palms facing each other, as in
    ``squeeze_palms``) with the grip point ``center`` at (grip_x, *, grip_z) in each palm frame, the
    whole grip rotated by ``pitch`` about the squeeze axis through ``center``: positive pitch tips the
    fingers down (and what is held tilts forward)."""
    c, R = np.asarray(center, float), rotation_y(pitch)
    out = {}
    for frame, side in zip(g1.PALMS, (+1.0, -1.0)):
        T = np.eye(4)
        T[:3, :3] = R @ R_SQUEEZE
        T[:3, 3] = c + R @ (R_SQUEEZE @ [-grip_x, 0.0, -grip_z]) \
            + [0.0, side * (half_width + PALM_HALF_THICKNESS), 0.0]
        out[frame] = T
    return out


# ------------------------------------------------------------------ the planner
def loosen_grip(plan: list[Waypoint], slack_m: float = 0.0, yaw_rad: float = 0.0) -> list[Waypoint]:
    """``plan`` with each contact waypoint's two palms moved ``slack_m`` further apart each, along the
    line between them (negative: a deeper squeeze), and turned by ``yaw_rad`` about the vertical through
    their midpoint: the grasp errors of a learned policy (``grasp_tolerance`` axes w and r)."""
    if not slack_m and not yaw_rad:
        return plan
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    out = []
    for wp in plan:
        if wp.contact and wp.palms is not None and len(wp.palms) == 2:
            (fa, Ta), (fb, Tb) = wp.palms.items()
            mid = (Ta[:3, 3] + Tb[:3, 3]) / 2
            apart = (Ta[:3, 3] - Tb[:3, 3]) / max(np.linalg.norm(Ta[:3, 3] - Tb[:3, 3]), 1e-9)
            palms = {}
            for frame, T, side in ((fa, Ta, 1.0), (fb, Tb, -1.0)):
                T = T.copy()
                T[:3, 3] = mid + Rz @ (T[:3, 3] - mid + side * slack_m * apart)
                T[:3, :3] = Rz @ T[:3, :3]
                palms[frame] = T
            wp = Waypoint(wp.duration_s, palms, wp.hands, wp.joint_space, wp.contact)
        out.append(wp)
    return out


class ExpertPlanner:
    """Joint targets along a plan (see the module docstring). ``knots`` is a (waypoints, 43) array
    from ``solve_knots``; callers keep it (a Drake system keeps it in its Context)."""

    def __init__(self, plan: list[Waypoint], ik: WholeBodyIK | None = None):
        if not plan:
            raise ValueError("ExpertPlanner: the plan has no waypoints")
        if ik is None:
            from rwam_drake.robots import G1Pinocchio
            ik = WholeBodyIK(G1Pinocchio())
        self.plan, self.ik = list(plan), ik
        self.q_home = g1.default_joint_positions()
        self.t_knots = np.cumsum([0.0] + [w.duration_s for w in self.plan])
        self.duration_s = float(self.t_knots[-1])

    @property
    def num_knots(self) -> int:
        return len(self.plan)

    def waypoint_index(self, t: float) -> int:
        """Index of the waypoint being approached at time t (len(plan) once the plan is over)."""
        return int(np.searchsorted(self.t_knots, t, side="right")) - 1

    def free_motion_gate(self, t: float, ramp_s: float = 0.5) -> float:
        """1 in free motion, 0 on the way to, at and away from a ``contact`` waypoint, ramped linearly over
        ``ramp_s`` in between: where noise on the arms cannot disturb a grasp. The segment towards
        waypoint i counts as contact if waypoint i or i - 1 is a contact waypoint."""
        spans = [(self.t_knots[i], self.t_knots[i + 1]) for i, wp in enumerate(self.plan)
                 if wp.contact or (i > 0 and self.plan[i - 1].contact)]
        if not spans:
            return 1.0
        gap = min(max(a - t, t - b, 0.0) for a, b in spans)  # distance to the nearest contact span
        if ramp_s <= 0:
            return 1.0 if gap > 0 else 0.0
        return float(min(1.0, gap / ramp_s))

    def contact_fade(self, t: float) -> float:
        """How much of a shifted plan (``MotionPerturbation.layout_shift_m``) the body may follow without
        spoiling a grasp: 1 in free motion; fading (minimum jerk) to 0 over the segment into a contact
        waypoint; 0 at and between contacts and over the segment out of one (hands just released beside an
        object rise clear of it first); back to 1 over the segment after that."""
        k = self.waypoint_index(t)
        if k >= len(self.plan):
            return 1.0
        contact = lambda i: i >= 0 and self.plan[i].contact  # noqa: E731
        s = float(min_jerk((t - self.t_knots[k]) / max(self.plan[k].duration_s, 1e-9)))
        if contact(k):
            return 0.0 if contact(k - 1) else 1.0 - s
        if contact(k - 1):
            return 0.0
        return s if contact(k - 2) else 1.0

    def solve_knots(self, pelvis_xyz, pelvis_quat_wxyz) -> np.ndarray:
        """Joint configuration at every waypoint, (len(plan), 43). Each IK is warm-started from the
        previous knot (one continuous branch); where that stalls, seeded restarts near it are tried and
        the closest accurate one kept. Deterministic: the restarts use a fixed seed."""
        rng = np.random.default_rng(0)
        knots, q = [], self.q_home.copy()
        for wp in self.plan:
            if wp.palms is None:
                q = self.q_home.copy()
            else:
                seed = q.copy()
                if wp.hands is not None:
                    seed[g1.HANDS] = wp.hands
                best, err = self.ik.solve(pelvis_xyz, pelvis_quat_wxyz, seed, wp.palms, iters=KNOT_IK_ITERS, **IK_ARGS)
                for _ in range(KNOT_RESTARTS if err > 2e-3 else 0):
                    trial = seed.copy()
                    trial[self.ik.free] += rng.uniform(-0.4, 0.4, len(self.ik.free))
                    cand, e = self.ik.solve(pelvis_xyz, pelvis_quat_wxyz, trial, wp.palms, iters=KNOT_IK_ITERS, **IK_ARGS)
                    if e < err - 1e-4 or (e < 2e-3 and err < 2e-3 and np.linalg.norm(cand - seed) < np.linalg.norm(best - seed)):
                        best, err = cand, e
                q = best
            knots.append(q.copy())
        return np.array(knots)

    def targets_at(self, t: float, pelvis_xyz, pelvis_quat_wxyz, knots: np.ndarray) -> np.ndarray:
        """The 43 joint targets at time t since the start of the plan, from the measured pelvis pose."""
        k = self.waypoint_index(t)
        if k >= len(self.plan):
            return self.q_home.copy()
        wp = self.plan[k]
        prev = self.plan[k - 1] if k > 0 else Waypoint(0.0, None)
        q_prev = knots[k - 1] if k > 0 else self.q_home
        s = min_jerk((t - self.t_knots[k]) / max(wp.duration_s, 1e-9))
        home_hands = self.q_home[g1.HANDS]
        hands_a = prev.hands if prev.hands is not None else home_hands
        hands_b = wp.hands if wp.hands is not None else home_hands
        q = (1 - s) * q_prev + s * knots[k]
        if not (wp.palms is None or prev.palms is None or wp.joint_space):
            goal = {}
            for f in g1.PALMS:
                A, B = prev.palms[f], wp.palms[f]
                T = np.eye(4)
                T[:3, 3] = (1 - s) * A[:3, 3] + s * B[:3, 3]
                T[:3, :3] = blend_rotation(A[:3, :3], B[:3, :3], s)
                goal[f] = T
            refined, _ = self.ik.solve(pelvis_xyz, pelvis_quat_wxyz, q, goal, iters=PATH_IK_ITERS, **IK_ARGS)
            if np.max(np.abs(refined - q)) < BRANCH_STEP_RAD:  # stay on the knots' branch
                q = refined
        q[g1.HANDS] = (1 - s) * hands_a + s * hands_b
        return q

    def sample(self, rate_hz: float, pelvis_xyz=g1.NOMINAL_PELVIS_XYZ,
               pelvis_quat_wxyz=g1.NOMINAL_PELVIS_QUAT_WXYZ) -> np.ndarray:
        """(T, 43) joint targets over the whole plan at ``rate_hz``, with the pelvis held at one pose
        (the nominal standing pose by default): the kinematic motion, no simulator."""
        knots = self.solve_knots(pelvis_xyz, pelvis_quat_wxyz)
        return np.array([self.targets_at(float(t), pelvis_xyz, pelvis_quat_wxyz, knots)
                         for t in np.arange(0.0, self.duration_s, 1.0 / rate_hz)])

    def digest(self) -> str:
        """SHA-256 of the plan's numbers (durations, palm poses, hand targets, joint-space flags): the
        same plan gives the same digest whatever source text produced it."""
        h = hashlib.sha256()
        for wp in self.plan:
            h.update(np.float64(wp.duration_s).tobytes() + bytes([wp.joint_space]))
            for frame in sorted(wp.palms or {}):
                h.update(frame.encode() + np.ascontiguousarray(wp.palms[frame], np.float64).tobytes())
            h.update(b"-" if wp.hands is None else np.ascontiguousarray(wp.hands, np.float64).tobytes())
        return h.hexdigest()


class MotionNoise:
    """A smooth, seeded offset on the 29 body joint targets: per joint a sum of three slow sinusoids
    (0.1-0.6 Hz, random phases) scaled to the joint's amplitude (its std over time), ramped in over
    ``ramp_s``. A pure function of time, so a Context needs no noise state and every run repeats.
    ``arm_gate(t)`` (e.g. ``ExpertPlanner.free_motion_gate``) scales the arms' offsets: the grasps
    tolerate only a few millimetres, so arm noise is kept to free motion."""

    TERMS = 3

    def __init__(self, amplitude_rad: np.ndarray, seed: int, ramp_s: float = 1.0, arm_gate=None):
        amplitude_rad = np.asarray(amplitude_rad, float)
        if amplitude_rad.shape != (g1.NUM_BODY,):
            raise ValueError(f"MotionNoise: amplitude_rad must have shape ({g1.NUM_BODY},), got {amplitude_rad.shape}")
        rng = np.random.default_rng([int(seed), 0x6E6F69])  # its own stream, apart from the task's seed use
        self.freq_hz = rng.uniform(0.1, 0.6, (self.TERMS, g1.NUM_BODY))
        self.phase = rng.uniform(0.0, 2 * np.pi, (self.TERMS, g1.NUM_BODY))
        weights = rng.uniform(0.5, 1.0, (self.TERMS, g1.NUM_BODY))
        self.weights = weights * amplitude_rad / np.sqrt(0.5 * (weights ** 2).sum(0))  # std = amplitude
        self.ramp_s = float(ramp_s)
        self.arm_gate = arm_gate

    @classmethod
    def from_groups(cls, arms_rad: float, waist_rad: float, legs_rad: float, seed: int, ramp_s: float = 1.0,
                    arm_gate=None):
        a = np.zeros(g1.NUM_BODY)
        a[g1.ARMS], a[g1.WAIST], a[g1.LEGS] = arms_rad, waist_rad, legs_rad
        return cls(a, seed, ramp_s, arm_gate)

    def __call__(self, t_s: float) -> np.ndarray:
        ramp = 1.0 if self.ramp_s <= 0 else min(1.0, max(0.0, t_s / self.ramp_s))
        out = ramp * (self.weights * np.sin(2 * np.pi * self.freq_hz * t_s + self.phase)).sum(0)
        if self.arm_gate is not None:
            out[g1.ARMS] *= self.arm_gate(t_s)
        return out
