"""A tiny deterministic instruction tokenizer: lower-cased words hashed (CRC32) into a fixed vocabulary.

Id 0 is padding; word ids lie in [1, vocab). CRC32 (not Python's salted ``hash``) keeps ids stable across
processes and machines. No training, no files.
"""

from __future__ import annotations

import re
import zlib
from functools import lru_cache

import numpy as np

__all__ = ["tokenize", "PAD_ID"]

PAD_ID = 0
_WORD = re.compile(r"[a-z0-9]+")


@lru_cache(maxsize=256)
def _tokenize_cached(text: str, vocab: int, length: int) -> tuple[int, ...]:
    words = _WORD.findall(text.lower())[:length]
    ids = [1 + zlib.crc32(w.encode("utf-8")) % (vocab - 1) for w in words]
    return tuple(ids + [PAD_ID] * (length - len(ids)))


def tokenize(text: str, vocab: int = 1024, length: int = 16) -> np.ndarray:
    """``"Pick up the red cube"`` -> int64 array of shape (length,), padded with ``PAD_ID``."""
    if not isinstance(text, str):
        raise TypeError(f"text must be a str, got {type(text).__name__}")
    if vocab < 2 or length < 1:
        raise ValueError(f"vocab must be >= 2 and length >= 1, got vocab={vocab}, length={length}")
    return np.asarray(_tokenize_cached(text, int(vocab), int(length)), dtype=np.int64)
