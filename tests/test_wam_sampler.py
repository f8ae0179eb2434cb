"""Specification of the window sampler: rolling denoising and the Joint-WAM / Fast-WAM baselines."""

import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import torch

from rwam_drake.wam.presets import WAM_T
from rwam_drake.wam import (MoTDenoiser, Observation, WamConfig, WindowSampler, WindowState, rolling_levels,
                            save_checkpoint, set_torch_threads)
from rwam_drake.wam.sampler import cycle_generator
from rwam_drake.wam.schedule import init_levels

set_torch_threads(1)
REPO = Path(__file__).resolve().parents[1]


def make_model(**changes) -> MoTDenoiser:
    torch.manual_seed(0)
    model = MoTDenoiser(WAM_T(**changes)).eval()
    with torch.no_grad():
        for p in model.parameters():
            p.add_(0.1 * torch.randn_like(p))
    return model


@pytest.fixture(scope="module")
def model():
    return make_model()


def observations(cfg, n, seed=0):
    rng = np.random.default_rng(seed)
    return [Observation(rng.standard_normal((cfg.video_tokens, cfg.video_dim)).astype(np.float32),
                        rng.standard_normal(cfg.state_dim).astype(np.float32), "put the doll in the box")
            for _ in range(n)]


def count_evals(model, sampler, obs):
    calls = []
    orig = model.denoise
    model.denoise = lambda *a, **k: (calls.append(1), orig(*a, **k))[1]
    try:
        sampler.next_chunk(obs)
    finally:
        del model.denoise
    return len(calls)


def test_rolling_cycle_uses_n_over_w_model_evaluations(model):
    s = WindowSampler(model, method="rolling", seed=0)
    obs = observations(model.config, 4)
    assert count_evals(model, s, obs[0]) == 10 and s.last_info["mode"] == "init"  # N at episode start
    assert s.last_info["model_evals"] == 10
    for o in obs[1:]:
        assert count_evals(model, s, o) == 2  # N / W afterwards
        assert s.last_info["model_evals"] == 2 and s.last_info["mode"] == "rolling"


@pytest.mark.parametrize("method", ["joint", "fast"])
def test_baselines_use_all_n_steps_every_cycle(model, method):
    s = WindowSampler(model, method=method, seed=0)
    for o in observations(model.config, 3):
        assert count_evals(model, s, o) == 10
        assert s.last_info["model_evals"] == 10 and s.last_info["mode"] == method
        np.testing.assert_array_equal(s.last_info["sigma_before"], [1.0])
        np.testing.assert_array_equal(s.last_info["sigma_after"], [0.0])


def test_outputs_have_documented_shapes(model):
    cfg = model.config
    for method, chunks in (("rolling", 5), ("joint", 1), ("fast", 0)):
        s = WindowSampler(model, method=method)
        a = s.next_chunk(observations(cfg, 1)[0])
        assert a.shape == (cfg.chunk_len, cfg.action_dim) and a.dtype == np.float32
        assert s.last_video.shape == (chunks, cfg.video_tokens, cfg.video_dim)


def test_info_reports_noise_levels_before_and_after(model):
    s = WindowSampler(model, seed=0)
    obs = observations(model.config, 2)
    s.next_chunk(obs[0])
    np.testing.assert_array_equal(s.last_info["sigma_before"], np.ones(5))
    np.testing.assert_array_equal(s.last_info["sigma_after"], rolling_levels(0.0, 5))
    np.testing.assert_array_equal(s.last_info["sigma_next"], rolling_levels(1.0, 5))
    s.next_chunk(obs[1])
    np.testing.assert_array_equal(s.last_info["sigma_before"], rolling_levels(1.0, 5))
    assert s.last_info["sigma_after"][0] == 0.0  # the executable chunk is clean


def reference_cycle(model, window_video, window_actions, obs, taus, levels):
    """Eq. (5) written out by hand."""
    cfg = model.config
    from rwam_drake.wam.text import tokenize

    with torch.no_grad():
        ctx = model.encode_context(torch.from_numpy(obs.latent)[None],
                                   torch.from_numpy(tokenize(obs.instruction, cfg.text_vocab, cfg.text_len))[None],
                                   torch.from_numpy(obs.state)[None])
        v, a = torch.from_numpy(window_video)[None], torch.from_numpy(window_actions)[None]
        for t0, t1 in zip(taus[:-1], taus[1:]):
            s0, s1 = levels(t0), levels(t1)
            fv, fa = model.denoise(ctx, v, a, torch.tensor(s0, dtype=torch.float32)[None])
            d = torch.tensor(s1 - s0, dtype=torch.float32)[None, :, None, None]
            v, a = v + d * fv, a + d * fa
    return v[0].numpy(), a[0].numpy()


