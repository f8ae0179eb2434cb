"""Task registry. Adding a task means adding one module here and one line in ``TASKS``."""
from __future__ import annotations

from rwam_drake.tasks.base import END_REASONS, Task
from rwam_drake.tasks.bead_pour import BeadPour
from rwam_drake.tasks.doll_place import DollPlace
from rwam_drake.tasks.plate_stack import PlateStack

TASKS: dict[str, type[Task]] = {"plate_stack": PlateStack, "doll_place": DollPlace, "bead_pour": BeadPour}


def make_task(name: str, seed: int, layout_scale: float = 1.0) -> Task:
    """Task ``name`` with its seeded layout; ``layout_scale`` widens the objects' position jitter."""
    if name not in TASKS:
        raise KeyError(f"unknown task {name!r}; valid tasks: {', '.join(sorted(TASKS))}")
    return TASKS[name](seed, layout_scale=layout_scale)


__all__ = ["TASKS", "END_REASONS", "Task", "make_task"]
