"""``ActionReplay``: plays a recorded sequence of 78-d actions at the 10 Hz decision rate, open loop.

The action for decision k (time 0.1 k s) is row k of the table; past its end the last row holds. It has
the same outputs as a learned policy, so the ``SonicDecoder`` executes it unchanged: a dataset check (do
the recorded actions, as they are or smoothed or noised, still do the task?).

Given a ``codec``, the rows are 43-d ``joint_targets`` actions (body targets 0.1 s ahead [rad], hand
commands) and each is encoded against the decoder's command at its decision (``codec.line_latent``):
the path a joint_targets policy's actions take, closed loop on the decoder only.

Input ports
  ``body_command_rad`` (29; with a ``codec`` only): the decoder's body targets now.
Output ports
  ``action`` (78), ``action_stamp`` (1).
Discrete state
  ``action`` ([stamp, action]: 1 + 78).
"""
from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from rwam_drake import g1
from rwam_drake.codec import line_latent


class ActionReplay(LeafSystem):
    def __init__(self, actions: np.ndarray, period_s: float = g1.CONTROL_PERIOD_S, codec=None):
        super().__init__()
        actions = np.asarray(actions, np.float64)
        width = g1.ACTION_SIZE if codec is None else g1.TARGET_ACTION_SIZE
        if actions.ndim != 2 or actions.shape[1] != width or len(actions) == 0:
            raise ValueError(f"ActionReplay: actions must be (T >= 1, {width}), got {actions.shape}")
        self.actions, self.period_s, self.codec = actions, float(period_s), codec
        if codec is not None:
            self.DeclareVectorInputPort("body_command_rad", g1.NUM_BODY)
        self._x = self.DeclareDiscreteState(np.zeros(1 + g1.ACTION_SIZE))
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareVectorOutputPort("action", g1.ACTION_SIZE,
                                     lambda c, o: o.SetFromVector(c.get_discrete_state(self._x).value()[1:]),
                                     {self.xd_ticket()})
        self.DeclareVectorOutputPort("action_stamp", 1,
                                     lambda c, o: o.SetFromVector(c.get_discrete_state(self._x).value()[:1]),
                                     {self.xd_ticket()})

    def _update(self, context, discrete_state):
        stamp = context.get_discrete_state(self._x).value()[0]
        k = min(int(round(context.get_time() / self.period_s)), len(self.actions) - 1)
        action = self.actions[k]
        if self.codec is not None:
            command = self.get_input_port(0).Eval(context)
            action = np.r_[line_latent(self.codec, action[g1.TARGET_BODY], command), action[g1.TARGET_HANDS]]
        discrete_state.get_mutable_vector(self._x).set_value(np.r_[stamp + 1.0, action])
