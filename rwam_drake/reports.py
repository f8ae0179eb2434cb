"""The tables and figures of an evaluation: the per-task table, the paper-shaped G1 table, the latency
plot and the window-sweep plot. Pure formatting of ``rwam_drake.stats`` summaries."""
from __future__ import annotations

from pathlib import Path

from rwam_drake.stats import ci, pct, replan_latencies

__all__ = ["eval_markdown", "paper_table", "plot_latency", "plot_sweep"]


def _progress_counts(c: dict) -> str:
    return f"median {c['median']:g}" if "median" in c else ", ".join(f"{v} x{n}" for v, n in c.items())


def eval_markdown(summary: dict) -> str:
    """Per method and task: successes, rate with its interval, end reasons, median replanning latency; then
    how far the failed rollouts got."""
    lines = ["| method | task | success | rate (95% CI) | end reasons | median replan ms |", "|---|---|---|---|---|---|"]
    for m, s in summary.items():
        for t, v in s["tasks"].items():
            reasons = ", ".join(f"{k} {n}" for k, n in v["end_reasons"].items())
            lat = "-" if v["median_replan_ms"] is None else f"{v['median_replan_ms']:.1f}"
            lines.append(f"| {m} | {t} | {v['successes']}/{v['rollouts']} | {pct(v['success_rate'])} "
                         f"{ci(v['success_ci95'])} | {reasons} | {lat} |")
        if s["average_success_rate"] is not None:
            lines.append(f"| {m} | **average** | | **{pct(s['average_success_rate'])}** "
                         f"{ci(s['average_success_ci95'])} | | |")
    got = [(m, t, v["failure_progress"]) for m, s in summary.items() for t, v in s["tasks"].items()
           if v.get("failure_progress")]
    if got:
        lines += ["", "How far the failed rollouts got (`Task.progress` at the end):", "",
                  "| method | task | progress of the failures |", "|---|---|---|"]
        for m, t, fp in got:
            lines.append(f"| {m} | {t} | " + "; ".join(f"{k}: {_progress_counts(c)}" for k, c in fp.items()) + " |")
    return "\n".join(lines) + "\n"


def _fmt(v, spec: str) -> str:
    return "-" if v is None else format(v, spec)


def _ratio(v, ref) -> str:
    return f"{v / ref:.2f}x" if v and ref else "-"


def paper_table(summary: dict, evals: dict, flops: dict | None = None, caption: str = "") -> str:
    """Methods as rows, tasks as columns (the paper's G1 table), with latency and denoiser evaluations;
    beside them each method's latency and analytic FLOPs per steady cycle over Rolling-WAM's (when it is in
    the table), and the median real-time factor and simulated length of its episodes."""
    flops = flops or {}
    tasks = sorted({t for s in summary.values() for t in s["tasks"]})
    head = ["method"] + tasks + ["average (95% CI)", "steady replan ms (median)", "init cycle ms",
                                 "denoiser evals / cycle", "MFLOP / cycle", "latency / rolling", "FLOPs / rolling",
                                 "real-time factor", "median episode s"]
    lines = ([caption, ""] if caption else []) + ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    ref = summary.get("rolling", {}).get("median_steady_replan_ms")
    ref_flops = flops.get("rolling")
    for m, s in summary.items():
        cells = [m] + [pct(s["tasks"][t]["success_rate"]) if t in s["tasks"] else "-" for t in tasks]
        cells.append(f"{pct(s['average_success_rate'])} {ci(s['average_success_ci95'])}")
        cells += [_fmt(s["median_steady_replan_ms"], ".1f"), _fmt(s["median_init_replan_ms"], ".1f")]
        e = evals.get(m)
        cells.append("-" if e is None else (f"{e['steady']} ({e['init']} at start)" if e["init"] != e["steady"]
                                            else str(e["steady"])))
        f = flops.get(m)
        cells.append(_fmt(None if f is None else f / 1e6, ".1f"))
        cells += [_ratio(s["median_steady_replan_ms"], ref), _ratio(f, ref_flops)]
        cells += [_fmt(s.get("median_realtime_factor"), ".2f"), _fmt(s.get("median_sim_s"), ".1f")]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot_latency(records: list[dict], methods, out: Path) -> bool:
    """Per method: the steady cycles' replanning latency (box) and the initialization cycle's (dots)."""
    from rwam_drake.io import pyplot, save_figure
    plt = pyplot()
    if plt is None:
        return False
    lat = {m: replan_latencies(records, m) for m in methods}
    learned = [m for m in methods if lat[m][0]]
    if not learned:
        return False
    fig, ax = plt.subplots(figsize=(1.6 + 1.4 * len(learned), 3.4))
    ax.boxplot([lat[m][1] or [float("nan")] for m in learned], showfliers=False)
    for i, m in enumerate(learned, 1):
        first = lat[m][0]
        ax.plot([i + 0.25] * len(first), first, "o", ms=3, alpha=0.5, color="C3", label="init cycle" if i == 1 else None)
    ax.set_xticks(range(1, len(learned) + 1), learned)
    ax.set_ylabel("replanning compute [ms]")
    ax.set_title("replanning latency: steady cycles (box) and the first cycle (dots)", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, out)
    return True


def plot_sweep(summary: dict, out: Path) -> bool:
    """Success (with its interval) and the median replanning latencies against the window size W."""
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


def plot_losses(log_path: Path, out: Path) -> bool:
    """A run's ``loss.png``: the video and action losses of ``train_log.jsonl`` over the steps (False without matplotlib)."""
    import json
    from rwam_drake.io import pyplot, save_figure
    plt = pyplot()
    if plt is None:
        return False
    rows = [json.loads(line) for line in log_path.read_text().splitlines() if line.strip()]
    fig, ax = plt.subplots(figsize=(6, 3.2))
    for key in ("loss_video", "loss_action"):
        if rows and key in rows[0]:
            ax.plot([r["step"] for r in rows], [r[key] for r in rows], label=key.replace("loss_", ""))
    ax.set_yscale("log"); ax.set_xlabel("step"); ax.set_ylabel("flow-matching loss"); ax.legend()
    ax.set_title(f"{out.parent.name}: training losses")
    fig.tight_layout()
    save_figure(fig, out)
    return True
