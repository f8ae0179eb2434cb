"""``ScriptedExpert``: a task's plan (``rwam_drake.planner``) as a Drake system at the 10 Hz decision rate.

Input port
  ``robot_state``: the G1 instance state of the plant (the pelvis pose is read from it).
Output ports
  ``body_targets_rad`` (29), ``hand_targets_rad`` (14): for the whole-body layer, the same inputs a
  learned policy drives through the decoder.
Discrete state
  ``targets`` (43): the last joint targets;
  ``knots`` (1 + waypoints x 43): [solved flag, the plan's IK knots]. The knots are solved at the
  first update from the measured pelvis pose, then kept: every Context holds its own.
"""
from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from rwam_drake import g1, robots
from rwam_drake.planner import ExpertPlanner


class PlanKnots:
    """The planner's knots held in a system's discrete state: [solved flag, knots...]."""

    def __init__(self, system: LeafSystem, planner: ExpertPlanner):
        self.planner = planner
        self.shape = (planner.num_knots, g1.NUM_JOINTS)
        self.index = system.DeclareDiscreteState(np.zeros(1 + planner.num_knots * g1.NUM_JOINTS))

    def get(self, context, discrete_state, pelvis_xyz, pelvis_quat_wxyz) -> np.ndarray:
        """The knots of this Context; solved (and written to ``discrete_state``) on first use."""
        x = context.get_discrete_state(self.index).value()
        if x[0] == 1.0:
            return x[1:].reshape(self.shape)
        knots = self.planner.solve_knots(pelvis_xyz, pelvis_quat_wxyz)
        discrete_state.get_mutable_vector(self.index).set_value(np.r_[1.0, knots.ravel()])
        return knots


class ScriptedExpert(LeafSystem):
    def __init__(self, plant, instance, planner: ExpertPlanner, period_s: float = g1.CONTROL_PERIOD_S):
        super().__init__()
        self.layout = robots.G1StateLayout.from_plant(plant, instance)
        self.planner = planner
        self.DeclareVectorInputPort("robot_state", self.layout.nq + self.layout.nv)
        self._targets = self.DeclareDiscreteState(g1.default_joint_positions())
        self._knots = PlanKnots(self, planner)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareVectorOutputPort("body_targets_rad", g1.NUM_BODY,
                                     lambda c, o: o.SetFromVector(c.get_discrete_state(self._targets).value()[g1.BODY]),
                                     {self.xd_ticket()})
        self.DeclareVectorOutputPort("hand_targets_rad", g1.NUM_HAND,
                                     lambda c, o: o.SetFromVector(c.get_discrete_state(self._targets).value()[g1.HANDS]),
                                     {self.xd_ticket()})

    def _update(self, context, discrete_state):
        xyz, quat, _, _, _ = self.layout.split(self.get_input_port(0).Eval(context))
        knots = self._knots.get(context, discrete_state, xyz, quat)
        q = self.planner.targets_at(context.get_time(), xyz, quat, knots)
        discrete_state.get_mutable_vector(self._targets).set_value(q)
