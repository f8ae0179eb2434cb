"""Grid of frames from a head-camera mp4: `python scripts/contact_sheet.py head.mp4 out.png 3,8,14,20`
(times in seconds at the 10 Hz camera rate)."""
import sys

import cv2
import numpy as np

from rwam_drake.systems.camera import read_mp4


def main(video: str, out: str, times: str, fps: float = 10.0, cols: int = 4) -> None:
    frames = read_mp4(video)
    if not frames:
        raise SystemExit(f"{video}: no frames")
    tiles = []
    for t in (float(x) for x in times.split(",")):
        f = frames[min(int(round(t * fps)), len(frames) - 1)].copy()
        cv2.putText(f, f"t={t:.1f} s", (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (255, 255, 255), 1, cv2.LINE_AA)
        tiles.append(f)
    while len(tiles) % cols:
        tiles.append(np.zeros_like(tiles[0]))
    rows = [np.hstack(tiles[i:i + cols]) for i in range(0, len(tiles), cols)]
    cv2.imwrite(out, np.vstack(rows))


if __name__ == "__main__":
    main(*sys.argv[1:4])
