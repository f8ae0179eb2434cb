"""``ExpertLatentCommander``: the scripted expert acting through the motion-latent codec, the path
demonstrations take.

Every 0.1 s it asks the task's planner for the body targets at the decoder's next five 50 Hz ticks (from
the measured pelvis pose), encodes them with the codec's encoder (given the decoder's current command)
into the 64-d motion latent, and emits the 78-d action [latent | 7 left hand | 7 right hand] with an
action stamp: exactly what a learned policy emits. The ``SonicDecoder`` turns it back into body targets.
If an expert episode still succeeds this way, the latent carries everything the motion needs.

With a ``MotionNoise`` (DART-style recovery data) it executes the plan plus the noise's smooth offset, but
its ``expert_action`` output is still the clean expert's: the latent that takes the decoder from where
the noise left it back onto the plan. Without one, ``expert_action`` equals ``action``.

With a ``shifted`` planner (the plan for a shifted layout, ``MotionPerturbation.layout_shift_m``) it
executes that plan instead, faded back to the true one on the way into each contact
(``ExpertPlanner.contact_fade``), while every label stays the true plan's.

``plan_targets`` is the true plan's absolute joint targets, the ``joint_targets`` label whatever was
executed: the 29 body targets due at the fourth of the action's five ticks (the decoder, which ticks
with this system, decodes phase j at tick j + 1, so the command recorded 0.1 s later is phase 3's: what
``windows.target_labels`` takes as a clean episode's label) and the 14 hand commands now. Unperturbed,
they equal those recorded commands to the codec's error (0.005 rad RMS).

``on_plan_action`` is the latent of the same planned motion from where the plan itself is now (the plan's
current targets as the decoder's command): what the expert emits at this step if every earlier step had
followed the plan. A policy executes a chunk of 16 actions open loop, so its label for a chunk that
starts off the plan is one correction (``expert_action``) followed by on-plan actions; the corrections
recorded at the later steps answer noise that, executed open loop, never happened. Without noise it
equals ``expert_action``.

Input ports
  ``robot_state`` (G1 instance state), ``current_command_rad`` (29: the decoder's body targets now).
Output ports
  ``action`` (78, executed), ``action_stamp`` (1), ``expert_action`` (78, the clean label),
  ``on_plan_action`` (78, the label had the motion followed the plan), ``plan_targets`` (43).
Discrete state
  ``action`` ([stamp, action, expert_action, on_plan_action, plan_targets]: 1 + 3 x 78 + 43); ``knots``
  (see ``systems.expert.PlanKnots``; a second set for the shifted plan).
"""
from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from rwam_drake import codec as C
from rwam_drake import g1, robots
from rwam_drake.planner import ExpertPlanner, MotionNoise
from rwam_drake.systems.expert import PlanKnots


class ExpertLatentCommander(LeafSystem):
    def __init__(self, plant, instance, planner: ExpertPlanner, codec: C.MotionCodec,
                 period_s: float = g1.CONTROL_PERIOD_S, noise: MotionNoise | None = None,
                 shifted: ExpertPlanner | None = None):
        super().__init__()
        self.planner, self.codec, self.noise, self.shifted = planner, codec, noise, shifted
        if shifted is not None and (not np.array_equal(shifted.t_knots, planner.t_knots)
                                    or [w.contact for w in shifted.plan] != [w.contact for w in planner.plan]):
            raise ValueError("ExpertLatentCommander: the shifted plan must keep the plan's timing and contacts "
                             "(the fade into each contact is timed by the plan)")
        self.layout = robots.G1StateLayout.from_plant(plant, instance)
        self.tick_s = period_s / g1.DECODER_TICKS_PER_ACTION
        self.DeclareVectorInputPort("robot_state", self.layout.nq + self.layout.nv)
        self.DeclareVectorInputPort("current_command_rad", g1.NUM_BODY)
        self._x = self.DeclareDiscreteState(np.zeros(1 + 3 * g1.ACTION_SIZE + g1.NUM_JOINTS))
        self._knots = PlanKnots(self, planner)
        self._shifted_knots = PlanKnots(self, shifted) if shifted is not None else None
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        n = g1.ACTION_SIZE
        self.DeclareVectorOutputPort("action", n,
                                     lambda c, o: o.SetFromVector(c.get_discrete_state(self._x).value()[1:1 + n]),
                                     {self.xd_ticket()})
        self.DeclareVectorOutputPort("action_stamp", 1,
                                     lambda c, o: o.SetFromVector(c.get_discrete_state(self._x).value()[:1]),
                                     {self.xd_ticket()})
        self.DeclareVectorOutputPort("expert_action", n,
                                     lambda c, o: o.SetFromVector(c.get_discrete_state(self._x).value()[1 + n:1 + 2 * n]),
                                     {self.xd_ticket()})
        self.DeclareVectorOutputPort("on_plan_action", n,
                                     lambda c, o: o.SetFromVector(c.get_discrete_state(self._x).value()[1 + 2 * n:1 + 3 * n]),
                                     {self.xd_ticket()})
        self.DeclareVectorOutputPort("plan_targets", g1.NUM_JOINTS,
                                     lambda c, o: o.SetFromVector(c.get_discrete_state(self._x).value()[1 + 3 * n:]),
                                     {self.xd_ticket()})

    def _update(self, context, discrete_state):
        stamp = context.get_discrete_state(self._x).value()[0]
        xyz, quat, _, _, _ = self.layout.split(self.get_input_port(0).Eval(context))
        knots = self._knots.get(context, discrete_state, xyz, quat)
        t = context.get_time()
        # the targets due at the decoder's next five ticks
        future = np.array([self.planner.targets_at(t + k * self.tick_s, xyz, quat, knots)
                           for k in range(g1.DECODER_TICKS_PER_ACTION)])
        current = self.get_input_port(1).Eval(context)
        latent = self.codec.encode(future[:, g1.BODY], current)
        label = np.r_[latent, future[0, g1.HANDS]]
        executed = on_plan = label
        if self.noise is not None or self.shifted is not None:
            body = future[:, g1.BODY].copy()
            ticks = [t + k * self.tick_s for k in range(g1.DECODER_TICKS_PER_ACTION)]
            fade = np.array([self.planner.contact_fade(tk) for tk in ticks]) if self.shifted is not None else None
            if fade is not None and fade.any():  # at and beside contacts the shifted plan is not followed: skip its IK
                sk = self._shifted_knots.get(context, discrete_state, xyz, quat)
                away = np.array([self.shifted.targets_at(tk, xyz, quat, sk)[g1.BODY] for tk in ticks]) - body
                body += fade[:, None] * away
            if self.noise is not None:
                body += np.array([self.noise(tk) for tk in ticks])
            executed = np.r_[self.codec.encode(body, current), future[0, g1.HANDS]]
            # the plan's targets now stand in for the decoder's command (the last tick of the previous latent)
            plan_now = self.planner.targets_at(t, xyz, quat, knots)[g1.BODY]
            on_plan = np.r_[self.codec.encode(future[:, g1.BODY], plan_now), future[0, g1.HANDS]]
        targets = np.r_[future[g1.DECODER_TICKS_PER_ACTION - 2, g1.BODY], future[0, g1.HANDS]]
        discrete_state.get_mutable_vector(self._x).set_value(np.r_[stamp + 1.0, executed, label, on_plan, targets])
