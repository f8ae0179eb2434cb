"""Steady-state replanning latency of Rolling-WAM vs Joint-WAM vs Fast-WAM (paper Sec. IV "Inference Efficiency").

    python -m rwam_drake.experiments.bench [--json out.json] [--cycles 20] [--threads N] [--tiny | --checkpoint RUN]
                               [--sweep-windows 1-8] [--plot latency_vs_window.png]

A cycle is one ``WindowSampler.next_chunk`` call: observation/text/state encoding (once per cycle, cached
K/V) plus the cycle's denoising steps. Initialization cycles and warm-up cycles are excluded. The methods
are interleaved cycle by cycle (in a rotating order) so machine noise hits all of them alike. The window
sweep follows the paper: W = 1..8 with N = W * floor(16 / W) for every method; Rolling-WAM predicts
H = 16 W actions, the baselines H = 16. ``--checkpoint`` times a trained model's size (its config and
weights); the default is ``WamConfig()`` with generic random weights (timing does not depend on them).
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import torch

from rwam_drake.wam.presets import WAM_T
from rwam_drake.io import cpu_name, progress_bar
from rwam_drake.speed import cpu_times, time_methods
from rwam_drake.wam.config import METHODS, WamConfig
from rwam_drake.wam import MoTDenoiser, set_torch_threads
from rwam_drake.wam.schedule import steps_for_window

__all__ = ["run_benchmark", "main"]


def _time_methods(model, cfg, window, num_steps, cycles, warmup, seed, desc, quiet):
    """Interleaved timing of all methods at one (W, N). Returns {method: stats}."""
    bar = lambda it: progress_bar(not quiet, it, desc=desc, leave=False)  # noqa: E731
    return time_methods(model, cfg, window, num_steps, cycles, warmup, seed, bar)


def _ratios(res: dict) -> dict:
    r = {}
    for m in ("joint", "fast"):
        r[f"{m}_over_rolling"] = {
            "measured_median": res[m]["median_ms"] / res["rolling"]["median_ms"],
            "flop_predicted": res[m]["flops_per_cycle"] / res["rolling"]["flops_per_cycle"],
            "evals": res[m]["model_evals_per_cycle"] / res["rolling"]["model_evals_per_cycle"],
        }
    return r


def run_benchmark(cfg: WamConfig, cycles: int = 20, warmup: int = 3, threads: int = 2, seed: int = 0,
                  sweep_windows=range(1, 9), sweep_cycles: int | None = None, quiet: bool = False,
                  model: MoTDenoiser | None = None) -> dict:
    if cycles < 1:
        raise ValueError(f"cycles must be >= 1, got {cycles}")
    set_torch_threads(threads)
    if model is None:
        torch.manual_seed(seed)  # model init only; sampling noise uses the samplers' own generators
        model = MoTDenoiser(cfg).eval()
        with torch.no_grad():  # leave adaLN-Zero init: give every weight a generic value (timing-neutral)
            g = torch.Generator().manual_seed(seed)
            for p in model.parameters():
                p.add_(0.02 * torch.randn(p.shape, generator=g))
    model = model.eval()
    load_before = os.getloadavg() if hasattr(os, "getloadavg") else None
    cpu_before = cpu_times()
    t_start = time.time()
    main_res = _time_methods(model, cfg, cfg.window, cfg.num_steps, cycles, warmup, seed, "default config", quiet)
    result = {
        "config": cfg.to_dict(),
        "methods": main_res,
        "ratios": _ratios(main_res),
        "joint_over_rolling": main_res["joint"]["median_ms"] / main_res["rolling"]["median_ms"],
        "fast_over_rolling": main_res["fast"]["median_ms"] / main_res["rolling"]["median_ms"],
        "joint_over_rolling_flops": main_res["joint"]["flops_per_cycle"] / main_res["rolling"]["flops_per_cycle"],
        "fast_over_rolling_flops": main_res["fast"]["flops_per_cycle"] / main_res["rolling"]["flops_per_cycle"],
    }
    sweep = []
    for W in progress_bar(not quiet, list(sweep_windows), desc="window sweep"):
        N = steps_for_window(W, 16)
        res = _time_methods(model, cfg, W, N, sweep_cycles or cycles, warmup, seed, f"W={W}", quiet)
        sweep.append({"W": W, "N": N, "methods": res, "ratios": _ratios(res)})
    result["window_sweep"] = sweep
    cpu_after = cpu_times()
    cpu_delta = ({k: cpu_after[k] - cpu_before[k] for k in cpu_after} if cpu_before and cpu_after else None)
    result["machine"] = {
        "cpu": cpu_name(), "cpu_count": os.cpu_count(), "torch_threads": torch.get_num_threads(),
        "torch": torch.__version__, "python": platform.python_version(), "platform": platform.platform(),
        "loadavg_before": load_before, "loadavg_after": os.getloadavg() if hasattr(os, "getloadavg") else None,
        "cpu_jiffies_during_run": cpu_delta,  # steal > 0: the VM host ran other work on our cores
    }
    result["protocol"] = {"cycles": cycles, "warmup_cycles": warmup, "sweep_cycles": sweep_cycles or cycles,
                          "seed": seed, "interleaved": True, "excludes": "initialization + warm-up cycles",
                          "wall_s": time.time() - t_start}
    return result


def format_table(result: dict) -> str:
    lines = ["method   median_ms  p90_ms   max_ms  evals/cycle  MFLOP/cycle  horizon",
             "-------  ---------  ------  -------  -----------  -----------  -------"]
    for m, r in result["methods"].items():
        lines.append(f"{m:<7}  {r['median_ms']:9.2f}  {r['p90_ms']:6.2f}  {r['max_ms']:7.1f}  "
                     f"{r['model_evals_per_cycle']:11d}  "
                     f"{r['flops_per_cycle'] / 1e6:11.1f}  {r['horizon_actions']:7d}")
    ra = result["ratios"]
    for k in ("joint_over_rolling", "fast_over_rolling"):
        lines.append(f"{k}: measured {ra[k]['measured_median']:.2f}x, FLOP-predicted {ra[k]['flop_predicted']:.2f}x, "
                     f"evals {ra[k]['evals']:.1f}x")
    if result.get("window_sweep"):
        lines += ["", "window sweep (N = W*floor(16/W)); median ms [evals/cycle]",
                  " W   N   rolling        joint          fast           joint/roll  fast/roll"]
        for s in result["window_sweep"]:
            r = s["methods"]
            cell = lambda m: f"{r[m]['median_ms']:7.2f} [{r[m]['model_evals_per_cycle']:2d}]"  # noqa: E731
            lines.append(f"{s['W']:2d}  {s['N']:2d}   {cell('rolling')}   {cell('joint')}   {cell('fast')}   "
                         f"{s['ratios']['joint_over_rolling']['measured_median']:9.2f}  "
                         f"{s['ratios']['fast_over_rolling']['measured_median']:9.2f}")
    return "\n".join(lines)


def plot_window_sweep(result: dict, out) -> bool:
    """Median steady replanning latency against W, per method (the paper's Fig. "Replanning latency
    across window sizes"). False when matplotlib is missing or there is no sweep."""
    sweep = result.get("window_sweep") or []
    from rwam_drake.io import pyplot, save_figure
    plt = pyplot()
    if plt is None:
        return False
    if not sweep:
        return False
    fig, ax = plt.subplots(figsize=(5.5, 3.4))
    Ws = [s["W"] for s in sweep]
    for m in METHODS:
        ax.plot(Ws, [s["methods"][m]["median_ms"] for s in sweep], marker="o", label=m)
    ax.set_xlabel("window size W (N = W floor(16/W))"); ax.set_ylabel("median replanning latency [ms]")
    ax.set_xticks(Ws); ax.legend(); ax.grid(alpha=0.3)
    ax.set_title(f"replanning latency, {result['machine']['cpu_count']}-core CPU", fontsize=9)
    fig.tight_layout()
    save_figure(fig, out)
    return True


def _fmt_load(load) -> str:
    return "n/a" if load is None else "/".join(f"{x:.2f}" for x in load)


def _parse_windows(text: str):
    from rwam_drake.cli import parse_seeds
    return [] if text in ("", "none") else parse_seeds(text)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(prog="python -m rwam_drake.experiments.bench", description=__doc__.split("\n")[0])
    ap.add_argument("--json", help="write the results to this JSON file")
    ap.add_argument("--cycles", type=int, default=20, help="timed steady-state cycles per method (default 20)")
    ap.add_argument("--warmup", type=int, default=3, help="untimed cycles after initialization (default 3)")
    ap.add_argument("--threads", type=int, default=2, help="torch intra-op threads (default 2)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--tiny", action="store_true", help="use WAM_T() (smoke test)")
    ap.add_argument("--checkpoint", default=None, help="time this trained model (its size and weights)")
    ap.add_argument("--plot", default=None, help="write the window sweep's latency figure (PNG) here")
    ap.add_argument("--sweep-windows", default="1-8", help="window sweep, e.g. '1-8', '1,5' or 'none'")
    ap.add_argument("--sweep-cycles", type=int, default=None, help="cycles per sweep point (default --cycles)")
    ap.add_argument("--quiet", action="store_true", help="no progress bars")
    args = ap.parse_args(argv)
    if args.tiny and args.checkpoint:
        ap.error("--tiny and --checkpoint exclude each other")
    model = None
    if args.checkpoint is not None:
        from rwam_drake.wam.checkpoint import load_checkpoint
        try:
            model, cfg, _ = load_checkpoint(args.checkpoint)
        except (FileNotFoundError, ValueError) as e:
            ap.error(f"--checkpoint {args.checkpoint}: {e}")
    else:
        cfg = WAM_T() if args.tiny else WamConfig()
    result = run_benchmark(cfg, cycles=args.cycles, warmup=args.warmup, threads=args.threads, seed=args.seed,
                           sweep_windows=_parse_windows(args.sweep_windows), sweep_cycles=args.sweep_cycles,
                           quiet=args.quiet, model=model)
    result["checkpoint"] = args.checkpoint
    m = result["machine"]
    print(f"# {m['cpu']} ({m['cpu_count']} cores), torch {m['torch']}, {m['torch_threads']} threads, "
          f"loadavg before/after {_fmt_load(m['loadavg_before'])} / {_fmt_load(m['loadavg_after'])}, "
          f"CPU jiffies during run {m['cpu_jiffies_during_run']}")
    print(format_table(result))
    if args.json:
        from rwam_drake.io import atomic_write_json
        atomic_write_json(args.json, result)
        print(f"wrote {args.json}")
    if args.plot and plot_window_sweep(result, args.plot):
        print(f"wrote {args.plot}")
    return result


if __name__ == "__main__":
    main()
