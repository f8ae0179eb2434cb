"""Video files through PyAV (Drake-free): AV1 as LeRobot writes it, and decoding back to RGB frames.

``write_video`` encodes RGB uint8 frames with SVT-AV1 (``libsvtav1``, yuv420p, a keyframe every 2
frames, CRF 30: LeRobot's defaults, so a dataset of ours reads like one of theirs) into an mp4, atomically.
``read_video`` decodes every frame (or a given list of frame indices) back to RGB uint8.
"""
from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import numpy as np

from rwam_drake.io import atomic_write

CODEC, PIX_FMT, GOP, CRF = "libsvtav1", "yuv420p", 2, 30


def write_video(path, frames: np.ndarray, fps: int = 10) -> Path:
    """Encode (N, H, W, 3) uint8 RGB frames as AV1 in an mp4 at ``fps``; frame k has pts k (time k / fps)."""
    import av
    frames = np.asarray(frames)
    if frames.ndim != 4 or frames.shape[-1] != 3 or frames.dtype != np.uint8 or len(frames) == 0:
        raise ValueError(f"{path}: expected (N, H, W, 3) uint8 RGB frames, got {frames.dtype} {frames.shape}")
    h, w = frames.shape[1:3]

    def write(tmp):
        with av.open(tmp, "w", format="mp4") as container:
            stream = container.add_stream(CODEC, rate=fps, options={"g": str(GOP), "crf": str(CRF)})
            stream.width, stream.height, stream.pix_fmt = w, h, PIX_FMT
            stream.time_base = Fraction(1, fps)
            for k, rgb in enumerate(frames):
                frame = av.VideoFrame.from_ndarray(rgb, format="rgb24")
                frame.pts = k
                for packet in stream.encode(frame):
                    container.mux(packet)
            for packet in stream.encode():
                container.mux(packet)
    return atomic_write(path, write, suffix=".mp4")


def read_video(path, indices=None) -> np.ndarray:
    """(N, H, W, 3) uint8 RGB: every frame of ``path``, or the frames at ``indices`` (decode order = time)."""
    import av
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"video file missing: {p}")
    with av.open(str(p)) as container:
        frames = [f.to_ndarray(format="rgb24") for f in container.decode(video=0)]
    out = np.stack(frames) if frames else np.zeros((0, 0, 0, 3), np.uint8)
    return out if indices is None else out[np.asarray(indices)]
