"""Where the time goes, side by side in one run: ``python -m rwam_drake.experiments.speed --out DIR [--tiny]``.

Writes ``DIR/speed.json`` and ``DIR/speed.md``:

* the closed loop (``rwam_drake.speed.loop_profile``): each commander's real-time factor on one scene
  (the scripted expert, the expert through the codec, the same recording its frames as ``collect`` does
  (``NAME+frames``), the shipped Rolling-WAM; one process, the camera on), and its wall milliseconds per simulated second split into the plant's step (SAP, geometry, the
  framework) and each Python system, the policy's camera render, frame encoding and sampler apart;
* training (``train_step_profile``): steps per second of the shipped recipe's model and batch, with
  data, forward, backward and optimizer timed apart (``--data DIR`` draws real batches; otherwise
  synthetic ones of the same shapes), eager and with ``--compile`` compiled, at each ``--precision``
  (fp32, bf16), each with its share of that precision's matmul peak;
* the replanning cycle (``time_methods``): each method's steady cycle at the shipped size, interleaved,
  with its GFLOP/s and their share of a fp32 matmul peak measured in the same run, and the frame
  encoding's time.

``--threads`` sets torch's threads for all of it (default 2: the machine). ``--tiny`` is the smoke
variant the tests run (a short loop, the WAM-T size, two steps); it measures nothing worth quoting.
Speed figures go here, never into a test."""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import rwam_drake  # noqa: F401  (sets LCM_DEFAULT_URL before pydrake loads)
from rwam_drake.cli import add_threads_arg, positive_int, positive_seconds


def precisions(text: str) -> list[str]:
    from rwam_drake.wam.config import PRECISIONS
    got = [t.strip() for t in text.split(",") if t.strip()]
    if not got or any(t not in PRECISIONS for t in got):
        raise argparse.ArgumentTypeError(f"expected a comma-separated list of {', '.join(PRECISIONS)}, got {text!r}")
    return list(dict.fromkeys(got))


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m rwam_drake.experiments.speed", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True, help="folder for speed.json and speed.md")
    p.add_argument("--task", default="doll_place", help="the closed loop's scene (default doll_place)")
    p.add_argument("--seconds", type=positive_seconds, default=16.0,
                   help="simulated seconds per commander (default 16: the shipped policy's doll_place seed 0 succeeds at 15.8 s)")
    p.add_argument("--commanders", default="expert,expert_latent,expert_latent+frames,rolling",
                   help="comma-separated; NAME+frames keeps the camera frames, as a collection does (default "
                        "expert,expert_latent,expert_latent+frames,rolling: the shipped policy)")
    p.add_argument("--train-steps", type=positive_int, default=10, help="training steps timed (default 10)")
    p.add_argument("--cycles", type=positive_int, default=30, help="replanning cycles timed per method (default 30)")
    p.add_argument("--data", nargs="*", default=None, metavar="DIR", help="datasets for real training batches")
    p.add_argument("--compile", action="store_true",
                   help="also time the training step compiled (train --compile), after the eager one, in the same run")
    p.add_argument("--precision", type=precisions, default=["fp32"], metavar="P[,P]",
                   help="the training step at each of these (train --precision: fp32, bf16), in the same run "
                        "(default fp32)")
    p.add_argument("--tiny", action="store_true", help="the smoke variant: short, tiny, not worth quoting")
    add_threads_arg(p)
    p.set_defaults(threads=2)
    return p


def loop_rows(args) -> list[dict]:
    from rwam_drake.io import shipped_policy
    from rwam_drake.scenario import LEARNED_POLICIES, PolicyConfig, Scenario, WorldConfig, commander_for
    from rwam_drake.speed import loop_profile
    rows = []
    for label in [c.strip() for c in args.commanders.split(",") if c.strip()]:
        name, frames = label.removesuffix("+frames"), label.endswith("+frames")  # frames: what collect records
        commander = commander_for(name)
        if name in LEARNED_POLICIES:
            shipped = shipped_policy()
            trained = shipped is not None and shipped[0] == name and not args.tiny
            commander = PolicyConfig(method=name, checkpoint=shipped[1] if trained else None, untrained=not trained)
        scenario = Scenario(task=args.task, seed=0, commander=commander, world=WorldConfig(keep_frames=frames))
        rows.append({**loop_profile(scenario, args.seconds), "commander": label})
        print(f"[speed] {label}: {rows[-1]['realtime_factor']:.2f}x real time", flush=True)
    return rows


