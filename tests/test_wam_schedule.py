"""Specification of the stateless Rolling-WAM noise schedules (paper eqs. 2-5)."""

import numpy as np
import pytest

from rwam_drake.wam.schedule import (cycle_taus, init_levels, init_levels_torch, rolling_levels,
                                     rolling_levels_torch, shifted_sigma, steps_per_cycle)

TAUS = np.linspace(0.0, 1.0, 41)


def test_shifted_sigma_matches_formula_and_fixes_endpoints():
    t = np.linspace(0, 1, 101)
    np.testing.assert_array_equal(shifted_sigma(t, 5.0), 5.0 * t / (1.0 + 4.0 * t))
    assert shifted_sigma(0.0) == 0.0 and shifted_sigma(1.0) == 1.0
    assert shifted_sigma(0.5, rho=1.0) == 0.5  # rho = 1 is the identity
    assert np.all(np.diff(shifted_sigma(t)) > 0)


@pytest.mark.parametrize("W", [1, 2, 5, 8])
def test_rolling_levels_equal_eq2_exactly(W):
    for tau in TAUS:
        j = np.arange(1, W + 1)
        x = (j - 1 + tau) / W
        expected = 5.0 * x / (1 + 4.0 * x)
        got = rolling_levels(tau, W)
        assert got.dtype == np.float64 and got.shape == (W,)
        np.testing.assert_array_equal(got, expected)


@pytest.mark.parametrize("W", [1, 2, 5, 8])
def test_init_levels_equal_eq4_exactly(W):
    for tau in TAUS:
        x = np.minimum(1.0, tau + (np.arange(1, W + 1) - 1) / W)
        np.testing.assert_array_equal(init_levels(tau, W), 5.0 * x / (1 + 4.0 * x))


@pytest.mark.parametrize("W", range(1, 9))
def test_alignment_identity_eq3_retained_chunks_start_where_they_stopped(W):
    end, start = rolling_levels(0.0, W), rolling_levels(1.0, W)
    np.testing.assert_allclose(end[1:], start[:-1], rtol=0, atol=1e-15)
    assert end[0] == 0.0 and start[-1] == 1.0  # chunk 1 becomes clean; the appended chunk is pure noise


@pytest.mark.parametrize("W", range(1, 9))
def test_init_schedule_starts_at_noise_and_ends_where_rolling_does(W):
    np.testing.assert_array_equal(init_levels(1.0, W), np.ones(W))
    np.testing.assert_array_equal(init_levels(0.0, W), rolling_levels(0.0, W))


@pytest.mark.parametrize("levels", [rolling_levels, init_levels])
def test_levels_are_monotone_in_chunk_index_and_tau_and_bounded(levels):
    W = 5
    grid = np.stack([levels(t, W) for t in TAUS])  # (taus, W)
    assert np.all(grid >= 0.0) and np.all(grid <= 1.0)
    assert np.all(np.diff(grid, axis=1) >= 0)  # farther chunks are noisier
    assert np.all(np.diff(grid, axis=0) >= 0)  # noise grows with tau
    if levels is rolling_levels:
        assert np.all(np.diff(grid, axis=1) > 0) and np.all(np.diff(grid, axis=0) > 0)


@pytest.mark.parametrize("bad_tau", [-0.01, 1.01, float("nan"), "x"])
def test_out_of_range_tau_raises_value_error_naming_tau(bad_tau):
    for fn in (rolling_levels, init_levels):
        with pytest.raises(ValueError, match="tau"):
            fn(bad_tau, 5)


@pytest.mark.parametrize("bad_W", [0, -1, 2.5])
def test_window_below_one_raises_value_error_naming_w(bad_W):
    for fn in (rolling_levels, init_levels):
        with pytest.raises(ValueError, match="W"):
            fn(0.5, bad_W)


def test_cycle_tau_grid_has_n_steps_at_init_and_n_over_w_when_rolling():
    init, roll = cycle_taus(10, 5, "init"), cycle_taus(10, 5, "rolling")
    assert len(init) == 11 and len(roll) == 3
    np.testing.assert_allclose(np.diff(init), -1 / 10)
    np.testing.assert_allclose(np.diff(roll), -5 / 10)
    assert init[0] == roll[0] == 1.0 and init[-1] == roll[-1] == 0.0
    assert steps_per_cycle(10, 5, "rolling") == 2 and steps_per_cycle(10, 5, "init") == 10


def test_the_window_sweep_takes_w_floor_budget_over_w_steps_as_in_the_paper():
    from rwam_drake.wam.schedule import steps_for_window
    assert [steps_for_window(W, 16) for W in range(1, 9)] == [16, 16, 15, 16, 15, 12, 14, 16]
    assert [steps_for_window(W, 10) for W in range(1, 9)] == [10, 10, 9, 8, 10, 6, 7, 8]
    with pytest.raises(ValueError, match="multiple"):
        cycle_taus(10, 3, "rolling")


def test_torch_twins_agree_with_numpy():
    import torch

    tau = torch.tensor(TAUS)
    np.testing.assert_allclose(rolling_levels_torch(tau, 5).numpy(), np.stack([rolling_levels(t, 5) for t in TAUS]),
                               atol=1e-12)
    np.testing.assert_allclose(init_levels_torch(tau, 5).numpy(), np.stack([init_levels(t, 5) for t in TAUS]),
                               atol=1e-12)
