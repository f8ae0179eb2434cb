"""Specification of the training objective, eqs. (6)-(8), and its noise-mixture ablations."""

import numpy as np
import pytest
import torch

from rwam_drake.wam.presets import WAM_T
from rwam_drake.wam import MoTDenoiser, WamConfig, flow_matching_loss, sample_noise_profile, set_torch_threads
from rwam_drake.wam.loss import MODE_CONSTANT, MODE_INIT, MODE_RANDOM, MODE_ROLLING, noise_weight
from rwam_drake.wam.schedule import init_levels, rolling_levels

set_torch_threads(1)
W = 5


def toy_batch(cfg: WamConfig, B: int = 4, seed: int = 0) -> dict:
    g = torch.Generator().manual_seed(seed)
    return dict(obs_latent=torch.randn(B, cfg.video_tokens, cfg.video_dim, generator=g),
                text_ids=torch.randint(1, cfg.text_vocab, (B, cfg.text_len), generator=g),
                state=torch.randn(B, cfg.state_dim, generator=g),
                video=torch.randn(B, W, cfg.video_tokens, cfg.video_dim, generator=g),
                actions=torch.randn(B, W, cfg.chunk_len, cfg.action_dim, generator=g))


def test_levels_follow_the_selected_schedule_per_sample():
    cfg = WAM_T()
    p = sample_noise_profile(64, W, cfg, torch.Generator().manual_seed(0))
    for i in range(64):
        tau = float(p.tau[i])
        ref = rolling_levels(tau, W) if p.mode[i] == MODE_ROLLING else init_levels(tau, W)
        np.testing.assert_allclose(p.sigma[i].numpy(), ref, atol=1e-6)


def test_activity_mask_drops_exactly_the_init_chunks_held_at_pure_noise():
    cfg = WAM_T(beta=0.0)  # initialization mode only
    p = sample_noise_profile(2000, W, cfg, torch.Generator().manual_seed(1))
    j = torch.arange(W)
    held = p.tau[:, None] + j[None, :] / W >= 1.0
    assert torch.equal(p.active == 0, held)
    assert torch.all(p.sigma[held] == 1.0) and torch.all(p.sigma[~held] < 1.0)
    assert torch.all(p.active[:, 0] == 1)  # chunk 1 always trains
    rolling = sample_noise_profile(2000, W, WAM_T(beta=1.0), torch.Generator().manual_seed(1))
    assert torch.all(rolling.active == 1)  # rolling chunks are never masked


def test_mode_probabilities_are_beta_and_one_minus_beta():
    p = sample_noise_profile(20000, W, WAM_T(), torch.Generator().manual_seed(2))
    frac = (p.mode == MODE_ROLLING).float().mean().item()
    assert abs(frac - 0.8) < 0.015  # ~5 standard errors
    assert torch.all((p.mode == MODE_ROLLING) | (p.mode == MODE_INIT))


@pytest.mark.parametrize("mix,code", [("constant", MODE_CONSTANT), ("random", MODE_RANDOM)])
def test_noise_mixture_replaces_a_fraction_p_of_rolling_samples(mix, code):
    cfg = WAM_T(noise_mix=mix, noise_mix_p=0.5)
    p = sample_noise_profile(20000, W, cfg, torch.Generator().manual_seed(3))
    fr = {m: (p.mode == m).float().mean().item() for m in (MODE_INIT, MODE_ROLLING, code)}
    assert abs(fr[MODE_INIT] - 0.2) < 0.015  # initialization training unchanged
    assert abs(fr[MODE_ROLLING] - 0.4) < 0.015 and abs(fr[code] - 0.4) < 0.015
    alt = p.sigma[p.mode == code]
    spread = (alt.max(dim=1).values - alt.min(dim=1).values)
    if mix == "constant":
        assert torch.all(spread == 0)  # one shared level across chunks
    else:
        assert torch.all(spread > 0)  # a separate level per chunk
        assert not torch.all(alt[:, 1:] >= alt[:, :-1])  # not the staggered profile
    assert torch.all(p.active[p.mode == code] == 1)


