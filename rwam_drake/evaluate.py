"""Closed-loop success of learned policies on the evaluation seeds:
``python -m rwam_drake.evaluate --tasks all --methods rolling --rollouts 20 --workers 2 [--checkpoint DIR] --out DIR``.

Rollout r of a task runs evaluation seed r (``rwam_drake.dataset.EVAL_SEEDS``, never collected). Each
rollout's record (seed, success, end reason, simulated and wall seconds, replanning latencies) is written
atomically to ``DIR/rollouts/`` as it finishes, so a rerun resumes (one asking other settings, such as another
``--noise-scale`` or ``--window``, is refused rather than mixed in). At the end ``DIR/results.json`` and
``DIR/results.md`` hold the success rate per task and on average (with Wilson 95% intervals), the end
reasons, and a table in the shape of the paper's G1 table: success per task and on average for each method
beside its median steady-state replanning latency, its denoiser evaluations and analytic FLOPs per cycle
(with both as ratios over Rolling-WAM's) and its episodes' real-time factor and median simulated length,
captioned with the machine (and with what the robot waited for, in a latency-aware run);
``DIR/latency.png`` shows each method's replanning latency, the initialization cycle against the steady
ones. ``--video N`` keeps the head-camera video of the first N failures of each task (``DIR/videos/``),
``--video-failures`` of every failure.

``--window-sweep 1-8`` adds the paper's window-size ablation for Rolling-WAM (``rwam_drake.ablate_window``):
its checkpoint at every W, with N = W floor(16 / W) steps per chunk (the paper's rule; ``--window-budget``)
and the same latency settings,
``--window-rollouts`` rollouts per task and W (default 3; each point is a whole evaluation, so this multiplies
the cost), into ``DIR/window_sweep/W{W}/``; ``DIR/window_ablation.png`` plots success and latency against W.

``--latency`` makes execution latency-aware: ``measured`` (each chunk takes effect after its own compute
time), a fixed number of milliseconds, or ``paper``: each method's A100 latency from the paper's G1 table
(rolling 215 ms, joint 978 ms, fast 548 ms), which shows what those pauses do to success and episode time.

``--methods`` takes the learned methods (rolling, joint, fast) and ``expert`` (the scripted expert, the
reference row of the table: no checkpoint, no replanning).

``--checkpoint`` is a run directory (``rwam_drake.train``) for a single method, or METHOD=DIR once per
method; the default is the shipped ``weights/policy``. ``--untrained`` evaluates randomly initialised
policies (a baseline for the pipeline, never a default)."""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import rwam_drake  # noqa: F401
from rwam_drake.cli import add_async_arg, add_threads_arg, add_window_args, add_time_step_arg, latency_ms, positive_int, run_jobs, set_threads, window_set


def rollout(out: str, method: str, task: str, seed: int, policy: dict, video: bool, time_step_s: float,
            threads: int) -> dict:
    """One closed-loop episode; its record is written to ``out/rollouts/`` (and its video if asked).
    ``policy``: the ``PolicyConfig`` fields of a learned method (checkpoint, untrained, latency_ms, ...), a
    plain dict so that it pickles to a worker; empty for the expert."""
    from rwam_drake.episode import run_episode
    from rwam_drake.io import atomic_write_json
    from rwam_drake.scenario import PolicyConfig, Scenario, WorldConfig
    from rwam_drake.systems.camera import write_mp4
    set_threads(threads)
    cfg = PolicyConfig(**policy)
    scenario = Scenario(task=task, seed=seed, commander=method, policy=cfg,
                        world=WorldConfig(keep_frames=video, time_step_s=time_step_s))
    ep = run_episode(scenario, progress=False)
    r = ep.result
    rec = {"method": method, "task": task, "seed": seed, "success": r.success, "end_reason": r.reason,
           "sim_s": r.sim_s, "wall_s": round(r.wall_s, 2), "realtime_factor": round(r.realtime_factor, 3),
           "replan_compute_ms": ep.digests.get("replan_compute_ms", []), "checkpoint": cfg.checkpoint,
           "untrained": cfg.untrained, "latency_ms": cfg.latency_ms, "asynchronous": cfg.asynchronous,
           "align_async": cfg.align_async,
           "sim_error": r.sim_error, "progress": ep.world.task.progress(r.final_object_poses),
           "settings": run_settings(policy, time_step_s)}
    if ep.world.policy is not None:  # the window and steps it sampled with (the checkpoint's or overridden)
        sampler = ep.world.policy.runtime.sampler
        rec.update(window=sampler.W, num_steps=sampler.N, noise_scale=sampler.noise_scale)
    if video and not r.success:
        write_mp4(Path(out) / "videos" / f"{method}_{task}_seed{seed:03d}.mp4", ep.world.recorder.frames(ep.context))
    atomic_write_json(Path(out) / "rollouts" / f"{method}_{task}_seed{seed:03d}.json", rec)
    return rec


