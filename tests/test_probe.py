"""The linear object-position probe: it recovers positions a latent encodes linearly, and falls back to
the mean predictor's error when the latent carries nothing about them."""
import numpy as np

from rwam_drake.tools.probe import probe_task


def test_probe_recovers_linearly_encoded_positions_and_not_noise():
    rng = np.random.default_rng(0)
    pos = rng.uniform(-0.015, 0.015, (400, 2, 3)) + [0.3, 0.0, 0.75]
    A = rng.normal(size=(6, 256))
    encoded = pos.reshape(400, 6) @ A + 1e-4 * rng.normal(size=(400, 256))
    res = probe_task(encoded[:300], pos[:300], encoded[300:], pos[300:])
    assert res["median_mm"] < 0.5 and res["mean_predictor_median_mm"] > 10
    noise = rng.normal(size=(400, 256))
    res = probe_task(noise[:300], pos[:300], noise[300:], pos[300:])
    assert res["median_mm"] > 0.8 * res["mean_predictor_median_mm"]