class OracleModel(torch.nn.Module):
    """Recovers eps from the noisy input (knowing the clean batch) and predicts ``scale * (eps - x)``."""

    def __init__(self, cfg, batch, scale):
        super().__init__()
        self.config, self.batch, self.scale, self.seen = cfg, batch, scale, {}

    def forward(self, obs, text, state, noisy_v, noisy_a, sigma, actions_see_video=True):
        s = sigma[:, :, None, None]
        self.seen["sigma"] = sigma
        eps_v = (noisy_v - (1 - s) * self.batch["video"]) / s
        eps_a = (noisy_a - (1 - s) * self.batch["actions"]) / s
        return self.scale * (eps_v - self.batch["video"]), self.scale * (eps_a - self.batch["actions"])


def test_target_is_eps_minus_x_on_the_flow_path():
    cfg = WAM_T()
    batch = toy_batch(cfg, B=8)
    loss, _ = flow_matching_loss(OracleModel(cfg, batch, 1.0), batch, torch.Generator().manual_seed(0))
    assert loss.item() < 1e-8
    # predicting zero velocity: loss = (1/W) sum_j b_j (mean|eps_v - v|^2 + mean|eps_a - a|^2), each ~ 1 + 1
    zero = OracleModel(cfg, batch, 0.0)
    loss0, stats = flow_matching_loss(zero, batch, torch.Generator().manual_seed(0))
    g = torch.Generator().manual_seed(0)
    prof = sample_noise_profile(8, W, cfg, g)
    eps_v = torch.randn(batch["video"].shape, generator=g)
    eps_a = torch.randn(batch["actions"].shape, generator=g)
    lv = ((eps_v - batch["video"]) ** 2).mean(dim=(2, 3))
    la = ((eps_a - batch["actions"]) ** 2).mean(dim=(2, 3))
    expected = (prof.active * (lv + la)).sum(1).div(W).mean()
    torch.testing.assert_close(loss0, expected)
    torch.testing.assert_close(zero.seen["sigma"], prof.sigma)


def test_modality_weights_and_noise_weighting_enter_the_objective():
    cfg = WAM_T()
    batch = toy_batch(cfg, B=8)
    zero = OracleModel(cfg, batch, 0.0)
    full, st = flow_matching_loss(zero, batch, torch.Generator().manual_seed(0))
    only_v, _ = flow_matching_loss(zero, batch, torch.Generator().manual_seed(0), cfg.replace(lambda_action=0.0))
    torch.testing.assert_close(only_v, st["loss_video"])
    weighted, _ = flow_matching_loss(zero, batch, torch.Generator().manual_seed(0),
                                     cfg.replace(weighting="one_minus_sigma"))
    assert weighted < full
    s = torch.tensor([0.0, 0.25, 1.0])
    torch.testing.assert_close(noise_weight(s), torch.ones(3))
    torch.testing.assert_close(noise_weight(s, "one_minus_sigma"), 1 - s)


def test_tiny_model_loss_decreases_on_a_fixed_toy_batch():
    torch.manual_seed(0)
    cfg = WAM_T()
    model = MoTDenoiser(cfg)
    batch = toy_batch(cfg, B=4)
    opt = torch.optim.AdamW(model.parameters(), lr=3e-3, weight_decay=1e-2)

    def loss_at(seed):
        return flow_matching_loss(model, batch, torch.Generator().manual_seed(seed))[0]

    with torch.no_grad():
        before = np.mean([loss_at(s).item() for s in range(4)])
    for step in range(60):
        loss = loss_at(step % 4)  # fixed batch, a fixed cycle of 4 noise draws
        opt.zero_grad()
        loss.backward()
        opt.step()
    with torch.no_grad():
        after = np.mean([loss_at(s).item() for s in range(4)])
    assert after < 0.7 * before, (before, after)


def test_fast_wam_training_hides_future_video_from_actions():
    cfg = WAM_T(method="fast")
    batch = toy_batch(cfg, B=2)
    seen = {}

    class Spy(OracleModel):
        def forward(self, *a, actions_see_video=True):
            seen["flag"] = actions_see_video
            return super().forward(*a)

    flow_matching_loss(Spy(cfg, batch, 1.0), batch, torch.Generator().manual_seed(0))
    assert seen["flag"] is False


