"""Stateless noise schedules of Rolling-WAM (paper Sec. III-B, IV "Implementation Details").

All functions are pure functions of (tau, W, rho); nothing here holds state.

* ``shifted_sigma(t, rho)``      base schedule  sigma(t) = rho t / (1 + (rho - 1) t)      (SD3 shift)
* ``rolling_levels(tau, W)``     eq. (2)        sigma_j(tau) = sigma((j - 1 + tau) / W)
* ``init_levels(tau, W)``        eq. (4)        sigma_j(tau) = sigma(min{1, tau + (j - 1) / W})
* alignment identity, eq. (3):   rolling_levels(0, W)[j] == rolling_levels(1, W)[j - 1]
* ``cycle_taus(num_steps, W, mode)`` the tau grid of one replanning cycle (eq. 5's dtau)

``tau`` runs from 1 (start of a replanning cycle) to 0 (end of the cycle). The numpy functions take a
float tau and return a 1-D float64 array of the W per-chunk levels; the ``*_torch`` twins take a
batch of taus and are used by the training loss.
"""

from __future__ import annotations

import math

import numpy as np
import torch

__all__ = [
    "shifted_sigma",
    "rolling_levels",
    "init_levels",
    "cycle_taus",
    "steps_per_cycle",
    "steps_for_window",
    "shifted_sigma_torch",
    "rolling_levels_torch",
    "init_levels_torch",
]


def _check_rho(rho: float) -> float:
    rho = float(rho)
    if not math.isfinite(rho) or rho <= 0.0:
        raise ValueError(f"rho must be a positive finite number, got {rho!r}")
    return rho


def _check_tau(tau: float) -> float:
    try:
        tau = float(tau)
    except (TypeError, ValueError):
        raise ValueError(f"tau must be a float in [0, 1], got {tau!r}") from None
    if not (0.0 <= tau <= 1.0):  # also rejects NaN
        raise ValueError(f"tau must lie in [0, 1], got {tau!r}")
    return tau


def _check_window(W: int) -> int:
    if isinstance(W, bool) or int(W) != W or int(W) < 1:
        raise ValueError(f"W (window size, number of chunks) must be an integer >= 1, got {W!r}")
    return int(W)


def shifted_sigma(t, rho: float = 5.0):
    """Shifted base schedule sigma(t) = rho t / (1 + (rho - 1) t); sigma(0)=0, sigma(1)=1, increasing.

    Accepts a float or a numpy array with values in [0, 1]; returns the same kind (float64).
    """
    rho = _check_rho(rho)
    arr = np.asarray(t, dtype=np.float64)
    if np.any(~np.isfinite(arr)) or np.any(arr < 0.0) or np.any(arr > 1.0):
        raise ValueError(f"t must lie in [0, 1], got {t!r}")
    out = rho * arr / (1.0 + (rho - 1.0) * arr)
    return float(out) if out.ndim == 0 else out


def rolling_levels(tau: float, W: int, rho: float = 5.0) -> np.ndarray:
    """Eq. (2): per-chunk noise levels sigma_j(tau) = sigma((j - 1 + tau) / W), j = 1..W (float64, shape (W,))."""
    tau = _check_tau(tau)
    W = _check_window(W)
    j = np.arange(1, W + 1, dtype=np.float64)
    return shifted_sigma((j - 1.0 + tau) / W, rho)


def init_levels(tau: float, W: int, rho: float = 5.0) -> np.ndarray:
    """Eq. (4): sigma_j(tau) = sigma(min{1, tau + (j - 1) / W}), j = 1..W (float64, shape (W,)).

    At tau = 1 every chunk is pure noise; at tau = 0 the levels equal ``rolling_levels(0, W)``.
    """
    tau = _check_tau(tau)
    W = _check_window(W)
    j = np.arange(1, W + 1, dtype=np.float64)
    return shifted_sigma(np.minimum(1.0, tau + (j - 1.0) / W), rho)


def steps_for_window(W: int, budget: int) -> int:
    """The paper's total denoising steps at window W for a step budget: N = W floor(budget / W) (at least W),
    so that every rolling cycle runs N / W = floor(budget / W) steps (Sec. IV, window-size scaling)."""
    W = _check_window(W)
    return W * max(1, int(budget) // W)


def steps_per_cycle(num_steps: int, W: int, mode: str) -> int:
    """Denoiser evaluations of one cycle: N in ``"init"`` mode, N / W in ``"rolling"`` mode."""
    W = _check_window(W)
    if isinstance(num_steps, bool) or int(num_steps) != num_steps or num_steps < 1:
        raise ValueError(f"num_steps (N) must be an integer >= 1, got {num_steps!r}")
    if num_steps % W != 0:
        raise ValueError(f"num_steps (N={num_steps}) must be a multiple of the window W={W}")
    if mode == "init":
        return int(num_steps)
    if mode == "rolling":
        return int(num_steps) // W
    raise ValueError(f"mode must be 'init' or 'rolling', got {mode!r}")


def cycle_taus(num_steps: int, W: int, mode: str) -> np.ndarray:
    """The tau values visited by one cycle, from 1 down to 0 inclusive (length steps + 1).

    Init mode uses dtau = -1/N (N steps); rolling mode uses dtau = -W/N (N/W steps).
    Computed as k / steps so that the last value is exactly 0.
    """
    n = steps_per_cycle(num_steps, W, mode)
    return np.arange(n, -1, -1, dtype=np.float64) / n


# ----------------------------------------------------------------------------- torch twins (batched)


def shifted_sigma_torch(t: torch.Tensor, rho: float = 5.0) -> torch.Tensor:
    rho = _check_rho(rho)
    return rho * t / (1.0 + (rho - 1.0) * t)


def rolling_levels_torch(tau: torch.Tensor, W: int, rho: float = 5.0) -> torch.Tensor:
    """Batched eq. (2): ``tau`` of shape (B,) -> levels (B, W)."""
    W = _check_window(W)
    j = torch.arange(W, dtype=tau.dtype, device=tau.device)
    return shifted_sigma_torch((j[None, :] + tau[:, None]) / W, rho)


def init_levels_torch(tau: torch.Tensor, W: int, rho: float = 5.0) -> torch.Tensor:
    """Batched eq. (4): ``tau`` of shape (B,) -> levels (B, W)."""
    W = _check_window(W)
    j = torch.arange(W, dtype=tau.dtype, device=tau.device)
    return shifted_sigma_torch(torch.clamp(tau[:, None] + j[None, :] / W, max=1.0), rho)
