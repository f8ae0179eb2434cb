"""Torch thread settings, shared by every command line and benchmark (kept out of the model file), and the
two-core inference mode of the denoiser.

At the shipped size every matrix product of a replanning cycle is small (80 tokens x 128 channels), and a
second intra-op thread does not make one faster. The two experts of a MoT layer, though, are independent
between the joint attention of one layer and the next. ``parallel_streams()`` runs the action expert's
part of each layer on a second thread beside the video expert's, each op single-threaded. The arithmetic
is that of one thread, so a cycle gives the 1-thread result bit for bit, at any thread count.
"""

from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager

import torch

__all__ = ["set_torch_threads", "parallel_streams", "run_pair"]

_local = threading.local()  # .pool: the executor while a parallel_streams() block runs in this thread
_pools: dict[int, ThreadPoolExecutor] = {}  # one per process (a forked child must not reuse its parent's)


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


def _pool() -> ThreadPoolExecutor:
    pid = os.getpid()
    if pid not in _pools:
        _pools[pid] = ThreadPoolExecutor(1, thread_name_prefix="wam-stream",
                                         initializer=lambda: torch.set_num_threads(1))
    return _pools[pid]


@contextmanager
def parallel_streams():
    """Inference under this block runs the two experts side by side, when torch has 2 or more threads and
    no gradient is recorded; otherwise it changes nothing. Intra-op threads are 1 inside, restored after."""
    n = torch.get_num_threads()
    if n < 2 or torch.is_grad_enabled() or getattr(_local, "pool", None) is not None:
        yield
        return
    torch.set_num_threads(1)
    _local.pool = _pool()
    try:
        yield
    finally:
        _local.pool = None
        torch.set_num_threads(n)


def _without_grad(f, args, inference: bool):
    with torch.inference_mode() if inference else torch.no_grad():  # the grad mode is per thread
        return f(*args)


def run_pair(f, a: tuple, b: tuple):
    """(f(*a), f(*b)): side by side inside ``parallel_streams()``, one after the other outside it."""
    pool = getattr(_local, "pool", None)
    if pool is None:
        return f(*a), f(*b)
    later = pool.submit(_without_grad, f, b, torch.is_inference_mode_enabled())
    return f(*a), later.result()
