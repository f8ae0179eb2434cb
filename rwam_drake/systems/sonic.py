"""``SonicDecoder``: the SONIC-style motion-latent decoder as a Drake LeafSystem at 50 Hz.

Input ports
  ``action`` (78): [64 motion latent | 7 left hand | 7 right hand], held between policy updates;
  ``action_stamp`` (1): a counter the policy increments with every new action (the decoder restarts
      its 5-tick phase when it changes);
  ``robot_state``: the G1 instance state of the plant (base angular velocity and the 29 body
      joint positions/velocities are read from it).
Output ports
  ``body_targets_rad`` (29): action * scale + default angle, into the whole-body layer;
  ``hand_targets_rad`` (14): the action's hand part clipped to the URDF joint limits.
Discrete state: [last stamp, phase, last normalized action (29), body targets (29), hand targets (14)].

Timing (see ``rwam_drake.codec``): the decoder's ticks after a new action are phases 0..4 (the latent
encodes those 5 targets); if no new action arrives after 5 ticks (a latency-aware policy holding its
command), the decoder holds its last target. Before the first action (stamp 0) it outputs the initial
command (the standing pose by default).

The torch decoder is an attribute, not state; the system sets no torch threads (the command line or
the test does).
"""
from __future__ import annotations

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.systems.framework import LeafSystem

from rwam_drake import g1, robots
from rwam_drake.g1 import ACTION_SIZE, NUM_BODY, NUM_HAND

from rwam_drake import codec as C  # noqa: E402  (torch, after pydrake)


class SonicDecoder(LeafSystem):
    def __init__(self, plant, instance, codec: C.MotionCodec, period_s: float = g1.DECODER_PERIOD_S,
                 initial_joints: np.ndarray | None = None):
        super().__init__()
        self.codec = codec.eval()
        self.layout = robots.G1StateLayout.from_plant(plant, instance)
        lim = robots.urdf_limits()
        self.hand_lower = np.array([lim[n]["lower"] for n in g1.HAND_JOINTS])
        self.hand_upper = np.array([lim[n]["upper"] for n in g1.HAND_JOINTS])
        q0 = g1.default_joint_positions() if initial_joints is None else np.asarray(initial_joints, float)
        self.q0 = q0.copy()
        self.period_s = float(period_s)
        self.DeclareVectorInputPort("action", ACTION_SIZE)
        self.DeclareVectorInputPort("action_stamp", 1)
        self.DeclareVectorInputPort("robot_state", self.layout.nq + self.layout.nv)
        x0 = np.r_[0.0, g1.DECODER_TICKS_PER_ACTION, self.codec.normalize(q0[:NUM_BODY]), q0[:NUM_BODY], q0[NUM_BODY:]]
        self._x = self.DeclareDiscreteState(x0)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        o = 2 + NUM_BODY
        self.DeclareVectorOutputPort("body_targets_rad", NUM_BODY,
                                     lambda c, out: out.SetFromVector(c.get_discrete_state(self._x).value()[o:o + NUM_BODY]),
                                     {self.xd_ticket()})
        self.DeclareVectorOutputPort("hand_targets_rad", NUM_HAND,
                                     lambda c, out: out.SetFromVector(c.get_discrete_state(self._x).value()[o + NUM_BODY:]),
                                     {self.xd_ticket()})

    def _update(self, context, discrete_state):
        x = context.get_discrete_state(self._x).value()
        stamp = float(self.get_input_port(1).Eval(context)[0])
        if stamp == x[0] and x[1] >= g1.DECODER_TICKS_PER_ACTION - 1 or stamp == 0:
            if stamp != x[0]:
                discrete_state.get_mutable_vector(self._x).SetAtIndex(0, stamp)
            return  # no new action, 5 targets used: hold
        phase = 0 if stamp != x[0] else int(x[1]) + 1
        action = np.asarray(self.get_input_port(0).Eval(context), float)
        if not np.all(np.isfinite(action)):
            raise ValueError(f"SonicDecoder: non-finite values on input port 'action': {action}")
        _, quat, q, v, bv = self.layout.split(self.get_input_port(2).Eval(context))
        w_world = bv[:3]
        # base angular velocity in the pelvis frame (an IMU's reading). Eigen's toRotationMatrix (bitwise the
        # textbook formula; RotationMatrix(quaternion) rescales by 2/|q|^2 and differs in the last bits), in C
        # order: numpy's R.T @ w rounds differently on a Fortran-ordered R
        R = np.ascontiguousarray(Quaternion(quat / np.linalg.norm(quat)).rotation())
        last = x[2:2 + NUM_BODY]
        pro = C.proprioception(R.T @ w_world, q[:NUM_BODY], v[:NUM_BODY], last, self.codec.config)
        a = self.codec.decode_step(action[g1.ACTION_LATENT], phase, pro)
        body = self.codec.denormalize(a)
        hand = np.clip(action[g1.ACTION_HANDS], self.hand_lower, self.hand_upper)
        discrete_state.get_mutable_vector(self._x).set_value(np.r_[stamp, phase, a, body, hand])


__all__ = ["SonicDecoder"]