def model_config(args):
    """The shipped policy's model config (WAM-T for --tiny)."""
    import json
    from rwam_drake.io import weights_dir
    from rwam_drake.wam.config import WamConfig
    from rwam_drake.wam.presets import WAM_T
    if args.tiny:
        return WAM_T(action_space="joint_targets", action_dim=43, state_dim=72)
    return WamConfig.from_dict(json.loads((weights_dir("policy") / "config.json").read_text())["config"])


def training_row(args, wcfg, peaks: dict) -> list[dict]:
    from rwam_drake.speed import train_step_profile
    data = None
    if args.data:
        from rwam_drake.training import TrainConfig, load_data
        from rwam_drake.windows import WindowData
        loaded = load_data(TrainConfig(data=list(args.data), out="unused"), progress=False)
        data = WindowData(loaded.episodes, loaded.latents, wcfg.chunk_len, wcfg.window, wcfg.text_vocab, wcfg.text_len,
                          command_state=wcfg.state_dim == 72, action_space=wcfg.action_space)
    rows = [train_step_profile(wcfg, batch=4 if args.tiny else 32, steps=2 if args.tiny else args.train_steps, data=data,
                               compile=c, precision=prec)
            for prec in args.precision for c in ((False, True) if args.compile else (False,))]
    for row in rows:  # training is matmul-bound: its share of the peak says how much a faster step can gain here
        row["matmul_peak_gflops_per_s"] = round(peaks[row["precision"]], 1)
        row["share_of_matmul_peak_3x_forward"] = round(row["train_gflops_per_s_3x_forward"] / peaks[row["precision"]], 3)
        print(f"[speed] training ({variant(row)}): {row['steps_per_s']:.2f} steps/s "
              f"({row['minutes_for_9000_steps']} min for 9000)", flush=True)
    return rows


def variant(row: dict) -> str:
    return ("compiled" if row["compiled"] else "eager") + ("" if row["precision"] == "fp32" else f" {row['precision']}")


def cycle_rows(args, wcfg, peak: float) -> dict:
    import torch
    from rwam_drake.speed import encode_ms, time_methods
    from rwam_drake.vision import load_vision
    from rwam_drake.wam import MoTDenoiser
    torch.manual_seed(0)
    model = MoTDenoiser(wcfg).eval()
    with torch.no_grad():  # generic weights (adaLN-Zero starts at zero; timing does not depend on the values)
        g = torch.Generator().manual_seed(0)
        for p in model.parameters():
            p.add_(0.02 * torch.randn(p.shape, generator=g))
    res = time_methods(model, wcfg, wcfg.window, wcfg.num_steps, 3 if args.tiny else args.cycles, 1 if args.tiny else 3, 0)
    for r in res.values():
        r.pop("times_ms")
        r["gflops_per_s"] = round(r["flops_per_cycle"] / r["median_ms"] / 1e6, 2)
        r["share_of_matmul_peak"] = round(r["gflops_per_s"] / peak, 4)
    enc = encode_ms(load_vision()[0], repeats=3 if args.tiny else 20)
    print(f"[speed] rolling cycle {res['rolling']['median_ms']:.1f} ms + frame encoding {enc:.1f} ms; "
          f"matmul peak {peak:.0f} GFLOP/s", flush=True)
    return {"matmul_peak_gflops_per_s": round(peak, 1), "frame_encode_ms": round(enc, 2), "methods": res,
            "joint_over_rolling": round(res["joint"]["median_ms"] / res["rolling"]["median_ms"], 3),
            "fast_over_rolling": round(res["fast"]["median_ms"] / res["rolling"]["median_ms"], 3)}