def test_the_video_ablation_gives_the_model_no_video_tokens_and_no_video_loss():
    cfg = WAM_T(future_video=False)
    batch = toy_batch(cfg, B=2)
    model = MoTDenoiser(cfg)
    seen = {}
    orig = model.forward
    model.forward = lambda obs, ids, state, video, *a, **k: (seen.setdefault("video", video), orig(obs, ids, state, video, *a, **k))[1]
    loss, stats = flow_matching_loss(model, batch, torch.Generator().manual_seed(0))
    assert seen["video"] is None and float(stats["loss_video"]) == 0.0 and float(loss) > 0


def test_action_lag_noises_the_actions_of_a_share_of_rolling_samples_at_the_next_chunks_level():
    cfg = WAM_T(action_lag_p=0.5)
    p = sample_noise_profile(20000, W, cfg, torch.Generator().manual_seed(4))
    rolling, init = p.mode == MODE_ROLLING, p.mode == MODE_INIT
    lagged = (p.sigma_action != p.sigma).any(dim=1)
    assert not lagged[init].any()  # initialization samples keep one level per chunk
    assert abs(lagged[rolling].float().mean().item() - 0.5) < 0.015
    sv, sa = p.sigma[lagged], p.sigma_action[lagged]
    assert torch.equal(sa[:, :-1], sv[:, 1:]) and torch.all(sa[:, -1] == 1.0)  # one chunk on; past the window: noise
    assert torch.all(sa >= sv)  # the video beside each action chunk is the cleaner
    # the video's levels, the modes and tau are those of the default's draw: only the actions' levels differ
    base = sample_noise_profile(20000, W, WAM_T(), torch.Generator().manual_seed(4))
    assert base.sigma_action is None
    assert torch.equal(base.sigma, p.sigma) and torch.equal(base.mode, p.mode) and torch.equal(base.tau, p.tau)


def test_action_lag_reaches_the_model_and_the_actions_target_at_their_own_level():
    cfg = WAM_T(action_lag_p=1.0, beta=1.0, action_lag=2)
    batch = toy_batch(cfg, B=4)

    class Lagged(OracleModel):
        def forward(self, obs, text, state, noisy_v, noisy_a, sigma, actions_see_video=True, sigma_action=None):
            self.seen["sigma_action"] = sigma_action
            sa = sigma_action[:, :, None, None].clamp(max=1 - 1e-6)  # the oracle's eps is undefined at pure noise
            eps_a = (noisy_a - (1 - sa) * self.batch["actions"]) / sa
            pv, _ = super().forward(obs, text, state, noisy_v, noisy_a, sigma)
            return pv, eps_a - self.batch["actions"]

    oracle = Lagged(cfg, batch, 1.0)
    loss, _ = flow_matching_loss(oracle, batch, torch.Generator().manual_seed(0))
    assert oracle.seen["sigma_action"] is not None and loss.item() < 1e-6
    sv, sa = oracle.seen["sigma"], oracle.seen["sigma_action"]
    assert torch.equal(sa[:, :-2], sv[:, 2:]) and torch.all(sa[:, -2:] == 1.0)
    # the real model takes the actions' levels through their own adaLN embedding
    model = MoTDenoiser(cfg)
    l1, _ = flow_matching_loss(model, batch, torch.Generator().manual_seed(0))
    l0, _ = flow_matching_loss(model, batch, torch.Generator().manual_seed(0), cfg.replace(action_lag_p=0.0))
    assert torch.isfinite(l1) and l1.item() != l0.item()
    with pytest.raises(ValueError, match="action_lag_p"):
        WAM_T(action_lag_p=1.5)


