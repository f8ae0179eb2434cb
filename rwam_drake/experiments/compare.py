"""Compare evaluations of the same methods under different execution settings (the latency-aware runs):

    python -m rwam_drake.experiments.compare --run LABEL=DIR [--run LABEL=DIR ...] [--methods rolling,joint,fast] --out DIR

Each DIR is an ``evaluate`` output; its ``rollouts/`` records are read, so a run still in progress counts
what it has. Only the (method, task, seed) rollouts present in every run are compared, so each row is on
the same seeds. Per method and run: the execution setting (read from the records: none, a fixed latency
or the measured one, blocking or ``--async``), success per task and on average with its 95% Wilson
interval, the median simulated episode time over all rollouts (a timeout counts at the limit) and over
the successes, the difference in average success from the first run, and the seeds lost and gained
against it with the exact McNemar p-value of that split (a paired test on the same seeds). Writes ``DIR/compare.json``,
``DIR/compare.md`` and ``DIR/compare.png`` (success and episode time per method, one bar per run).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from rwam_drake.stats import ci as _ci, paired_change, pct as _pct, wilson_interval


def run_arg(text: str) -> tuple[str, str]:
    """``--run LABEL=DIR`` (argparse ``type=``)."""
    label, sep, path = text.partition("=")
    if not sep or not label or not path:
        raise argparse.ArgumentTypeError(f"expected LABEL=DIR (a label, then an evaluate --out directory), got {text!r}")
    return label, path


def load_records(path: Path) -> list[dict]:
    """An evaluation's per-rollout records (``DIR/rollouts/*.json``)."""
    return [json.loads(f.read_text()) for f in sorted((path / "rollouts").glob("*.json"))]


def setting(records: list[dict]) -> str:
    """The execution setting of one method's records, in words (one setting per run and method)."""
    import numpy as np
    kinds = {(str(r.get("latency_ms")), bool(r.get("asynchronous")), bool(r.get("align_async"))) for r in records}
    if len(kinds) != 1:
        raise ValueError(f"records mix execution settings {sorted(kinds)}")
    lat, asynchronous = records[0].get("latency_ms"), bool(records[0].get("asynchronous"))
    if lat is None:
        return "no latency"
    if lat == "measured":
        steady = [x for r in records for x in r["replan_compute_ms"][1:]]
        lat_text = f"measured ({np.median(steady):.0f} ms median)" if steady else "measured"
    else:
        lat_text = f"{float(lat):.0f} ms"
    how = ("async, aligned" if records[0].get("align_async") else "async") if asynchronous else "blocking"
    return f"{lat_text}, {how}"


def common_keys(runs: dict[str, list[dict]], methods) -> set:
    keys = None
    for recs in runs.values():
        have = {(r["method"], r["task"], r["seed"]) for r in recs if r["method"] in methods}
        keys = have if keys is None else keys & have
    return keys or set()


def summarize_runs(runs: dict[str, list[dict]], methods) -> dict:
    """Rows per (method, run) on the rollouts every run has; the first run is each method's reference."""
    import numpy as np
    keys = common_keys(runs, methods)
    rows = []
    for m in methods:
        ref = ref_ok = None
        for label, recs in runs.items():
            rs = sorted((r for r in recs if (r["method"], r["task"], r["seed"]) in keys and r["method"] == m),
                        key=lambda r: (r["task"], r["seed"]))
            if not rs:
                continue
            tasks = sorted({r["task"] for r in rs})
            per_task = {t: [r["success"] for r in rs if r["task"] == t] for t in tasks}
            ok = sum(r["success"] for r in rs)
            rate = ok / len(rs)  # pooled, as its interval (the per-task average when tasks have equal counts)
            ref = rate if ref is None else ref
            outcome = {(r["task"], r["seed"]): r["success"] for r in rs}
            ref_ok = outcome if ref_ok is None else ref_ok
            lost, gained, p_value = paired_change(ref_ok, outcome)
            wins = [r["sim_s"] for r in rs if r["success"]]
            rows.append({"method": m, "run": label, "setting": setting(rs), "successes": ok, "rollouts": len(rs),
                         "per_task": {t: f"{sum(v)}/{len(v)}" for t, v in per_task.items()},
                         "success_rate": rate, "success_ci95": wilson_interval(ok, len(rs)),
                         "delta_vs_first": rate - ref, "lost_vs_first": lost, "gained_vs_first": gained,
                         "paired_p_vs_first": p_value,
                         "median_sim_s": float(np.median([r["sim_s"] for r in rs])),
                         "median_sim_s_successes": float(np.median(wins)) if wins else None,
                         "per_task_median_sim_s_successes": {
                             t: float(np.median(w)) if (w := [r["sim_s"] for r in rs if r["task"] == t and r["success"]])
                             else None for t in tasks}})
    return {"runs": list(runs), "compared_rollouts": len(keys), "rows": rows}


