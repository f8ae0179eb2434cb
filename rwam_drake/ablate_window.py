"""Window-size ablation (paper Sec. IV-D): closed-loop success and replanning latency against W.

    python -m rwam_drake.ablate_window --checkpoint RUN --windows 1-8 [--tasks all] [--rollouts 5]
                                       [--workers 2] [--budget N] --out DIR

For every W it runs ``evaluate`` (same evaluation seeds, resumable) with ``--window W`` into ``DIR/W{W}``,
sampling N = W floor(budget / W) steps per chunk (the paper's rule; its budget, 16, is the default:
large enough that rounding stays small at every W). One model serves every W when it was trained with ``train --windows 1-8``; a model
trained at one W alone is run out of distribution elsewhere, and the summary says which W it was
trained with. Writes ``DIR/window_ablation.json`` and ``DIR/window_ablation.png`` (success with its 95%
interval, and the median steady replanning latency, against W).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from rwam_drake.cli import add_threads_arg, positive_int, window_set

PAPER_STEP_BUDGET = 16  # Sec. IV-D: N = W floor(16 / W) at every W


def summarize_sweep(out: Path, windows, budget: int | None) -> dict:
    from rwam_drake.ablate import evaluation_row
    rows = []
    for W in windows:
        res = json.loads((out / f"W{W}" / "results.json").read_text())
        rows.append({"W": W, "num_steps": res["rollouts"][0].get("num_steps") if res["rollouts"] else None,
                     **evaluation_row(res)})
    return {"budget": budget, "windows": rows}


def plot_sweep(summary: dict, out: Path) -> bool:
    from rwam_drake.io import pyplot, save_figure
    plt = pyplot()
    if plt is None:
        return False
    rows = summary["windows"]
    Ws = [r["W"] for r in rows]
    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.4))
    rate = [100 * r["success_rate"] for r in rows]
    err = [[100 * (r["success_rate"] - r["success_ci95"][0]) for r in rows],
           [100 * (r["success_ci95"][1] - r["success_rate"]) for r in rows]]
    a.errorbar(Ws, rate, yerr=err, marker="o", capsize=3)
    a.set_xlabel("window size W"); a.set_ylabel("average success [%] (95% CI)"); a.set_ylim(0, 100)
    b.plot(Ws, [r["median_steady_replan_ms"] for r in rows], marker="o", label="steady cycles")
    b.plot(Ws, [r["median_init_replan_ms"] for r in rows], marker="s", ls="--", label="first cycle")
    b.set_xlabel("window size W"); b.set_ylabel("replanning latency [ms] (median)"); b.legend()
    for ax in (a, b):
        ax.set_xticks(Ws); ax.grid(alpha=0.3)
    fig.suptitle(f"Rolling-WAM window sweep, {rows[0]['rollouts']} rollouts per W", fontsize=9)
    fig.tight_layout()
    save_figure(fig, out)
    return True


def run_sweep(checkpoint: str, windows, budget: int, runs: Path, out: Path, tasks: str = "all",
              rollouts: int = 5, evaluate_args: tuple[str, ...] = (), trained_windows=None) -> dict | None:
    """Evaluate ``checkpoint`` at every W in ``windows`` (into ``runs/W{W}``, resumable), sampling
    N = W floor(budget / W) steps per chunk, then write ``out/window_ablation.json`` and ``.png``.
    ``evaluate_args`` are passed to every evaluation (latency, workers, threads ...). None if one failed."""
    from rwam_drake import evaluate
    from rwam_drake.io import atomic_write_json
    from rwam_drake.wam.schedule import steps_for_window
    for W in windows:
        argv_w = ["--tasks", tasks, "--methods", "rolling", "--rollouts", str(rollouts), "--checkpoint", checkpoint,
                  "--window", str(W), "--num-steps", str(steps_for_window(W, budget)), "--out", str(runs / f"W{W}"),
                  *evaluate_args]
        print(f"[ablate_window] W={W}, N={steps_for_window(W, budget)}", flush=True)
        if evaluate.main(argv_w) != 0:
            return None
    summary = summarize_sweep(runs, windows, budget)
    summary.update(checkpoint=checkpoint, trained_windows=trained_windows)
    atomic_write_json(out / "window_ablation.json", summary)
    plotted = plot_sweep(summary, out / "window_ablation.png")
    for r in summary["windows"]:
        print(f"[ablate_window] W={r['W']} N={r['num_steps']}: success {100 * r['success_rate']:.0f}% "
              f"[{100 * r['success_ci95'][0]:.0f}, {100 * r['success_ci95'][1]:.0f}], steady replan "
              f"{r['median_steady_replan_ms']:.1f} ms", flush=True)
    print(f"[ablate_window] wrote {out}/window_ablation.json{', window_ablation.png' if plotted else ''}")
    return summary


def trained_windows(meta: dict) -> list[int]:
    """The windows a checkpoint was trained with (``train --windows``), else its one W."""
    return meta.get("extra", {}).get("train_windows") or [meta["config"]["window"]]


def main(argv=None) -> int:
    from rwam_drake.ablate import check_rolling
    p = argparse.ArgumentParser(prog="python -m rwam_drake.ablate_window", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", required=True, help="a rolling checkpoint (ideally trained with --windows)")
    p.add_argument("--windows", type=window_set, default=tuple(range(1, 9)), metavar="W1-W2|W,W,...")
    p.add_argument("--tasks", default="all")
    p.add_argument("--rollouts", type=positive_int, default=5, help="rollouts per task and W (default 5)")
    p.add_argument("--budget", type=positive_int, default=PAPER_STEP_BUDGET,
                   help=f"denoising-step budget: N = W floor(budget / W) (default {PAPER_STEP_BUDGET}, the paper's)")
    p.add_argument("--workers", type=positive_int, default=None)
    p.add_argument("--out", required=True)
    p.add_argument("--no-progress", action="store_true")
    add_threads_arg(p)
    args = p.parse_args(argv)
    meta = check_rolling(p, f"--checkpoint {args.checkpoint}", args.checkpoint)
    extra = ["--threads", str(args.threads)] + (["--workers", str(args.workers)] if args.workers else []) \
        + (["--no-progress"] if args.no_progress else [])
    out = Path(args.out)
    summary = run_sweep(args.checkpoint, args.windows, args.budget, out, out,
                        args.tasks, args.rollouts, tuple(extra), trained_windows(meta))
    return 0 if summary is not None else 1


if __name__ == "__main__":
    sys.exit(main())