EXPERT = "expert"
PAPER_LATENCY_MS = {"rolling": 215.0, "joint": 978.0, "fast": 548.0}  # the paper's G1 table (A100)
SETTINGS_DEFAULTS = {"noise_scale": 1.0, "align_async": False}  # what records from before a field was kept ran with


def run_settings(policy: dict, time_step_s: float) -> dict:
    """The settings a rollout ran under, as asked (a checkpoint path made absolute): a rerun into the same
    ``--out`` must ask the same, or it would mix records of different runs."""
    out = dict(policy, time_step_s=float(time_step_s))
    if out.get("checkpoint") is not None:
        out["checkpoint"] = str(Path(out["checkpoint"]).resolve())
    return out


def mismatched_setting(record: dict, asked: dict):
    """The first setting in which a stored rollout record differs from ``asked`` (``run_settings``), as
    (field, recorded, asked), or None. Records from before ``settings`` was kept are checked on the fields
    they carry that a run asks (not their window and steps: those are the resolved ones, not the asked)."""
    have = record.get("settings")
    fields = set(have or {}) | set(asked)
    if have is None:
        have = {k: record.get(k, SETTINGS_DEFAULTS.get(k)) for k in asked}
        fields = {k for k in asked if k in record or k in SETTINGS_DEFAULTS} - {"window", "num_steps"}
        if have.get("checkpoint") is not None:
            have["checkpoint"] = str(Path(have["checkpoint"]).resolve())
    for field in sorted(fields):
        was, now = have.get(field, SETTINGS_DEFAULTS.get(field)), asked.get(field, SETTINGS_DEFAULTS.get(field))
        if was != now:
            return field, was, now
    return None


def evaluation_latency(text: str):
    """--latency: none, measured, milliseconds, or ``paper`` (``PAPER_LATENCY_MS`` per method)."""
    if text.strip().lower() == "paper":
        return "paper"
    return latency_ms(text)


def replan_latencies(records: list[dict], method: str) -> tuple[list[float], list[float]]:
    """A method's replanning compute times [ms]: (first cycle of each rollout, every later cycle)."""
    rs = [r["replan_compute_ms"] for r in records if r["method"] == method and r["replan_compute_ms"]]
    return [x[0] for x in rs], [v for x in rs for v in x[1:]]


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a success rate (95% by default): sound at 0/n and n/n too."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * ((p * (1 - p) / n + z * z / (4 * n * n)) ** 0.5) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def denoiser_evals(checkpoint, window: int | None = None, num_steps: int | None = None) -> dict | None:
    """Denoiser evaluations per cycle of a checkpoint's method: {"init", "steady"} (None: no checkpoint),
    at its own W and N or at those given (``--window``, ``--num-steps``: ``WamPolicy``'s rule)."""
    if checkpoint is None:
        return None
    from rwam_drake.wam.schedule import steps_for_window, steps_per_cycle
    cfg = json.loads((Path(checkpoint) / "config.json").read_text())["config"]
    N, W = int(cfg["num_steps"]), int(cfg["window"])
    if window is not None:
        W, N = window, steps_for_window(window, N) if num_steps is None else num_steps
    elif num_steps is not None:
        N = num_steps
    if cfg["method"] == "rolling":
        return {"init": steps_per_cycle(N, W, "init"), "steady": steps_per_cycle(N, W, "rolling")}
    return {"init": N, "steady": N}


