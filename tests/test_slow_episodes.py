"""Whole episodes (minutes each): each task's scripted expert succeeds, directly and through the
motion-latent codec. Run with ``pytest -m slow``; the 20-seed evaluations are ``expert_eval`` runs."""
import pytest

from rwam_drake.episode import run_episode
from worlds import scenario

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("task", ["plate_stack", "doll_place", "bead_pour"])
@pytest.mark.parametrize("commander", ["expert", "expert_latent"])
def test_the_scripted_expert_succeeds_on_seed_0(task, commander):
    result = run_episode(scenario(task, 0, commander), progress=False).result
    assert (result.success, result.reason) == (True, "success"), result.line()