def test_action_lag_leaves_the_noise_mixtures_alternatives_and_the_default_objective_alone():
    p = sample_noise_profile(4000, W, WAM_T(action_lag_p=1.0, noise_mix="random", noise_mix_p=0.5),
                             torch.Generator().manual_seed(5))
    lagged = (p.sigma_action != p.sigma).any(dim=1)
    assert torch.equal(lagged, p.mode == MODE_ROLLING)  # every plain rolling sample, no alternative one
    # the default objective is eq. (8) with one level per chunk, to the bit
    cfg = WAM_T(weighting="one_minus_sigma")
    batch, model = toy_batch(cfg, B=6), MoTDenoiser(cfg)
    loss, _ = flow_matching_loss(model, batch, torch.Generator().manual_seed(0))
    g = torch.Generator().manual_seed(0)
    prof = sample_noise_profile(6, W, cfg, g)
    eps_v = torch.randn(batch["video"].shape, generator=g)
    eps_a = torch.randn(batch["actions"].shape, generator=g)
    s4 = prof.sigma[:, :, None, None]
    pv, pa = model(batch["obs_latent"], batch["text_ids"], batch["state"], (1 - s4) * batch["video"] + s4 * eps_v,
                   (1 - s4) * batch["actions"] + s4 * eps_a, prof.sigma)
    lv = ((pv - (eps_v - batch["video"])) ** 2).mean(dim=(2, 3))
    la = ((pa - (eps_a - batch["actions"])) ** 2).mean(dim=(2, 3))
    assert torch.equal(loss, ((prof.active * (1 - prof.sigma)) * (lv + la)).sum(dim=1).div(W).mean())


def test_with_one_minus_sigma_an_action_chunk_at_pure_noise_weighs_nothing_and_its_video_still_counts():
    cfg = WAM_T(action_lag_p=1.0, beta=1.0, weighting="one_minus_sigma", lambda_video=0.0)
    batch = toy_batch(cfg, B=4)
    zero = OracleModel(cfg, batch, 0.0)
    zero.forward = lambda *a, sigma_action=None, **k: OracleModel.forward(zero, *a[:6])
    full, _ = flow_matching_loss(zero, batch, torch.Generator().manual_seed(0))
    g = torch.Generator().manual_seed(0)
    prof = sample_noise_profile(4, W, cfg, g)
    torch.randn(batch["video"].shape, generator=g)
    eps_a = torch.randn(batch["actions"].shape, generator=g)
    la = ((eps_a - batch["actions"]) ** 2).mean(dim=(2, 3))
    assert torch.all(prof.sigma_action[:, -1] == 1.0)
    torch.testing.assert_close(full, ((1 - prof.sigma_action) * la).sum(1).div(W).mean())  # the last chunk: weight 0
    only_video, _ = flow_matching_loss(zero, batch, torch.Generator().manual_seed(0),
                                       cfg.replace(lambda_video=1.0, lambda_action=0.0))
    assert only_video.item() > 0  # the video of that chunk keeps its own level's weight


def test_state_noise_perturbs_only_the_state_the_model_sees_by_its_std():
    cfg = WAM_T(state_noise=0.3)
    batch = toy_batch(cfg, B=64)
    model = MoTDenoiser(WAM_T())
    seen = {}
    orig = model.forward

    def spy(obs, ids, state, noisy_v, noisy_a, *a, **k):
        seen.update(state=state, noisy_v=noisy_v, noisy_a=noisy_a)
        return orig(obs, ids, state, noisy_v, noisy_a, *a, **k)

    model.forward = spy
    flow_matching_loss(model, batch, torch.Generator().manual_seed(0), cfg)
    on = dict(seen)
    diff = on["state"] - batch["state"]
    assert abs(diff.std().item() - 0.3) < 0.02 and abs(diff.mean().item()) < 0.02
    # off (the default), the model sees the state as given; on, the noisy window is the default's draw to the bit
    flow_matching_loss(model, batch, torch.Generator().manual_seed(0), WAM_T())
    assert seen["state"] is batch["state"]
    assert torch.equal(seen["noisy_v"], on["noisy_v"]) and torch.equal(seen["noisy_a"], on["noisy_a"])
    for bad in (-0.1, float("inf"), float("nan")):
        with pytest.raises(ValueError, match="state_noise"):
            WAM_T(state_noise=bad)