def cycle_flops(checkpoint, window: int | None = None, num_steps: int | None = None) -> int | None:
    """Analytic FLOPs of one steady replanning cycle (``bench.flops_per_cycle``) at the W and N sampled
    (``denoiser_evals``' rule); None without a checkpoint."""
    if checkpoint is None:
        return None
    from rwam_drake.bench import flops_per_cycle
    from rwam_drake.wam.config import WamConfig
    cfg = WamConfig.from_dict(json.loads((Path(checkpoint) / "config.json").read_text())["config"])
    evals = denoiser_evals(checkpoint, window, num_steps)
    W = (window or cfg.window) if cfg.method == "rolling" else 1
    return flops_per_cycle(cfg, cfg.method, W, evals["init"])[1]


def machine() -> str:
    """The CPU this evaluation ran on and its core count, for the table's caption."""
    import os
    from rwam_drake.bench import cpu_name
    return f"{cpu_name()}, {os.cpu_count()} cores"


def failure_progress(records: list[dict]) -> dict:
    """How far the failed rollouts got (``Task.progress``): per key, counts of each value for whole
    numbers and flags, the median for measurements. Records from before progress was kept count as none."""
    import numpy as np
    failed = [r.get("progress") or {} for r in records if not r["success"]]
    out = {}
    for key in sorted({k for p in failed for k in p}):
        vals = [p[key] for p in failed if key in p]
        if all(isinstance(v, (bool, int)) for v in vals):
            out[key] = {str(v): vals.count(v) for v in sorted(set(vals))}
        else:
            out[key] = {"median": float(np.median(vals))}
    return out


def summarize(records: list[dict], methods, tasks) -> dict:
    import numpy as np
    out = {}
    for m in methods:
        per_task = {}
        for t in tasks:
            rs = [r for r in records if r["method"] == m and r["task"] == t]
            if not rs:
                continue
            lat = [x for r in rs for x in r["replan_compute_ms"][1:]]  # steady state: without the first cycle
            per_task[t] = {"successes": sum(r["success"] for r in rs), "rollouts": len(rs),
                           "success_rate": sum(r["success"] for r in rs) / len(rs),
                           "success_ci95": wilson_interval(sum(r["success"] for r in rs), len(rs)),
                           "end_reasons": {k: sum(r["end_reason"] == k for r in rs) for k in sorted({r["end_reason"] for r in rs})},
                           "failure_progress": failure_progress(rs),
                           "median_sim_s": float(np.median([r["sim_s"] for r in rs])),
                           "median_replan_ms": float(np.median(lat)) if lat else None}
        rates = [v["success_rate"] for v in per_task.values()]
        first, steady = replan_latencies(records, m)
        n_all = sum(v["rollouts"] for v in per_task.values())
        out[m] = {"tasks": per_task, "average_success_rate": float(np.mean(rates)) if rates else None,
                  # pooled over tasks (equal rollouts per task, so it brackets the average)
                  "average_success_ci95": wilson_interval(sum(v["successes"] for v in per_task.values()), n_all),
                  "median_steady_replan_ms": float(np.median(steady)) if steady else None,
                  "median_init_replan_ms": float(np.median(first)) if first else None,
                  "median_realtime_factor": _median([r.get("realtime_factor") for r in records if r["method"] == m]),
                  "median_sim_s": _median([r["sim_s"] for r in records if r["method"] == m])}
    return out


def _median(values):
    import numpy as np
    vals = [v for v in values if v is not None]
    return float(np.median(vals)) if vals else None


def _pct(x) -> str:
    return f"{100 * x:.0f}%"


def _ci(ci) -> str:
    return f"[{100 * ci[0]:.0f}, {100 * ci[1]:.0f}]"


def markdown(summary: dict) -> str:
    lines = ["| method | task | success | rate (95% CI) | end reasons | median replan ms |", "|---|---|---|---|---|---|"]
    for m, s in summary.items():
        for t, v in s["tasks"].items():
            reasons = ", ".join(f"{k} {n}" for k, n in v["end_reasons"].items())
            lat = "-" if v["median_replan_ms"] is None else f"{v['median_replan_ms']:.1f}"
            lines.append(f"| {m} | {t} | {v['successes']}/{v['rollouts']} | {_pct(v['success_rate'])} {_ci(v['success_ci95'])} "
                         f"| {reasons} | {lat} |")
        if s["average_success_rate"] is not None:
            lines.append(f"| {m} | **average** | | **{_pct(s['average_success_rate'])}** {_ci(s['average_success_ci95'])} | | |")
    got = [(m, t, v["failure_progress"]) for m, s in summary.items() for t, v in s["tasks"].items() if v.get("failure_progress")]
    if got:
        lines += ["", "How far the failed rollouts got (`Task.progress` at the end):", "",
                  "| method | task | progress of the failures |", "|---|---|---|"]
        def counts(c: dict) -> str:
            return f"median {c['median']:g}" if "median" in c else ", ".join(f"{v} x{n}" for v, n in c.items())
        for m, t, fp in got:
            lines.append(f"| {m} | {t} | " + "; ".join(f"{k}: {counts(c)}" for k, c in fp.items()) + " |")
    return "\n".join(lines) + "\n"


