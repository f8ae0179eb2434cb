"""The scripted expert acting through the motion-latent codec: the path demonstrations take.

``ExpertLatentCommander`` (10 Hz) asks the task's ``ScriptedExpert`` for its body targets over the
next 0.1 s (five 50 Hz ticks, from the measured pelvis pose), encodes them with the codec's encoder
into the 64-d motion latent, and emits the 78-d action [latent | 7 left hand | 7 right hand] with an
action stamp, exactly what a learned policy emits. The ``SonicDecoder`` then turns it back into body
targets for the whole-body layer. If an expert episode still succeeds this way, the latent carries
everything the motion needs."""
from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from rwam_drake import codec as C
from rwam_drake.robots import NUM_BODY
from rwam_drake.systems.expert import ScriptedExpert

ACTION_SIZE = C.LATENT_SIZE + 14


class ExpertLatentCommander(LeafSystem):
    """Inputs: ``robot_state`` (G1 instance state), ``current_command_rad`` (29: the decoder's body
    targets now). Outputs: ``action`` (78), ``action_stamp`` (1). Discrete state: [stamp, action]."""

    def __init__(self, expert: ScriptedExpert, codec: C.MotionCodec, period_s: float = 0.1):
        super().__init__()
        self.expert, self.codec = expert, codec
        self.layout = expert.layout
        self.tick_s = period_s / C.STEPS
        self.DeclareVectorInputPort("robot_state", self.layout.nq + self.layout.nv)
        self.DeclareVectorInputPort("current_command_rad", NUM_BODY)
        self._x = self.DeclareDiscreteState(np.zeros(1 + ACTION_SIZE))
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareVectorOutputPort("action", ACTION_SIZE,
                                     lambda c, o: o.SetFromVector(c.get_discrete_state(self._x).value()[1:]),
                                     {self.xd_ticket()})
        self.DeclareVectorOutputPort("action_stamp", 1,
                                     lambda c, o: o.SetFromVector(c.get_discrete_state(self._x).value()[:1]),
                                     {self.xd_ticket()})
        self._seed = expert.q_home.copy()

    def _update(self, context, discrete_state):
        x = context.get_discrete_state(self._x).value()
        xyz, quat, _, _, _ = self.layout.split(self.get_input_port(0).Eval(context))
        t = context.get_time()
        future, q = [], self._seed
        for k in range(C.STEPS):  # the targets due at the decoder's next five ticks
            q = self.expert.targets_at(t + k * self.tick_s, xyz, quat, q)
            future.append(q.copy())
            if k == 0:
                self._seed = q.copy()
        future = np.array(future)
        current = self.get_input_port(1).Eval(context)
        latent = self.codec.encode(future[:, :NUM_BODY], current)
        discrete_state.get_mutable_vector(self._x).set_value(np.r_[x[0] + 1.0, latent, future[0, NUM_BODY:]])