def test_rolling_cycle_is_the_euler_update_then_a_slide(model):
    s = WindowSampler(model, seed=3)
    obs = observations(model.config, 2)
    w1 = s.cycle(s.blank_window(), obs[0], 0).window
    out = s.cycle(w1, obs[1], 1)
    ref_v, ref_a = reference_cycle(model, w1.video, w1.actions, obs[1], [1.0, 0.5, 0.0],
                                   lambda t: rolling_levels(t, 5))
    np.testing.assert_allclose(out.action_chunk, ref_a[0], atol=1e-5)
    np.testing.assert_allclose(out.window.video[:-1], ref_v[1:], atol=1e-5)  # retained chunks shift forward
    np.testing.assert_allclose(out.window.actions[:-1], ref_a[1:], atol=1e-5)
    np.testing.assert_allclose(out.predicted_video[0], ref_v[0], atol=1e-5)  # chunk 1 is clean
    tail = np.concatenate([out.window.video[-1].ravel(), out.window.actions[-1].ravel()])
    assert abs(tail.mean()) < 0.2 and abs(tail.std() - 1.0) < 0.2  # appended chunk: fresh N(0, 1) at sigma = 1
    assert out.window.initialized


def test_initialization_cycle_runs_init_schedule_from_noise(model):
    s = WindowSampler(model, seed=5)
    obs = observations(model.config, 1)[0]
    out = s.cycle(s.blank_window(), obs, 0)
    from rwam_drake.wam.sampler import cycle_generator

    g = cycle_generator(5, 0)
    cfg = model.config
    v0 = torch.randn((1, 5, cfg.video_tokens, cfg.video_dim), generator=g)[0].numpy()
    a0 = torch.randn((1, 5, cfg.chunk_len, cfg.action_dim), generator=g)[0].numpy()
    ref_v, ref_a = reference_cycle(model, v0, a0, obs, np.arange(10, -1, -1) / 10, lambda t: init_levels(t, 5))
    np.testing.assert_allclose(out.action_chunk, ref_a[0], atol=1e-5)
    np.testing.assert_allclose(out.window.actions[:-1], ref_a[1:], atol=1e-5)


def rollout(model, method, seed, n=4):
    s = WindowSampler(model, method=method, seed=seed)
    return [s.next_chunk(o) for o in observations(model.config, n)]


@pytest.mark.parametrize("method", ["rolling", "joint", "fast"])
def test_same_seed_gives_bitwise_identical_chunks_and_other_seeds_differ(model, method):
    a, b, c = rollout(model, method, 11), rollout(model, method, 11), rollout(model, method, 12)
    assert all(x.tobytes() == y.tobytes() for x, y in zip(a, b))
    assert not np.array_equal(a[-1], c[-1])


def test_sampler_never_touches_the_global_rng(model):
    state = torch.get_rng_state()
    rollout(model, "rolling", 1, n=2)
    assert torch.equal(state, torch.get_rng_state())


def test_window_state_roundtrips_through_numpy_losslessly(model):
    s = WindowSampler(model, seed=2)
    w = s.cycle(s.blank_window(), observations(model.config, 1)[0], 0).window
    vec = w.to_vector()
    assert vec.dtype == np.float32 and vec.shape == (s.window_vector_size,)
    for v in (vec, vec.astype(np.float64)):  # Drake discrete state is float64
        back = WindowState.from_vector(v, s.video_shape, s.action_shape)
        assert back.initialized and back.video.tobytes() == w.video.tobytes()
        assert back.actions.tobytes() == w.actions.tobytes()
    with pytest.raises(ValueError, match="entries"):
        WindowState.from_vector(vec[:-1], s.video_shape, s.action_shape)