def paper_table(summary: dict, evals: dict, flops: dict | None = None, caption: str = "") -> str:
    """Methods as rows, tasks as columns (the paper's G1 table), with latency and denoiser evaluations;
    beside them each method's latency and analytic FLOPs per steady cycle over Rolling-WAM's (when it is in
    the table), and the median real-time factor and simulated length of its episodes."""
    flops = flops or {}
    tasks = sorted({t for s in summary.values() for t in s["tasks"]})
    head = ["method"] + tasks + ["average (95% CI)", "steady replan ms (median)", "init cycle ms", "denoiser evals / cycle",
                                 "MFLOP / cycle", "latency / rolling", "FLOPs / rolling", "real-time factor",
                                 "median episode s"]
    lines = ([caption, ""] if caption else []) + ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    ref = summary.get("rolling", {}).get("median_steady_replan_ms")
    ref_flops = flops.get("rolling")
    fmt = lambda v, f: "-" if v is None else format(v, f)  # noqa: E731
    for m, s in summary.items():
        cells = [m] + [_pct(s["tasks"][t]["success_rate"]) if t in s["tasks"] else "-" for t in tasks]
        cells.append(f"{_pct(s['average_success_rate'])} {_ci(s['average_success_ci95'])}")
        cells += [fmt(s["median_steady_replan_ms"], ".1f"), fmt(s["median_init_replan_ms"], ".1f")]
        e = evals.get(m)
        cells.append("-" if e is None else (f"{e['steady']} ({e['init']} at start)" if e["init"] != e["steady"] else str(e["steady"])))
        f = flops.get(m)
        cells.append(fmt(None if f is None else f / 1e6, ".1f"))
        lat = s["median_steady_replan_ms"]
        cells.append(fmt(lat / ref if lat and ref else None, ".2f") + ("x" if lat and ref else ""))
        cells.append(fmt(f / ref_flops if f and ref_flops else None, ".2f") + ("x" if f and ref_flops else ""))
        cells.append(fmt(s.get("median_realtime_factor"), ".2f"))
        cells.append(fmt(s.get("median_sim_s"), ".1f"))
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


def _checkpoints(p, values: list[str], methods: list[str], untrained: bool) -> dict:
    from rwam_drake.cli import shipped_checkpoint
    if untrained:
        if values:
            p.error("--untrained and --checkpoint exclude each other")
        return {m: None for m in methods}
    methods = [m for m in methods if m != EXPERT]
    named = dict(v.split("=", 1) for v in values if "=" in v)
    plain = [v for v in values if "=" not in v]
    if plain and (len(plain) > 1 or len(methods) > 1):
        p.error("with several methods, give --checkpoint METHOD=DIR for each")
    out = {}
    for m in methods:
        path = named.get(m) or (plain[0] if plain else None)
        if path is None:
            path = shipped_checkpoint(p, m)
        if not (Path(path) / "config.json").is_file():
            p.error(f"--checkpoint {path!r}: not a checkpoint directory (config.json missing)")
        out[m] = path
    return out  # the expert has none


