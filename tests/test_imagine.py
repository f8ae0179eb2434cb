"""The imagined-vs-observed video: every cycle's predicted frames beside the frames that came, held for the
chunk they belong to, with the latent error per horizon; a policy without video is refused."""
import json

import cv2
import pytest

from rwam_drake.experiments import imagine


def test_each_cycle_shows_its_imagined_frames_above_the_observed_ones(tmp_path):
    out, still, rep = tmp_path / "im.mp4", tmp_path / "im.png", tmp_path / "im.json"
    assert imagine.main(["--task", "bead_pour", "--untrained", "--duration", "1.8", "--out", str(out),
                         "--still", str(still), "--json", str(rep)]) == 0
    res = json.loads(rep.read_text())
    assert res["cycles"] == 2 and res["chunk_s"] == pytest.approx(1.6)  # cycles at 0 and 1.6 s
    assert res["latent_mse_per_cycle"][0][0] > 0 and res["latent_mse_per_cycle"][0][1] is None  # +3.2 s never came
    assert res["hold_latent_mse_per_cycle"][0][0] > 0 and res["hold_latent_mse_per_cycle"][0][1] is None  # the baseline
    assert len(res["hold_latent_mse_per_horizon"]) == len(res["latent_mse_per_horizon"]) == 5
    panel = cv2.imread(str(still))
    assert panel.shape == (2 * imagine.TILE[1], 6 * imagine.TILE[0], 3)  # now + W = 5 horizons, two rows
    video = cv2.VideoCapture(str(out))
    assert int(video.get(cv2.CAP_PROP_FRAME_COUNT)) == 2 * 16  # each panel held for its chunk's 16 periods


def test_a_policy_without_video_is_refused(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        imagine.main(["--task", "bead_pour", "--untrained", "--method", "fast", "--out", str(tmp_path / "x.mp4")])
    assert e.value.code == 2 and "fast" in capsys.readouterr().err
