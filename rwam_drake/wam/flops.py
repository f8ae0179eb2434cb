"""Analytic FLOPs of the MoT denoiser (``model.py``), for the latency benchmarks.

Multiply-adds count 2 FLOPs. Attention is counted over the full L x Lk matrix (what a masked dense kernel
computes); the conditioning K/V are counted once per cycle, in ``context_flops``.
"""

from __future__ import annotations

from .config import METHODS, WamConfig

__all__ = ["denoiser_flops", "context_flops", "flops_per_cycle"]


def _layer_flops(cfg: WamConfig, Lv: int, Cv: int, La: int, Ca: int, Lk: int) -> int:
    """FLOPs of one MoT layer: Lv video / La action query tokens in Cv / Ca chunks, Lk keys."""
    dv, da, Lc = cfg.video_width, cfg.action_width, cfg.text_len + cfg.state_tokens
    hv, ha = int(dv * cfg.mlp_ratio), int(da * cfg.action_mlp_ratio)
    f = 0
    f += 2 * Lv * dv * 3 * dv + 2 * Lv * dv * dv  # joint-attn qkv + out (video)
    f += 2 * La * da * 3 * dv + 2 * La * dv * da  # joint-attn qkv + out (action, to shared width)
    f += 2 * 2 * (Lv + La) * Lk * dv  # QK^T and AV over the joint sequence
    f += 2 * 2 * Lv * dv * dv + 2 * 2 * Lv * Lc * dv  # cross-attn q/out + attention (video)
    f += 2 * 2 * La * da * da + 2 * 2 * La * Lc * da  # cross-attn q/out + attention (action)
    f += 2 * 2 * Lv * dv * hv + 2 * 2 * La * da * ha  # MLPs
    f += 2 * Cv * dv * 9 * dv + 2 * Ca * da * 9 * da  # adaLN modulation (per chunk)
    return f


def denoiser_flops(cfg: WamConfig, n_chunks: int, with_video: bool = True) -> int:
    """FLOPs of one cached ``denoise`` call on ``n_chunks`` chunks (with or without future-video tokens)."""
    Tv, K = cfg.video_tokens, cfg.chunk_len
    Cv = n_chunks if with_video else 0
    Lv, La = Cv * Tv, n_chunks * K
    dv, da = cfg.video_width, cfg.action_width
    f = cfg.depth * _layer_flops(cfg, Lv, Cv, La, n_chunks, Tv + Lv + La)
    f += 2 * Lv * cfg.video_dim * dv + 2 * La * cfg.action_dim * da  # input projections
    f += 2 * Cv * (256 * dv + dv * dv) + 2 * n_chunks * (256 * da + da * da)  # noise-level MLPs
    f += 2 * Cv * dv * 2 * dv + 2 * Lv * dv * cfg.video_dim  # video final layer
    f += 2 * n_chunks * da * 2 * da + 2 * La * da * cfg.action_dim  # action final layer
    return int(f)


def context_flops(cfg: WamConfig) -> int:
    """FLOPs of ``encode_context`` (observation stream through all layers + conditioning K/V)."""
    Tv, dv, da, Lc = cfg.video_tokens, cfg.video_width, cfg.action_width, cfg.text_len + cfg.state_tokens
    f = cfg.depth * _layer_flops(cfg, Tv, 1, 0, 0, Tv)
    f += cfg.depth * (2 * Lc * dv * 2 * dv + 2 * Lc * dv * 2 * da)  # cross-attn K/V of both experts
    f += 2 * cfg.state_dim * cfg.state_tokens * dv + 2 * Tv * cfg.video_dim * dv + 2 * (256 * dv + dv * dv)
    return int(f)


def flops_per_cycle(cfg: WamConfig, method: str, window: int, num_steps: int) -> tuple[int, int]:
    """(steady-state model evaluations, analytic FLOPs) of one replanning cycle of ``method``."""
    if method == "rolling":
        evals, chunks, video = num_steps // window, window, True
    elif method == "joint":
        evals, chunks, video = num_steps, 1, True
    elif method == "fast":
        evals, chunks, video = num_steps, 1, False
    else:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    video = video and cfg.future_video  # the video ablation carries no video tokens
    return evals, context_flops(cfg) + evals * denoiser_flops(cfg, chunks, with_video=video)
