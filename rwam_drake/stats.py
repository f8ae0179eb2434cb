"""The statistics of closed-loop evaluations: success with its Wilson interval, the paired exact McNemar
test of two runs on the same seeds, and the per-method summary of rollout records that ``evaluate``,
``ablate``, ``ablate_window`` and ``compare`` report. Plain functions of plain records (dicts, as
``rwam_drake.evaluation.rollout`` writes them): no Drake, no torch."""
from __future__ import annotations

import math

import numpy as np

__all__ = ["wilson_interval", "mcnemar_p", "paired_change", "summarize", "evaluation_row", "replan_latencies",
           "failure_progress", "median", "pct", "ci", "slope_se", "slopes_se"]


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a success rate (95% by default): sound at 0/n and n/n too."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * ((p * (1 - p) / n + z * z / (4 * n * n)) ** 0.5) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def mcnemar_p(lost: int, gained: int) -> float:
    """Two-sided exact McNemar p-value: how likely a split this uneven of the rollouts that changed outcome
    (same seeds, success in one run only) is if neither run is better."""
    n = lost + gained
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, k) for k in range(min(lost, gained) + 1)) / 2 ** n
    return min(1.0, 2 * tail)


def paired_change(reference: dict, outcome: dict) -> tuple[int, int, float]:
    """(lost, gained, McNemar p) of ``outcome`` against ``reference``, both {(task, seed): success}, on the
    seeds both have."""
    both = [k for k in outcome if k in reference]
    lost = sum(reference[k] and not outcome[k] for k in both)
    gained = sum(outcome[k] and not reference[k] for k in both)
    return lost, gained, mcnemar_p(lost, gained)


def slope_se(x, y) -> tuple[float | None, float | None]:
    """The least-squares slope of ``y`` on ``x`` (both centred here) and its standard error from the residual
    scatter (None with 2 points); (None, None) where ``x`` does not spread."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    dx, dy = x - x.mean(), y - y.mean()
    denom = float(dx @ dx)
    if denom < 1e-8:
        return None, None
    slope = float(dx @ dy / denom)
    resid = dy - slope * dx
    n = len(dx)
    return slope, (float(np.sqrt(resid @ resid / (n - 2) / denom)) if n > 2 else None)


def slopes_se(xs, y) -> list[tuple[float, float]]:
    """The least-squares slopes of ``y`` on several regressors at once (each a sequence as long as ``y``; an
    intercept is fitted too) with their standard errors: [(slope, se), ...] in the order of ``xs``. Unlike
    one ``slope_se`` per regressor, a share of ``y`` that follows one regressor does not leak into another's
    slope through their chance correlation."""
    X = np.column_stack([np.ones(len(y))] + [np.asarray(x, float) for x in xs])
    y = np.asarray(y, float)
    if len(y) <= X.shape[1]:
        raise ValueError(f"slopes_se: {len(y)} points for {X.shape[1]} coefficients")
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    resid = y - X @ coef
    cov = resid @ resid / (len(y) - X.shape[1]) * np.linalg.pinv(X.T @ X)
    return [(float(coef[i]), float(np.sqrt(cov[i, i]))) for i in range(1, X.shape[1])]


def median(values):
    """The median of the values that are not None (None when there are none)."""
    vals = [v for v in values if v is not None]
    return float(np.median(vals)) if vals else None


def pct(x) -> str:
    return f"{100 * x:.0f}%"


def ci(interval) -> str:
    return f"[{100 * interval[0]:.0f}, {100 * interval[1]:.0f}]"


def replan_latencies(records: list[dict], method: str) -> tuple[list[float], list[float]]:
    """A method's replanning compute times [ms]: (first cycle of each rollout, every later cycle)."""
    rs = [r["replan_compute_ms"] for r in records if r["method"] == method and r["replan_compute_ms"]]
    return [x[0] for x in rs], [v for x in rs for v in x[1:]]


def failure_progress(records: list[dict]) -> dict:
    """How far the failed rollouts got (``Task.progress``): per key, counts of each value for whole
    numbers and flags, the median for measurements."""
    failed = [r.get("progress") or {} for r in records if not r["success"]]
    out = {}
    for key in sorted({k for p in failed for k in p}):
        vals = [p[key] for p in failed if key in p]
        if all(isinstance(v, (bool, int)) for v in vals):
            out[key] = {str(v): vals.count(v) for v in sorted(set(vals))}
        else:
            out[key] = {"median": float(np.median(vals))}
    return out


def _task_summary(rs: list[dict]) -> dict:
    ok = sum(r["success"] for r in rs)
    lat = [x for r in rs for x in r["replan_compute_ms"][1:]]  # steady state: without the first cycle
    return {"successes": ok, "rollouts": len(rs), "success_rate": ok / len(rs),
            "success_ci95": wilson_interval(ok, len(rs)),
            "end_reasons": {k: sum(r["end_reason"] == k for r in rs) for k in sorted({r["end_reason"] for r in rs})},
            "failure_progress": failure_progress(rs),
            "median_sim_s": float(np.median([r["sim_s"] for r in rs])),
            "median_replan_ms": float(np.median(lat)) if lat else None}


def summarize(records: list[dict], methods, tasks) -> dict:
    """Per method: per task success (with its interval), end reasons and how far failures got; on average
    the success rate, its pooled interval, the median replanning latencies, real-time factor and length."""
    out = {}
    for m in methods:
        per_task = {t: _task_summary(rs) for t in tasks
                    if (rs := [r for r in records if r["method"] == m and r["task"] == t])}
        rates = [v["success_rate"] for v in per_task.values()]
        first, steady = replan_latencies(records, m)
        n_all = sum(v["rollouts"] for v in per_task.values())
        mine = [r for r in records if r["method"] == m]
        out[m] = {"tasks": per_task, "average_success_rate": float(np.mean(rates)) if rates else None,
                  # pooled over tasks (equal rollouts per task, so it brackets the average)
                  "average_success_ci95": wilson_interval(sum(v["successes"] for v in per_task.values()), n_all),
                  "median_steady_replan_ms": median(steady), "median_init_replan_ms": median(first),
                  "median_realtime_factor": median([r.get("realtime_factor") for r in mine]),
                  "median_sim_s": median([r["sim_s"] for r in mine])}
    return out


def evaluation_row(results: dict, method: str = "rolling") -> dict:
    """One method's headline figures from an evaluation's results (``Summary.to_json()``): success per
    task and on average (with the pooled Wilson interval), rollouts, and the median replanning latencies."""
    s = results["summary"][method]
    return {"success_rate": s["average_success_rate"], "success_ci95": s["average_success_ci95"],
            "successes": sum(v["successes"] for v in s["tasks"].values()),
            "rollouts": sum(v["rollouts"] for v in s["tasks"].values()),
            "per_task": {t: v["success_rate"] for t, v in s["tasks"].items()},
            "median_steady_replan_ms": s["median_steady_replan_ms"],
            "median_init_replan_ms": s["median_init_replan_ms"]}
