"""Named model sizes, in the style of DiT's ``DiT_S_8 ... DiT_XL_2``: depth, heads and the two experts'
widths. The data fixes the rest (video tokens and channels, action and state sizes) at training time.

    WAM_S()                 the shipped size (3.6 M parameters): 9000 steps take about an hour on 2 quiet CPU cores
    preset("WAM-B", method="joint")
"""
from __future__ import annotations

from .config import WamConfig

__all__ = ["PRESETS", "preset", "WAM_T", "WAM_S", "WAM_B"]

PRESETS: dict[str, dict] = {
    # tests and smoke runs: every structure of the real model at a size that trains in seconds
    "WAM-T": dict(depth=2, heads=2, video_width=32, action_width=16, video_tokens=4, video_dim=8, chunk_len=4,
                  state_tokens=1, text_vocab=64, text_len=6, mlp_ratio=2.0, action_mlp_ratio=2.0),
    # the shipped policy's size
    "WAM-S": dict(depth=4, heads=4, video_width=128, action_width=128),
    # a size for a GPU: 8 layers, widths 256
    "WAM-B": dict(depth=8, heads=8, video_width=256, action_width=256),
}


def preset(name: str, **changes) -> WamConfig:
    """The ``WamConfig`` of a named size, with ``changes`` applied (the data's shapes, the method...)."""
    if name not in PRESETS:
        raise ValueError(f"unknown model preset {name!r}; presets: {', '.join(PRESETS)}")
    return WamConfig(**{**PRESETS[name], **changes})


def WAM_T(**changes) -> WamConfig:
    return preset("WAM-T", **changes)


def WAM_S(**changes) -> WamConfig:
    return preset("WAM-S", **changes)


def WAM_B(**changes) -> WamConfig:
    return preset("WAM-B", **changes)
