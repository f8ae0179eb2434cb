"""Specification of the Mixture-of-Transformers denoiser: attention mask, caching, adaLN-Zero, checkpoints."""

import json

import numpy as np
import pytest
import torch

from rwam_drake.wam.presets import WAM_T
from rwam_drake.wam import (DenoiserOutput, MoTDenoiser, WamConfig, attention_bias, attention_mask, context_flops, denoiser_flops,
                            load_checkpoint, save_checkpoint, set_torch_threads, tokenize)

set_torch_threads(1)
W = 3


def make_model(**changes) -> MoTDenoiser:
    torch.manual_seed(0)
    model = MoTDenoiser(WAM_T(window=W, num_steps=6, **changes)).eval()
    with torch.no_grad():  # leave the zero init so that every path carries signal
        for p in model.parameters():
            p.add_(0.3 * torch.randn_like(p))
    return model


def make_inputs(cfg: WamConfig, chunks: int = W, B: int = 2, seed: int = 1):
    g = torch.Generator().manual_seed(seed)
    text = torch.from_numpy(np.stack([tokenize("pick up the red cube", cfg.text_vocab, cfg.text_len),
                                      tokenize("stack plates", cfg.text_vocab, cfg.text_len)]))[:B]
    return dict(
        obs_latent=torch.randn(B, cfg.video_tokens, cfg.video_dim, generator=g),
        text_ids=text,
        state=torch.randn(B, cfg.state_dim, generator=g),
        video=torch.randn(B, chunks, cfg.video_tokens, cfg.video_dim, generator=g),
        actions=torch.randn(B, chunks, cfg.chunk_len, cfg.action_dim, generator=g),
        sigma=torch.rand(B, chunks, generator=g),
    )


def run(model, x, **kw):
    with torch.no_grad():
        return model(x["obs_latent"], x["text_ids"], x["state"], x["video"], x["actions"], x["sigma"], **kw)


def test_fresh_model_outputs_zero_velocity_adaln_zero():
    model = MoTDenoiser(WAM_T())
    x = make_inputs(model.config, chunks=model.config.window)
    v, a = run(model, x)
    assert torch.count_nonzero(v) == 0 and torch.count_nonzero(a) == 0
    for blk in model.blocks:
        assert torch.count_nonzero(blk.video.ada[-1].weight) == 0 and torch.count_nonzero(blk.action.ada[-1].weight) == 0


def test_output_shapes_are_one_velocity_per_video_token_and_per_action():
    model = make_model()
    cfg = model.config
    v, a = run(model, make_inputs(cfg))
    assert v.shape == (2, W, cfg.video_tokens, cfg.video_dim)
    assert a.shape == (2, W, cfg.chunk_len, cfg.action_dim)


def test_both_paths_return_one_named_pair_whatever_the_flags():
    model = make_model()
    x = make_inputs(model.config)
    with torch.no_grad():
        ctx = model.encode_context(x["obs_latent"], x["text_ids"], x["state"])
        for video in (x["video"], None):
            for see in (True, False):
                outs = (model(x["obs_latent"], x["text_ids"], x["state"], video, x["actions"], x["sigma"],
                              actions_see_video=see),
                        model.denoise(ctx, video, x["actions"], x["sigma"], actions_see_video=see))
                for out in outs:
                    assert type(out) is DenoiserOutput and len(out) == 2
                    v, a = out
                    assert v is out.video and a is out.action and (v is None) == (video is None)