def markdown(r: dict) -> str:
    parts = sorted({k for row in r["loop"] for k in row["ms_per_sim_s"]})
    lines = [r["caption"], "", "Closed loop (wall ms per simulated second; real time = 1000):", "",
             "| commander | real-time factor | " + " | ".join(parts) + " |", "|" + "---|" * (2 + len(parts))]
    for row in r["loop"]:
        lines.append(f"| {row['commander']} | {row['realtime_factor']:.2f}x | "
                     + " | ".join(f"{row['ms_per_sim_s'].get(k, 0):.0f}" for k in parts) + " |")
    rows = r["training_variants"]
    lines += ["", f"Training ({rows[0]['data']} batches of {rows[0]['batch']}; median seconds per step):", "",
              "| denoiser | data | forward | backward | optimizer + EMA | step | steps/s | 9000 steps | GFLOP/s (3x forward) "
              "| share of its precision's matmul peak |", "|---|---|---|---|---|---|---|---|---|---|"]
    for t in rows:
        lines.append(f"| {variant(t)} | "
                     + " | ".join(f"{t['median_s'][k]:.3f}" for k in ("data", "forward", "backward", "optimizer"))
                     + f" | {t['step_s']:.3f} | {t['steps_per_s']:.2f} | {t['minutes_for_9000_steps']} min"
                     f" | {t['train_gflops_per_s_3x_forward']} | {100 * t['share_of_matmul_peak_3x_forward']:.0f}% "
                     f"of {t['matmul_peak_gflops_per_s']:.0f} |")
    c = r["cycle"]
    lines += ["", f"Replanning cycle (steady, median; matmul peak {c['matmul_peak_gflops_per_s']:.0f} GFLOP/s; "
              f"frame encoding {c['frame_encode_ms']:.1f} ms per frame, not in the cycle):", "",
              "| method | ms | model evals | MFLOP | GFLOP/s | share of peak |", "|---|---|---|---|---|---|"]
    for m, v in c["methods"].items():
        lines.append(f"| {m} | {v['median_ms']:.1f} | {v['model_evals_per_cycle']} | {v['flops_per_cycle'] / 1e6:.0f} "
                     f"| {v['gflops_per_s']:.1f} | {100 * v['share_of_matmul_peak']:.1f}% |")
    lines.append(f"\njoint / rolling {c['joint_over_rolling']:.2f}x, fast / rolling {c['fast_over_rolling']:.2f}x (same run).")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    import os
    from rwam_drake.io import atomic_write_json, atomic_write_text, cpu_name
    from rwam_drake.speed import matmul_peak_gflops
    from rwam_drake.wam import set_torch_threads
    args = make_parser().parse_args(argv)
    if args.tiny:
        args.seconds = min(args.seconds, 0.5)
    set_torch_threads(args.threads)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    wcfg = model_config(args)
    result = {"caption": f"Ran on {cpu_name()}, {os.cpu_count()} cores, one process of {args.threads} torch "
                         f"thread(s){' (--tiny: a smoke run, not a measurement)' if args.tiny else ''}.",
              "threads": args.threads, "tiny": args.tiny, "loop": loop_rows(args)}
    # the peaks, measured before the timed parts (the machine's ceiling for training; fp32's for the cycle too)
    peaks = {p: matmul_peak_gflops(256 if args.tiny else 1024, dtype=p) for p in dict.fromkeys(["fp32", *args.precision])}
    rows = training_row(args, wcfg, peaks)
    result["training"], result["training_variants"] = rows[0], rows  # the first: the first precision, eager
    result["cycle"] = cycle_rows(args, wcfg, peaks["fp32"])
    result["wall_s"] = round(time.perf_counter() - t0, 1)
    atomic_write_json(out / "speed.json", result)
    atomic_write_text(out / "speed.md", markdown(result))
    print(markdown(result) + f"[speed] wrote {out}/speed.json, speed.md ({result['wall_s']} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
