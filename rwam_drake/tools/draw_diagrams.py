"""Draw the learned-policy diagram of every task: ``python -m rwam_drake.tools.draw_diagrams [--policy rolling]
[--out diagrams] [--format svg|png] [--depth 1]``.

Writes ``diagrams/<task>.<format>`` (and the Graphviz source ``diagrams/<task>.dot``) from Drake's
``GetGraphvizString``. The policy is an untrained one (the drawing does not depend on weights).
Needs the Graphviz ``dot`` binary (``apt-get install -y graphviz``; scripts/setup.sh installs it)."""
from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path

import rwam_drake  # noqa: F401

from rwam_drake.io import REPO_ROOT as REPO  # noqa: E402


def diagram_dot(task: str, policy: str = "rolling", depth: int = 1) -> str:
    from rwam_drake.scenario import LEARNED_POLICIES, Scenario, WorldConfig, commander_for
    from rwam_drake.world import build_world
    commander = commander_for(policy, untrained=True) if policy in LEARNED_POLICIES else commander_for(policy)
    scenario = Scenario(task=task, commander=commander, world=WorldConfig(keep_frames=False))
    return build_world(scenario).diagram.GetGraphvizString(max_depth=depth)


def render(dot_source: str, path: Path, fmt: str) -> Path:
    exe = shutil.which("dot")
    if exe is None:
        raise RuntimeError("the Graphviz 'dot' binary is missing: apt-get install -y graphviz")
    from rwam_drake.io import atomic_write, atomic_write_text
    atomic_write_text(path.with_suffix(".dot"), dot_source)
    return atomic_write(path.with_suffix(f".{fmt}"), lambda tmp: subprocess.run(
        [exe, f"-T{fmt}", "-o", tmp], input=dot_source.encode(), check=True), suffix=f".{fmt}")


def main(argv=None) -> int:
    from rwam_drake.scenario import POLICIES
    from rwam_drake.tasks import TASKS
    p = argparse.ArgumentParser(prog="python -m rwam_drake.tools.draw_diagrams", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tasks", nargs="*", default=sorted(TASKS), choices=sorted(TASKS))
    p.add_argument("--policy", default="rolling", choices=POLICIES)
    p.add_argument("--out", default=str(REPO / "diagrams"))
    p.add_argument("--format", default="svg", choices=("svg", "png"))
    p.add_argument("--depth", type=int, default=1, help="Graphviz max_depth (1: the top-level systems)")
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for task in args.tasks:
        path = render(diagram_dot(task, args.policy, args.depth), out / task, args.format)
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