@pytest.mark.parametrize("chunks,with_video", [(W, True), (1, True), (1, False)])
def test_cached_context_path_matches_single_pass(chunks, with_video):
    """encode_context + denoise (the per-cycle K/V cache) equals the uncached forward up to float32 rounding:
    within 2e-4 of the output's scale (the summation order differs between CPUs: 3e-5 of it on an AVX2 EPYC)."""
    close = lambda u, ref: (u - ref).abs().max() <= 2e-4 * ref.abs().max()  # noqa: E731
    model = make_model()
    x = make_inputs(model.config, chunks=chunks)
    video = x["video"] if with_video else None
    with torch.no_grad():
        v_ref, a_ref = model(x["obs_latent"], x["text_ids"], x["state"], video, x["actions"], x["sigma"])
        ctx = model.encode_context(x["obs_latent"], x["text_ids"], x["state"])
        for _ in range(2):  # the same cache serves several denoising steps
            v, a = model.denoise(ctx, video, x["actions"], x["sigma"])
            assert close(a, a_ref)
            if with_video:
                assert close(v, v_ref)
            else:
                assert v is None and v_ref is None


def test_perturbing_any_action_token_changes_no_video_output():
    for a2a in (False, True):
        model = make_model(a2a_bidirectional=a2a)
        x = make_inputs(model.config)
        v0, a0 = run(model, x)
        y = dict(x, actions=x["actions"] + 5.0 * torch.randn_like(x["actions"]))
        v1, a1 = run(model, y)
        assert torch.equal(v0, v1)  # exactly: masked keys get weight exactly 0
        assert not torch.allclose(a0, a1)


def test_within_chunk_attention_isolates_action_chunks():
    model = make_model(a2a_bidirectional=False)
    x = make_inputs(model.config)
    _, a0 = run(model, x)
    for j in range(W):
        acts = x["actions"].clone()
        acts[:, j] += 5.0
        _, a1 = run(model, dict(x, actions=acts))
        others = [k for k in range(W) if k != j]
        assert torch.equal(a0[:, others], a1[:, others]), j
        assert not torch.allclose(a0[:, j], a1[:, j])


def test_a2a_bidirectional_lets_action_chunks_influence_each_other():
    model = make_model(a2a_bidirectional=True)
    x = make_inputs(model.config)
    _, a0 = run(model, x)
    acts = x["actions"].clone()
    acts[:, 0] += 5.0
    _, a1 = run(model, dict(x, actions=acts))
    assert (a0[:, 1:] - a1[:, 1:]).abs().max() > 1e-3


def test_observation_features_ignore_noisy_tokens_but_see_text_and_state():
    model = make_model()
    x = make_inputs(model.config)
    seen = []  # a probe's way in: the last block returns (video tokens, action tokens, kv); obs is chunk 0
    hook = model.blocks[-1].register_forward_hook(lambda mod, inp, out: seen.append(out[0][:, 0]))
    run(model, x)
    run(model, dict(x, video=x["video"] + 3.0, actions=x["actions"] - 3.0, sigma=torch.rand_like(x["sigma"])))
    run(model, dict(x, state=x["state"] + 1.0))
    hook.remove()
    h0, h1, h2 = seen
    assert torch.equal(h0, h1)
    assert not torch.allclose(h0, h2)


def test_actions_attend_to_future_video_unless_disabled():
    model = make_model()
    x = make_inputs(model.config)
    y = dict(x, video=x["video"] + 2.0)
    _, a0 = run(model, x)
    _, a1 = run(model, y)
    assert not torch.allclose(a0, a1)
    _, b0 = run(model, x, actions_see_video=False)
    _, b1 = run(model, y, actions_see_video=False)
    assert torch.equal(b0, b1)