def markdown(summary: dict) -> str:
    rows = summary["rows"]
    tasks = sorted({t for r in rows for t in r["per_task"]})
    first = summary["runs"][0]
    head = ["method", "run", "execution"] + tasks + ["average (95% CI)", f"vs {first}", "lost / gained (paired p)",
                                                    "median episode s",
                                                    "median s of successes"]
    lines = ["Each method on the (task, seed) rollouts that every run has (the cells count them); "
             "success and its 95% Wilson interval pooled over the tasks; lost / gained: seeds that succeeded in the "
             f"first run ({first}) and failed here, and the reverse, with the exact McNemar p-value of that split; "
             "episode time is simulated (a timeout counts at the limit).",
             "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [r["method"], r["run"], r["setting"]] + [r["per_task"].get(t, "-") for t in tasks]
        cells.append(f"{_pct(r['success_rate'])} {_ci(r['success_ci95'])}")
        cells.append("-" if r["run"] == first else f"{100 * r['delta_vs_first']:+.0f} pts")
        cells.append("-" if r["run"] == first else
                     f"{r['lost_vs_first']} / {r['gained_vs_first']} (p = {r['paired_p_vs_first']:.2g})")
        cells.append(f"{r['median_sim_s']:.1f}")
        cells.append("-" if r["median_sim_s_successes"] is None else f"{r['median_sim_s_successes']:.1f}")
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "Median simulated seconds of the successful rollouts, per task (how much the pauses or the "
              "older observations slow a success down):", "",
              "| method | run | " + " | ".join(tasks) + " |", "|" + "---|" * (2 + len(tasks))]
    for r in rows:
        times = r.get("per_task_median_sim_s_successes", {})
        lines.append(f"| {r['method']} | {r['run']} | " + " | ".join(
            "-" if times.get(t) is None else f"{times[t]:.1f}" for t in tasks) + " |")
    return "\n".join(lines) + "\n"


def plot_runs(summary: dict, out: Path) -> bool:
    from rwam_drake.io import pyplot, save_figure
    plt = pyplot()
    if plt is None:
        return False
    rows, labels = summary["rows"], summary["runs"]
    methods = list(dict.fromkeys(r["method"] for r in rows))
    width = 0.8 / len(labels)
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.6))
    for j, label in enumerate(labels):
        got = {r["method"]: r for r in rows if r["run"] == label}
        xs = [i + (j - (len(labels) - 1) / 2) * width for i, m in enumerate(methods) if m in got]
        rs = [got[m] for m in methods if m in got]
        err = [[100 * (r["success_rate"] - r["success_ci95"][0]) for r in rs],
               [100 * (r["success_ci95"][1] - r["success_rate"]) for r in rs]]
        a.bar(xs, [100 * r["success_rate"] for r in rs], width, yerr=err, capsize=2, label=label)
        b.bar(xs, [r["median_sim_s"] for r in rs], width, label=label)
    for ax, ylabel in ((a, "average success [%] (95% CI)"), (b, "median episode time [simulated s]")):
        ax.set_xticks(range(len(methods)), methods); ax.set_ylabel(ylabel); ax.grid(axis="y", alpha=0.3)
    a.set_ylim(0, 100); b.legend(fontsize=7)
    fig.suptitle("Execution settings compared on the same evaluation seeds", fontsize=9)
    fig.tight_layout()
    save_figure(fig, out)
    return True


def main(argv=None) -> int:
    from rwam_drake.io import write_report
    from rwam_drake.evaluation import EXPERT
    from rwam_drake.wam.config import METHODS
    p = argparse.ArgumentParser(prog="python -m rwam_drake.experiments.compare", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--run", type=run_arg, action="append", required=True, metavar="LABEL=DIR",
                   help="an evaluate --out directory, repeatable; the first is the reference")
    p.add_argument("--methods", default=",".join(METHODS), help=f"comma-separated (default {','.join(METHODS)})")
    p.add_argument("--out", required=True)
    args = p.parse_args(argv)
    runs = dict(args.run)
    if len(runs) != len(args.run):
        p.error("--run: each LABEL must be given once")
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    known = (*METHODS, EXPERT)  # what evaluate runs
    if not methods:
        p.error(f"--methods: none given; choose from {','.join(known)}")
    if set(methods) - set(known):
        p.error(f"--methods: unknown method(s) {sorted(set(methods) - set(known))}; choose from {','.join(known)}")
    records = {}
    for label, path in runs.items():
        if not (Path(path) / "rollouts").is_dir():
            p.error(f"--run {label}={path}: not an evaluate output ({Path(path) / 'rollouts'} missing)")
        records[label] = load_records(Path(path))
    try:
        summary = summarize_runs(records, methods)
    except ValueError as e:
        p.error(f"--run: {e}")
    if not summary["rows"]:
        p.error(f"no (method, task, seed) rollout of {methods} is in every run")
    absent = [m for m in methods if not any(row["method"] == m for row in summary["rows"])]
    if absent:
        p.error(f"--methods: no rollout of {absent} is in every run (drop it, or evaluate it in each run)")
    summary["dirs"] = runs
    write_report(args.out, "compare", summary, markdown(summary), plot_runs, "compare")
    return 0


if __name__ == "__main__":
    sys.exit(main())
