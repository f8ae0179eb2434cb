"""Torch thread setting, shared by every command line and benchmark (kept out of the model file)."""

from __future__ import annotations

import torch

__all__ = ["set_torch_threads"]


def set_torch_threads(n: int) -> None:
    """Set torch's intra-op threads to ``n`` (and inter-op threads to 1 when still possible)."""
    n = int(n)
    if n < 1:
        raise ValueError(f"n (threads) must be >= 1, got {n}")
    torch.set_num_threads(n)
    try:
        torch.set_num_interop_threads(1)
    except RuntimeError:  # can only be set once, before any parallel work
        pass