def test_window_cycle_index_and_seed_fully_determine_the_future(model):
    """Resume from a numpy (float64) copy of the state mid-episode: identical chunks to an uninterrupted run."""
    obs = observations(model.config, 4)
    s = WindowSampler(model, seed=9)
    full = [s.next_chunk(o) for o in obs]
    f = WindowSampler(model, seed=123)  # a different object; the seed is passed explicitly
    window = f.blank_window()
    for i, o in enumerate(obs):
        out = f.cycle(window, o, i, seed=9)
        assert out.action_chunk.tobytes() == full[i].tobytes()
        window = WindowState.from_vector(out.window.to_vector().astype(np.float64), f.video_shape, f.action_shape)


def test_packed_float64_state_drives_the_functional_core(model):
    """The LeafSystem pattern: all that is carried between cycles is one float64 vector."""
    obs = observations(model.config, 3)
    ref = WindowSampler(model, seed=21)
    expected = [ref.next_chunk(o) for o in obs]
    s = WindowSampler(model)
    state = s.pack_state(s.blank_window(), 0, 21)
    assert state.dtype == np.float64 and state.shape == (s.state_vector_size,)
    for o, e in zip(obs, expected):
        window, c, seed = s.unpack_state(state)
        out = s.cycle(window, o, c, seed)
        assert out.action_chunk.tobytes() == e.tobytes()
        state = s.pack_state(out.window, c + 1, seed)
    with pytest.raises(ValueError, match="seed"):
        s.pack_state(s.blank_window(), 0, 2 ** 60)


def test_same_seed_is_bitwise_identical_in_a_subprocess(model, tmp_path):
    save_checkpoint(tmp_path / "ck", model)
    obs = observations(model.config, 3)
    s = WindowSampler(model, seed=4)
    here = np.stack([s.next_chunk(o) for o in obs])
    script = textwrap.dedent(f"""
        import numpy as np, sys
        sys.path.insert(0, {str(REPO)!r})
        from rwam_drake.wam import load_checkpoint, WindowSampler, Observation, set_torch_threads
        set_torch_threads(1)
        model, cfg, _ = load_checkpoint({str(tmp_path / 'ck')!r})
        rng = np.random.default_rng(0)
        s = WindowSampler(model, seed=4)
        out = []
        for _ in range(3):
            o = Observation(rng.standard_normal((cfg.video_tokens, cfg.video_dim)).astype(np.float32),
                            rng.standard_normal(cfg.state_dim).astype(np.float32), "put the doll in the box")
            out.append(s.next_chunk(o))
        np.save({str(tmp_path / 'out.npy')!r}, np.stack(out))
    """)
    subprocess.run([sys.executable, "-c", script], check=True, timeout=120)
    there = np.load(tmp_path / "out.npy")
    assert here.tobytes() == there.tobytes()


def test_invalid_window_steps_and_chunk_length_raise_value_errors(model):
    with pytest.raises(ValueError, match="multiple"):
        WindowSampler(model, num_steps=7)
    with pytest.raises(ValueError, match="window"):
        WindowSampler(model, window=0)
    with pytest.raises(ValueError, match="method"):
        WindowSampler(model, method="magic")
    with pytest.raises(ValueError, match="chunk_len"):
        WAM_T(chunk_len=0)
    s = WindowSampler(model)
    with pytest.raises(ValueError, match="window must hold"):
        s.cycle(WindowState(np.zeros((2, 1, 1), np.float32), np.zeros((2, 1, 1), np.float32)),
                observations(model.config, 1)[0], 0)


def test_other_windows_share_the_same_weights(model):
    s = WindowSampler(model, window=2, num_steps=8)
    for i, o in enumerate(observations(model.config, 3)):
        s.next_chunk(o)
        assert s.last_info["model_evals"] == (8 if i == 0 else 4)
        assert s.last_video.shape[0] == 2


@pytest.mark.parametrize("method", ["rolling", "joint", "fast"])
def test_the_noise_scale_multiplies_every_fresh_draw_and_zero_makes_sampling_deterministic(model, method):
    obs = observations(model.config, 3)

    def chunks(seed, scale):
        s = WindowSampler(model, method=method, seed=seed, noise_scale=scale)
        return [s.next_chunk(o) for o in obs], s.window

    a, _ = chunks(1, 0.0)
    b, _ = chunks(2, 0.0)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))  # no noise: the seed no longer matters
    c, _ = chunks(1, 1.0)
    d, _ = chunks(2, 1.0)
    assert not np.allclose(c[0], d[0])
    if method == "rolling":  # the chunk appended at sigma = 1 is the scaled draw
        _, w1 = chunks(1, 1.0)
        _, w_half = chunks(1, 0.5)
        np.testing.assert_allclose(w_half.actions[-1], 0.5 * w1.actions[-1], rtol=1e-6)
        np.testing.assert_allclose(w_half.video[-1], 0.5 * w1.video[-1], rtol=1e-6)
    with pytest.raises(ValueError, match="noise_scale"):
        WindowSampler(model, method=method, noise_scale=-0.1)