def main(argv=None) -> int:
    from rwam_drake import dataset
    from rwam_drake.io import atomic_write_json, atomic_write_text, progress_bar
    from rwam_drake.tasks import TASKS
    from rwam_drake.wam.config import METHODS
    methods_ok = METHODS + (EXPERT,)
    p = argparse.ArgumentParser(prog="python -m rwam_drake.evaluate", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tasks", default="all", help=f"comma-separated tasks or 'all' ({', '.join(TASKS)})")
    p.add_argument("--methods", default="rolling", help=f"comma-separated, from {', '.join(methods_ok)}")
    p.add_argument("--rollouts", type=int, default=20, help="rollouts per task: evaluation seeds 0..N-1 (default 20)")
    p.add_argument("--checkpoint", action="append", default=[], help="DIR, or METHOD=DIR (repeatable)")
    p.add_argument("--untrained", action="store_true", help="randomly initialised policies (a pipeline baseline)")
    p.add_argument("--out", required=True)
    p.add_argument("--workers", type=positive_int, default=None, help="rollouts in fresh processes, this many at a time")
    p.add_argument("--video", type=int, default=0, metavar="N", help="keep videos of the first N failures per task")
    p.add_argument("--video-failures", action="store_true", help="keep a video of every failed rollout")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--latency", type=evaluation_latency, default=None, metavar="{none,measured,MS,paper}",
                   help="latency-aware execution: a new chunk takes effect after its compute time (measured), "
                        "a fixed time in ms, or each method's A100 latency in the paper (paper); default none")
    add_async_arg(p)
    add_window_args(p)
    p.add_argument("--window-sweep", type=window_set, default=None, metavar="W1-W2|W,W,...",
                   help="also run Rolling-WAM at each of these window sizes and plot success and latency "
                        "against W (DIR/window_ablation.png)")
    p.add_argument("--window-rollouts", type=positive_int, default=3, metavar="N",
                   help="rollouts per task and W for --window-sweep (default 3)")
    p.add_argument("--window-budget", type=positive_int, default=16, metavar="N",
                   help="--window-sweep's denoising-step budget: N = W floor(budget / W) (default 16, the paper's)")
    add_threads_arg(p)
    add_time_step_arg(p)
    args = p.parse_args(argv)
    tasks = list(TASKS) if args.tasks == "all" else [t.strip() for t in args.tasks.split(",") if t.strip()]
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    bad = [t for t in tasks if t not in TASKS] + [m for m in methods if m not in methods_ok]
    if bad:
        p.error(f"unknown task(s)/method(s) {bad}; tasks: {', '.join(TASKS)}; methods: {', '.join(methods_ok)}")
    if args.video_failures:
        args.video = args.rollouts
    if not 1 <= args.rollouts <= len(dataset.EVAL_SEEDS):
        p.error(f"--rollouts must lie in 1..{len(dataset.EVAL_SEEDS)}")
    if args.window_sweep and ("rolling" not in methods or args.untrained):
        p.error("--window-sweep is Rolling-WAM's ablation: it needs --methods with rolling and a trained checkpoint")
    if args.window_sweep and (args.window or args.num_steps):
        p.error("--window-sweep sets W and N at every point: drop --window / --num-steps")
    ckpts = _checkpoints(p, args.checkpoint, methods, args.untrained)
    out = Path(args.out)
    (out / "rollouts").mkdir(parents=True, exist_ok=True)
    seeds = list(dataset.EVAL_SEEDS)[:args.rollouts]
    plan = [(m, t, s) for m in methods for t in tasks for s in seeds]
    path = lambda m, t, s: out / "rollouts" / f"{m}_{t}_seed{s:03d}.json"  # noqa: E731
    step_s = args.time_step_ms / 1000

    def job_args(m, t, s):
        policy = {}
        if m != EXPERT:
            lat = PAPER_LATENCY_MS.get(m) if args.latency == "paper" else args.latency
            policy = {"checkpoint": ckpts.get(m), "untrained": args.untrained, "latency_ms": lat,
                      "asynchronous": args.asynchronous and lat is not None,
                      "align_async": args.align_async and lat is not None, "window": args.window,
                      "num_steps": args.num_steps, "noise_scale": args.noise_scale}
        return (str(out), m, t, s, policy, args.video > 0, step_s, args.threads)

    todo = [job for job in plan if not path(*job).exists()]
    for job in plan:  # a resumed evaluation must be the same evaluation
        if path(*job).exists():
            bad = mismatched_setting(json.loads(path(*job).read_text()), run_settings(job_args(*job)[4], step_s))
            if bad:
                p.error(f"{path(*job)} was run with {bad[0]}={bad[1]!r}, this run asks {bad[0]}={bad[2]!r}: "
                        f"give another --out, or the same settings to resume")
    print(f"[evaluate] {len(plan)} rollouts ({len(plan) - len(todo)} already done) -> {out}", flush=True)
    bar = progress_bar(not args.no_progress, total=len(todo), unit="rollout", desc="evaluate")
    t0 = time.perf_counter()

    def report(rec):
        bar.update(1)
        bar.write(f"[evaluate] {rec['method']} {rec['task']} seed {rec['seed']}: success={rec['success']} "
                  f"reason={rec['end_reason']} sim_s={rec['sim_s']:.1f} wall_s={rec['wall_s']:.0f}")
        sys.stdout.flush()

    run_jobs(rollout, [job_args(*job) for job in todo], args.workers, report)
    bar.close()
    records = [json.loads(path(*job).read_text()) for job in plan]
    for m in methods:  # keep the videos of the first N failures (in seed order) of each task
        for t in tasks:
            failed = [r["seed"] for r in records if (r["method"], r["task"]) == (m, t) and not r["success"]]
            for s in failed[args.video:]:
                (out / "videos" / f"{m}_{t}_seed{s:03d}.mp4").unlink(missing_ok=True)
    summary = summarize(records, methods, tasks)
    evals = {m: denoiser_evals(ckpts.get(m), args.window, args.num_steps) for m in methods}
    flops = {m: cycle_flops(ckpts.get(m), args.window, args.num_steps) for m in methods}
    workers = args.workers or 1
    where = (f"Ran on {machine()}, {workers} worker{'s' if workers > 1 else ''} of {args.threads or 1} torch thread(s); "
             f"latency is each cycle's compute (ms), FLOPs are analytic (`bench.flops_per_cycle`)."
             + execution_caption(args.latency, args.asynchronous, args.align_async))
    atomic_write_json(out / "results.json", {"rollouts_per_task": args.rollouts, "seeds": seeds, "checkpoints": ckpts,
                                             "untrained": args.untrained, "latency_ms": args.latency,
                                             "asynchronous": args.asynchronous, "align_async": args.align_async,
                                             "window": args.window,
                                             "num_steps": args.num_steps, "noise_scale": args.noise_scale,
                                             "denoiser_evals_per_cycle": evals, "flops_per_cycle": flops,
                                             "machine": where, "summary": summary, "rollouts": records})
    table = markdown(summary)
    atomic_write_text(out / "results.md", table + "\n" + paper_table(summary, evals, flops, where))
    plot_latency(records, methods, out / "latency.png")
    print(table + f"[evaluate] {len(todo)} rollouts in {time.perf_counter() - t0:.0f} s", flush=True)
    if args.window_sweep:
        return window_sweep(args, ckpts["rolling"], tasks, out)
    return 0


