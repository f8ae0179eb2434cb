"""The newcomer's page is short and its commands run as written; every command the docs name exists."""
import importlib.util
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def bash_commands(text: str) -> list[str]:
    blocks = re.findall(r"```bash\n(.*?)```", text, flags=re.S)
    return [line.strip() for b in blocks for line in b.splitlines()
            if line.strip().startswith(("python -m ", "rwam-"))]


def test_the_readme_is_one_page():
    lines = README.splitlines()
    assert len(lines) <= 120 and max(len(line) for line in lines) <= 120


@pytest.mark.parametrize("command", bash_commands(README))
def test_every_readme_command_runs_as_written(command):
    argv = shlex.split(command)
    if argv[0] == "python":
        argv[0] = sys.executable
    else:  # a console script, installed beside this interpreter
        argv[0] = str(Path(sys.executable).parent / argv[0])
    out = subprocess.run(argv + ["--help"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "usage:" in out.stdout


def test_the_readme_shows_the_four_user_commands_and_the_test_command():
    cmds = bash_commands(README)
    for name in ("simulate", "collect", "train", "evaluate"):
        assert any(c.startswith(f"python -m rwam_drake.{name} ") for c in cmds), name
    assert "bash scripts/test.sh" in README
    assert "bash scripts/test.sh" in (ROOT / ".ci" / "run").read_text()


def test_every_module_the_current_docs_name_exists():
    """docs/history.md quotes commands as they ran at their commit; the other pages name today's modules."""
    pages = [ROOT / "README.md", ROOT / "weights" / "policy" / "README.md"] + \
        [p for p in (ROOT / "docs").glob("*.md") if p.name != "history.md"]
    named = {m for p in pages for m in re.findall(r"python -m (rwam_drake[\w.]*)", p.read_text())}
    assert named and [m for m in sorted(named) if importlib.util.find_spec(m) is None] == []


def test_the_readme_python_snippet_runs_as_written_and_acts_as_simulate_does():
    """The snippet, given the observation the diagram's policy saw at t = 0 (doll_place, seed 0: the
    snippet's instruction and default seed), emits the action the diagram's policy emitted then."""
    import numpy as np

    from pydrake.systems.analysis import Simulator
    from rwam_drake.policy import COMMAND_KEY, IMAGE_KEY, STATE_KEY
    from rwam_drake.scenario import PolicyConfig, Scenario, WorldConfig
    from rwam_drake.world import build_world, initialize
    snippet = re.findall(r"```python\n(.*?)```", README, flags=re.S)
    assert len(snippet) == 1
    world = build_world(Scenario(task="doll_place", seed=0, commander=PolicyConfig(checkpoint="weights/policy"),
                                 world=WorldConfig(keep_frames=False)))
    ctx = world.diagram.CreateDefaultContext()
    initialize(world, ctx)
    seen, observe = [], world.policy.observe
    world.policy.observe = lambda context: seen.append(observe(context)) or seen[-1]  # what the policy saw
    Simulator(world.diagram, ctx).AdvanceTo(0.005)  # the policy's update at t = 0: its first action
    ns = {"rgb": seen[0][IMAGE_KEY], "q": seen[0][STATE_KEY], "command": seen[0][COMMAND_KEY]}
    exec(snippet[0], ns)
    np.testing.assert_array_equal(ns["action"], world.diagram.GetOutputPort("action").Eval(ctx))
