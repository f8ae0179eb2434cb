"""The evaluation statistics' regressions: a slope with its error, and slopes fitted jointly."""
import numpy as np
import pytest


def test_a_slope_and_its_error_come_from_the_scatter_and_joint_slopes_keep_two_regressors_apart():
    from rwam_drake.stats import slope_se, slopes_se
    x = np.array([0.0, 1.0, 2.0, 3.0])
    assert slope_se(x, 2 * x + 1) == pytest.approx((2.0, 0.0)) and slope_se(np.ones(4), x) == (None, None)
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=30), rng.normal(size=30)
    (sa, ea), (sb, eb) = slopes_se([a, b], 0.7 * a + 3.0)
    assert sa == pytest.approx(0.7) and abs(sb) < 1e-9 and ea < 1e-9
    # one slope per regressor lets b borrow a's share through their chance correlation; the joint fit does not
    assert abs(slope_se(b, 0.7 * a)[0]) > 1e-3
    with pytest.raises(ValueError, match="3 points for 3 coefficients"):
        slopes_se([a[:3], b[:3]], a[:3])
