"""How much localization and grasp error a task's scripted expert tolerates: success against an offset.

    python -m rwam_drake.experiments.grasp_tolerance --task plate_stack [--offsets-mm 5,10] [--axes xyz] [--seeds 0-1]
                                         [--policy expert_latent] [--workers 2] --out DIR

For each axis and each signed offset, on the same seeds, plus the unoffset plan once:

* x, y, z: the expert plans as if every object lay that far [mm] from where it is
  (``ExpertConfig.plan_offset_m``; the scene stays put);
* w: at every contact waypoint each palm stands that far [mm] further out than planned, a looser
  squeeze (negative: deeper; ``ExpertConfig.grip_slack_m``);
* r: at every contact waypoint both palms are turned by that many degrees about the vertical through
  their midpoint (``ExpertConfig.grip_yaw_rad``; ``--offsets-mm`` read as degrees).

A learned policy that imitates the expert misplaces its hands by some millimetres and squeezes less
firmly; this tells which of its errors the task forgives. Each episode's row is written atomically to ``DIR/episodes/`` as it
finishes (a rerun resumes); ``DIR/tolerance.json``, ``DIR/tolerance.md`` (success per axis and offset)
and ``DIR/tolerance.png`` hold the summary. The default policy is ``expert_latent``, the path the
demonstrations are recorded through."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

import rwam_drake  # noqa: F401
from rwam_drake.cli import add_threads_arg, add_time_step_arg, add_workers_arg, parse_seeds, time_step_s
from rwam_drake.workers import run_jobs

# x, y, z: the plan shifted along a world axis [mm]; w: each palm further out than planned at every
# contact waypoint [mm] (a looser squeeze); r: both palms turned about the vertical through their midpoint
# [deg]. An offset is the vector (x, y, z, w, r).
AXES = "xyzwr"
UNITS = {"x": "mm", "y": "mm", "z": "mm", "w": "mm", "r": "deg"}


def _vec(offset) -> tuple:
    return tuple(float(v) for v in offset) + (0.0,) * (len(AXES) - len(offset))


def _name(offset, seed: int) -> str:
    v = _vec(offset)
    extra = "".join(f"_{a}{x:+g}" for a, x in zip("wr", v[3:]) if x)  # plan-shift-only names as before
    return "offset_" + "_".join(f"{x:+g}" for x in v[:3]) + extra + f"_seed{seed:03d}"


def _row_vec(row: dict) -> tuple:
    return _vec(list(row["offset_mm"]) + [row.get("grip_slack_mm", 0.0), row.get("grip_yaw_deg", 0.0)])


def probe(out: str, task: str, seed: int, policy: str, offset, time_step_s: float, threads: int) -> dict:
    """One expert episode planned with ``offset`` (x, y, z, w mm, r deg); its row is written to
    ``out/episodes/``."""
    from rwam_drake.episode import judged_episode
    from rwam_drake.io import atomic_write_json
    from rwam_drake.scenario import PHYSICS_VERSION, plant_config
    from rwam_drake.tasks import make_task
    v = _vec(offset)
    _, row = judged_episode(task, seed, policy, time_step_s, None, tuple(x / 1000 for x in v[:3]), False, threads,
                            grip_slack_m=v[3] / 1000, grip_yaw_rad=float(np.deg2rad(v[4])))
    poses = {k: np.asarray(x) for k, x in row["final_object_poses"].items()}
    row = {"offset_mm": list(v[:3]), "seed": seed, "success": row["success"], "reason": row["reason"],
           "sim_s": row["sim_s"], "progress": make_task(task, seed).progress(poses),  # how far a failure got
           "physics": PHYSICS_VERSION, "time_step_s": plant_config(task, time_step_s).time_step}
    if v[3] or v[4]:
        row.update(grip_slack_mm=v[3], grip_yaw_deg=v[4])
    atomic_write_json(Path(out) / "episodes" / f"{_name(v, seed)}.json", row)
    return row


def offsets(magnitudes_mm: list[float], axes: str) -> list[tuple]:
    """The zero offset, then -m and +m along each axis for each magnitude (read as degrees along r).
    Offsets along x, y, z only are 3-vectors, as before the grip axes."""
    n = 3 if set(axes) <= set("xyz") else len(AXES)
    out = [(0.0,) * n]
    for axis in axes:
        for m in sorted(magnitudes_mm):
            for sign in (-1.0, 1.0):
                v = [0.0] * n
                v[AXES.index(axis)] = sign * m
                out.append(tuple(v))
    return out


def summarize(rows: list[dict], axes: str) -> dict:
    """Per axis: {signed offset mm: [successes, episodes]} (the zero offset in every axis)."""
    out = {}
    for axis in axes:
        i = AXES.index(axis)
        cells = {}
        for r in rows:
            v = _row_vec(r)
            if all(v[j] == 0 for j in range(len(AXES)) if j != i):
                c = cells.setdefault(float(v[i]), [0, 0])
                c[0] += bool(r["success"])
                c[1] += 1
        out[axis] = dict(sorted(cells.items()))
    return out


def markdown(summary: dict, task: str) -> str:
    cols = sorted({v for cells in summary.values() for v in cells})
    lines = [f"| {task}: offset | " + " | ".join(f"{v:+g}" for v in cols) + " |",
             "|---|" + "---|" * len(cols)]
    for axis, cells in summary.items():
        lines.append(f"| {axis} ({UNITS[axis]}) | " + " | ".join(f"{cells[v][0]}/{cells[v][1]}" if v in cells else ""
                                               for v in cols) + " |")
    return "\n".join(lines) + "\n"


def plot(summary: dict, task: str, path: Path) -> None:
    from rwam_drake.io import pyplot, save_figure
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 3.4))
    for axis, cells in summary.items():
        xs = list(cells)
        ax.plot(xs, [cells[v][0] / cells[v][1] for v in xs], "o-", label=f"{axis} [{UNITS[axis]}]")
    ax.set_xlabel("offset: plan shift x, y, z / palms apart w [mm]; palm yaw r [deg]")
    ax.set_ylabel("expert success")
    ax.set_ylim(-0.05, 1.05)
    ax.set_title(f"{task}: the expert's tolerance of localization and grasp error", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path)


def _magnitudes(text: str) -> list[float]:
    try:
        v = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        v = []
    if not v or not all(0 < x < 1000 for x in v):
        raise argparse.ArgumentTypeError(f"expected offsets in mm, e.g. 5,10 (each in (0, 1000)), got {text!r}")
    return v


def _axes(text: str) -> str:
    if not text or any(a not in AXES for a in text) or len(set(text)) != len(text):
        raise argparse.ArgumentTypeError(f"expected some of the axes x, y, z, w, r once each (e.g. xyz or wr), got {text!r}")
    return "".join(a for a in AXES if a in text)


def main(argv=None) -> int:
    from rwam_drake.io import atomic_write_json, atomic_write_text, progress_bar
    from rwam_drake.tasks import TASKS
    p = argparse.ArgumentParser(prog="python -m rwam_drake.experiments.grasp_tolerance", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", required=True, choices=sorted(TASKS))
    p.add_argument("--offsets-mm", type=_magnitudes, default=[5.0, 10.0], metavar="M,M,...",
                   help="offset magnitudes in mm, each tried with both signs along each axis (default 5,10)")
    p.add_argument("--axes", type=_axes, default="xyz",
                   help="x, y, z: shift the plan along a world axis; w: each palm further out at every contact "
                        "waypoint (a looser squeeze); r: the palms turned about their midpoint's vertical, in "
                        "degrees (default xyz)")
    p.add_argument("--seeds", type=parse_seeds, default=[0, 1], help="task seeds (default 0-1)")
    p.add_argument("--policy", default="expert_latent", choices=("expert", "expert_latent"))
    add_workers_arg(p, "episodes")
    p.add_argument("--out", required=True)
    p.add_argument("--no-progress", action="store_true")
    add_threads_arg(p)
    add_time_step_arg(p)
    args = p.parse_args(argv)
    out = Path(args.out)
    (out / "episodes").mkdir(parents=True, exist_ok=True)
    plan = [(v, s) for v in offsets(args.offsets_mm, args.axes) for s in args.seeds]
    path = lambda v, s: out / "episodes" / f"{_name(v, s)}.json"  # noqa: E731
    todo = [job for job in plan if not path(*job).exists()]
    from rwam_drake.scenario import PHYSICS_VERSION, plant_config
    step_s = time_step_s(args)
    physics = (PHYSICS_VERSION, plant_config(args.task, step_s).time_step)
    for job in (job for job in plan if job not in todo):  # a resume must not mix two physics
        row = json.loads(path(*job).read_text())
        ran = (row.get("physics", 1), row.get("time_step_s", 0.005))  # rows before the fields: physics 1, 5 ms
        if ran != physics:
            p.error(f"{path(*job)}: run at physics {ran[0]}, step {ran[1]} s; "
                    f"this run asks {physics[0]}, {physics[1]} s: choose another --out")
    print(f"[grasp_tolerance] {args.task}: {len(plan)} episodes ({len(plan) - len(todo)} already done) -> {out}",
          flush=True)
    bar = progress_bar(not args.no_progress, total=len(todo), unit="episode", desc="grasp_tolerance")

    def report(row):
        bar.update(1)
        bar.write(f"[grasp_tolerance] offset {list(_row_vec(row))} (x y z w mm, r deg) seed {row['seed']}: "
                  f"success={row['success']} reason={row['reason']}")
        sys.stdout.flush()

    run_jobs(probe, [(str(out), args.task, s, args.policy, v, step_s, args.threads) for v, s in todo],
             args.workers, report)
    bar.close()
    rows = [json.loads(path(*job).read_text()) for job in plan]
    summary = summarize(rows, args.axes)
    atomic_write_json(out / "tolerance.json", {
        "task": args.task, "policy": args.policy, "seeds": args.seeds, "offsets_mm": args.offsets_mm,
        "time_step_ms": 1000 * physics[1],
        "summary": {a: {f"{v:+g}": c for v, c in cells.items()} for a, cells in summary.items()}, "episodes": rows})
    table = markdown(summary, args.task)
    atomic_write_text(out / "tolerance.md", table)
    plot(summary, args.task, out / "tolerance.png")
    print(table, end="", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