def test_a_retired_config_field_loads_at_its_old_default_and_is_refused_otherwise(tmp_path):
    model = make_model()
    d = save_checkpoint(tmp_path / "ck", model)
    meta = json.loads((d / "config.json").read_text())
    meta["config"]["state_adaln"] = False  # as every checkpoint before its retirement wrote it
    (d / "config.json").write_text(json.dumps(meta))
    loaded, cfg, _ = load_checkpoint(d, expected_config=model.config)
    assert cfg == model.config and not hasattr(cfg, "state_adaln")
    for t0, t1 in zip(run(model, make_inputs(cfg)), run(loaded, make_inputs(cfg))):
        assert torch.equal(t0, t1)
    meta["config"]["state_adaln"] = True
    (d / "config.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="state_adaln was retired; this checkpoint needs rwam_drake at commit 126b3c3"):
        load_checkpoint(d)
    assert "state_adaln" not in WamConfig.ARCH_FIELDS


def test_noise_level_modulates_outputs_per_chunk():
    model = make_model()
    x = make_inputs(model.config)
    v0, a0 = run(model, x)
    sig = x["sigma"].clone()
    sig[:, 2] = 0.99
    v1, a1 = run(model, dict(x, sigma=sig))
    assert not torch.allclose(v0[:, 2], v1[:, 2]) and not torch.allclose(a0[:, 2], a1[:, 2])
    _, b0 = run(model, x, actions_see_video=False)
    _, b1 = run(model, dict(x, sigma=sig), actions_see_video=False)
    assert torch.equal(b0[:, :2], b1[:, :2])  # without video, only chunk 2's own actions feel its sigma


def test_attention_mask_blocks_match_the_paper():
    Tv, K, C = 2, 3, 2
    m = attention_mask(Tv, C, Tv, C, K)
    obs, vid, act = slice(0, Tv), slice(Tv, Tv + C * Tv), slice(Tv + C * Tv, None)
    assert m[obs, obs].all() and not m[obs, vid].any() and not m[obs, act].any()
    assert m[vid, obs].all() and m[vid, vid].all() and not m[vid, act].any()
    assert m[act, obs].all() and m[act, vid].all()
    block = torch.block_diag(*[torch.ones(K, K, dtype=torch.bool)] * C)
    assert torch.equal(m[act, act], block)
    assert attention_mask(Tv, C, Tv, C, K, a2a_bidirectional=True)[act, act].all()
    assert torch.equal(attention_mask(Tv, C, Tv, C, K, obs_queries=False), m[Tv:])


def test_tokenizer_is_deterministic_lowercased_and_padded():
    a = tokenize("Pick up the RED cube!", 64, 8)
    assert a.dtype == np.int64 and a.shape == (8,)
    np.testing.assert_array_equal(a, tokenize("pick up the red cube", 64, 8))
    assert (a[:5] > 0).all() and (a[5:] == 0).all() and (a < 64).all()


def test_flop_count_grows_with_window_and_video():
    cfg = WamConfig()
    assert denoiser_flops(cfg, 5) > 4 * denoiser_flops(cfg, 1) > 0
    assert denoiser_flops(cfg, 1, with_video=False) < denoiser_flops(cfg, 1)
    assert context_flops(cfg) > 0


def test_flops_and_threads_live_beside_the_model_not_in_it():
    from rwam_drake.wam import flops, model, threads

    assert threads.set_torch_threads is set_torch_threads and flops.denoiser_flops is denoiser_flops
    assert not hasattr(model, "set_torch_threads") and not hasattr(model, "denoiser_flops")
    with pytest.raises(ValueError, match="threads"):
        set_torch_threads(0)


def test_checkpoint_roundtrip_rebuilds_an_identical_model(tmp_path):
    model = make_model()
    save_checkpoint(tmp_path / "ck", model, model.config, extra={"step": 7})
    assert sorted(p.name for p in (tmp_path / "ck").iterdir()) == ["config.json", "model.safetensors"]
    loaded, cfg, extra = load_checkpoint(tmp_path / "ck", expected_config=model.config)
    assert cfg == model.config and extra == {"step": 7}
    x = make_inputs(cfg)
    for t0, t1 in zip(run(model, x), run(loaded, x)):
        assert torch.equal(t0, t1)


def test_checkpoint_errors_name_the_missing_file_or_mismatching_field(tmp_path):
    model = make_model()
    d = save_checkpoint(tmp_path / "ck", model)
    with pytest.raises(ValueError, match="video_width"):
        load_checkpoint(d, expected_config=model.config.replace(video_width=64))
    meta = json.loads((d / "config.json").read_text())
    meta["config"]["depth"] = 3
    (d / "config.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="blocks.2"):
        load_checkpoint(d)
    meta["config"]["bogus_field"] = 1
    (d / "config.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="bogus_field"):
        load_checkpoint(d)
    (d / "model.safetensors").unlink()
    with pytest.raises(FileNotFoundError, match="model.safetensors"):
        load_checkpoint(d)


def test_invalid_configs_raise_value_errors_naming_the_field():
    for field, value in (("window", 0), ("chunk_len", 0), ("num_steps", 7), ("method", "magic")):
        with pytest.raises(ValueError, match=field):
            WamConfig(**{field: value})


def test_fast_wam_denoising_runs_no_video_expert_layers():
    model = make_model()
    x = make_inputs(model.config, chunks=1)
    calls = []
    hooks = [blk.video.qkv.register_forward_hook(lambda *a: calls.append(1)) for blk in model.blocks]
    with torch.no_grad():
        ctx = model.encode_context(x["obs_latent"], x["text_ids"], x["state"])
        assert len(calls) == model.config.depth  # the observation is encoded once per cycle
        model.denoise(ctx, None, x["actions"], x["sigma"])
    for h in hooks:
        h.remove()
    assert len(calls) == model.config.depth  # denoising touched no video-expert projection


def test_core_imports_no_pydrake():
    import subprocess
    import sys

    code = "import sys, rwam_drake.wam, rwam_drake.experiments.bench; assert 'pydrake' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


def test_attention_bias_is_the_boolean_mask_as_zero_or_minus_infinity():
    mask = attention_mask(4, 2, 4, 2, 3)
    bias = attention_bias(4, 2, 4, 2, 3, False, True, True)
    assert bias.dtype == torch.float32 and torch.equal(bias == 0, mask) and torch.isneginf(bias[~mask]).all()


def test_both_passes_build_every_tensor_on_the_batchs_device():
    """Nothing is made on the CPU behind a GPU batch's back (the meta device stands in for CUDA here)."""
    cfg = WAM_T()
    net, B, C = MoTDenoiser(cfg).to("meta"), 2, W
    z = lambda *shape: torch.zeros(*shape, device="meta")
    obs, state, sigma = z(B, cfg.video_tokens, cfg.video_dim), z(B, cfg.state_dim), z(B, C)
    text = torch.ones(B, 5, dtype=torch.long, device="meta")
    video, actions = z(B, C, cfg.video_tokens, cfg.video_dim), z(B, C, cfg.chunk_len, cfg.action_dim)
    assert net(obs, text, state, video, actions, sigma).action.device.type == "meta"
    ctx = net.encode_context(obs, text, state)
    assert net.denoise(ctx, video, actions, sigma).action.device.type == "meta"


def test_attention_under_a_cpus_bf16_autocast_runs_in_fp32_and_is_plain_sdpa_outside_it():
    """train --precision bf16's premise: the CPU's bf16 flash-attention backward is slower than fp32's."""
    import torch.nn.functional as F
    from rwam_drake.wam.model import attend
    g = torch.Generator().manual_seed(0)
    q, k, v = (torch.randn(2, 2, 9, 8, generator=g) for _ in range(3))
    bias = torch.zeros(9, 9).masked_fill_(torch.rand(9, 9, generator=g) < 0.3, float("-inf")).fill_diagonal_(0.0)
    assert torch.equal(attend(q, k, v, bias), F.scaled_dot_product_attention(q, k, v, attn_mask=bias))
    with torch.autocast("cpu", dtype=torch.bfloat16):
        out = attend(q.bfloat16(), k.bfloat16(), v.bfloat16(), bias)
    assert out.dtype == torch.float32
    assert torch.equal(out, F.scaled_dot_product_attention(q.bfloat16().float(), k.bfloat16().float(),
                                                           v.bfloat16().float(), attn_mask=bias))