@pytest.mark.parametrize("method", ["rolling", "joint", "fast"])
def test_cached_noise_level_modulations_give_the_uncached_chunks_bitwise(method):
    """The sampler computes each noise level's modulations once; an evaluation without the cache gives
    the same bits, and a change of the weights (in place, as an optimizer step does) is seen at once."""
    model = make_model()
    obs = observations(model.config, 4)
    cached = WindowSampler(model, method=method, seed=2)
    first = [cached.next_chunk(o) for o in obs]
    uncached = WindowSampler(model, method=method, seed=2)
    uncached._levels = lambda s, n_video: None  # denoise computes the levels itself
    assert all(np.array_equal(a, uncached.next_chunk(o)) for a, o in zip(first, obs))
    with torch.no_grad():
        model.blocks[0].action.ada[-1].weight.add_(0.5)
    cached.reset(2)
    fresh = WindowSampler(model, method=method, seed=2)
    changed = [cached.next_chunk(o) for o in obs]
    assert all(np.array_equal(a, fresh.next_chunk(o)) for a, o in zip(changed, obs))
    assert not np.array_equal(changed[0], first[0])
    ada = model.blocks[0].action.ada[-1]  # a replaced parameter (a new tensor, not an in-place change)
    ada.weight = torch.nn.Parameter(ada.weight.detach() - 0.5)
    cached.reset(2)
    fresh = WindowSampler(model, method=method, seed=2)
    assert all(np.array_equal(cached.next_chunk(o), fresh.next_chunk(o)) for o in obs)


def test_the_still_world_replaces_the_carried_video_by_the_noised_observation(model):
    """imagination="still": every rolling cycle denoises from the current latent at each chunk's level,
    whatever video the window carried; the actions differ from the carried sampler's, the first cycle not."""
    obs = observations(model.config, 3)
    carried, still = (WindowSampler(model, seed=4, imagination=m) for m in ("carried", "still"))
    first = [s.cycle(s.blank_window(), obs[0], 0) for s in (carried, still)]
    assert np.array_equal(first[0].action_chunk, first[1].action_chunk)  # initialization: nothing carried yet
    window = first[0].window
    a = still.cycle(window, obs[1], 1)
    scrambled = WindowState(np.random.default_rng(0).standard_normal(window.video.shape).astype(np.float32),
                            window.actions, True)
    b = still.cycle(scrambled, obs[1], 1)  # the carried video is never read
    assert np.array_equal(a.action_chunk, b.action_chunk)
    assert not np.array_equal(a.action_chunk, carried.cycle(window, obs[1], 1).action_chunk)
    sigma = rolling_levels(1.0, still.W, still.rho)
    world = still.still_world(obs[1], sigma, 4, 1).numpy()[0]
    eps = torch.randn((1,) + still.video_shape, generator=cycle_generator(4, 1, stream=1)).numpy()[0]
    s = sigma.astype(np.float32)[:, None, None]
    np.testing.assert_allclose(world, (1 - s) * obs[1].latent + s * eps, rtol=1e-6, atol=1e-6)
    assert sigma[0] < 1 and not np.allclose(world, world[0])  # chunks at their own levels
    with pytest.raises(ValueError, match="imagination"):
        WindowSampler(model, imagination="none")


def test_rolling_without_video_carries_only_action_chunks_and_refuses_a_still_world():
    model = make_model(future_video=False)
    sampler = WindowSampler(model, seed=3)
    window = sampler.blank_window()
    assert window.video.shape[0] == 0 and window.actions.shape[0] == model.config.window
    for k, obs in enumerate(observations(model.config, 3)):
        out = sampler.cycle(window, obs, k)
        assert out.predicted_video.shape[0] == 0 and out.window.video.shape[0] == 0
        assert out.info["mode"] == ("init" if k == 0 else "rolling") and np.all(np.isfinite(out.action_chunk))
        window = out.window
    with pytest.raises(ValueError, match="carries none"):
        WindowSampler(model, imagination="still")
