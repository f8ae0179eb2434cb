"""Worlds the tests build: a scenario in one call, and a plate_stack scene driven by a given expert plan."""
from rwam_drake.scenario import LEARNED_POLICIES, Scenario, WorldConfig, commander_for
from rwam_drake.tasks.plate_stack import PlateStack
from rwam_drake.world import build_world


def scenario(task="plate_stack", seed=0, commander="expert", camera=False, untrained=None, **world_kw) -> Scenario:
    """A scenario; learned commanders get an untrained (seeded) policy unless ``untrained=False``."""
    learned = commander in LEARNED_POLICIES
    config = commander_for(commander, untrained=untrained is not False) if learned else commander_for(commander)
    return Scenario(task=task, seed=seed, commander=config,
                    world=WorldConfig(**(dict(camera=camera or learned, keep_frames=False) | world_kw)))


class PlannedPlates(PlateStack):
    """The plate_stack scene whose scripted expert follows a plan given by the test."""

    def __init__(self, seed, plan):
        self._plan = plan
        super().__init__(seed)

    def make_expert_plan(self, poses):
        return self._plan


def world_with_plan(plan, seed=0, **world_kw):
    return build_world(scenario(seed=seed, **world_kw), task=PlannedPlates(seed, plan))