def execution_caption(latency, asynchronous: bool, aligned: bool = False) -> str:
    """What the robot waited for in a latency-aware evaluation, in words (empty when it waited for nothing)."""
    if latency is None:
        return ""
    if latency == "paper":
        what = "each method's A100 latency in the paper (" + ", ".join(f"{m} {ms:g} ms" for m, ms in PAPER_LATENCY_MS.items()) + ")"
    else:
        what = "its own measured compute time" if latency == "measured" else f"{latency:g} ms"
    how = ("asynchronous: each cycle starts early so that its chunk is ready when the current one is used up" if asynchronous
           else "blocking: the robot holds its last command until the chunk is ready")
    how += "; each such chunk starts at the action meant for its moment (--async-align)" if aligned else ""
    return f" Execution is latency-aware: each chunk takes effect after {what}; {how}."


def window_sweep(args, checkpoint: str, tasks: list[str], out: Path) -> int:
    """``--window-sweep``: the window ablation with this evaluation's settings (``ablate_window.run_sweep``)."""
    from rwam_drake import ablate_window
    meta = json.loads((Path(checkpoint) / "config.json").read_text())
    same = ["--threads", str(args.threads), "--time-step-ms", str(args.time_step_ms),
            "--noise-scale", str(args.noise_scale)]
    same += ["--workers", str(args.workers)] if args.workers else []
    same += ["--latency", str(args.latency)] if args.latency is not None else []
    same += ["--async"] if args.asynchronous else []
    same += ["--async-align"] if args.align_async else []
    same += ["--no-progress"] if args.no_progress else []
    summary = ablate_window.run_sweep(checkpoint, args.window_sweep, args.window_budget,
                                      out / "window_sweep", out, ",".join(tasks), args.window_rollouts,
                                      tuple(same), ablate_window.trained_windows(meta))
    return 0 if summary is not None else 1


if __name__ == "__main__":
    sys.exit(main())
