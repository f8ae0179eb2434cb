"""Training objective of Rolling-WAM, eqs. (6)-(8), with the paper's noise-mixture ablations.

Per sample: tau ~ U(0, 1); rolling mode with probability beta (levels eq. 2), else initialization mode
(levels eq. 4). Ablations (paper, "Training noise mixture"): initialization samples are left unchanged and
a fraction p of the *rolling-mode* samples is replaced by
  * ``noise_mix="constant"``: one shared level sigma(u), u ~ U(0,1), for every chunk    (Constant(p))
  * ``noise_mix="random"``:   an independent level sigma(u_j), u_j ~ U(0,1), per chunk  (Random(p))
so the mode probabilities are init 1-beta, rolling beta(1-p), alternative beta p.

Beyond the paper, ``action_lag_p`` > 0 noises the action chunks of that share of the (plain) rolling-mode samples
more than their video: sigma^a_j = sigma_{j+L} (L = ``action_lag``; 1 past the window), sigma^v_j = sigma_j.

``state_noise`` > 0 adds N(0, state_noise^2) to each sample's (normalized) state: the model sees the state
only to that precision, and has to read finer facts (where the objects lie) off the frame.

Noisy window (eq. 6): X~_j = (1 - sigma_j) X_j + sigma_j eps_j, independent eps for video and actions;
target eps_j - X_j. Per-chunk losses l_j^v, l_j^a (eq. 7) are per-element means of the squared error
within each modality ("video and action losses are averaged separately"). Objective (eq. 8):

    L = mean_batch[ (1/W) sum_j b_j w(sigma_j) (lambda_v l_j^v + lambda_a l_j^a) ]

b_j = 0 exactly for initialization-mode chunks still held at pure noise (tau + (j-1)/W >= 1), else 1.
w(sigma) defaults to 1 ("uniform"); "one_minus_sigma" weights w = 1 - sigma.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from .config import WamConfig
from .model import MoTDenoiser
from .schedule import init_levels_torch, rolling_levels_torch, shifted_sigma_torch

__all__ = ["MODE_INIT", "MODE_ROLLING", "MODE_CONSTANT", "MODE_RANDOM", "NoiseProfile",
           "sample_noise_profile", "noise_weight", "flow_matching_loss"]

MODE_INIT, MODE_ROLLING, MODE_CONSTANT, MODE_RANDOM = 0, 1, 2, 3


@dataclass
class NoiseProfile:
    sigma: torch.Tensor  # (B, W) noise level of each chunk's video (and its actions', unless sigma_action is set)
    active: torch.Tensor  # (B, W) float activity mask b_j
    mode: torch.Tensor  # (B,) long, one of MODE_*
    tau: torch.Tensor  # (B,)
    sigma_action: torch.Tensor | None = None  # (B, W) the action chunks' own levels (the action-lag lever)


def _draw(fn, shape, generator: torch.Generator, device, dtype=None) -> torch.Tensor:
    """``fn`` (torch.rand / randn) drawn on the generator's own device, then moved: a run's CPU-seeded
    stream serves a CUDA run too (a CPU generator cannot fill a CUDA tensor), and CPU runs draw as before."""
    return fn(shape, generator=generator, device=generator.device, dtype=dtype).to(device)


def sample_noise_profile(batch_size: int, W: int, config: WamConfig, generator: torch.Generator,
                         device="cpu") -> NoiseProfile:
    """Draw tau, the mode and the per-chunk levels of a batch (all randomness from ``generator``)."""
    B, rho = int(batch_size), config.rho
    tau = _draw(torch.rand, B, generator, device)
    u_mode = _draw(torch.rand, B, generator, device)
    u_mix = _draw(torch.rand, B, generator, device)
    u_lvl = _draw(torch.rand, (B, W), generator, device)

    rolling = u_mode < config.beta
    mode = torch.where(rolling, MODE_ROLLING, MODE_INIT)
    sigma = torch.where(rolling[:, None], rolling_levels_torch(tau, W, rho), init_levels_torch(tau, W, rho))
    j = torch.arange(W, device=device, dtype=tau.dtype)
    held = (~rolling)[:, None] & (tau[:, None] + j[None, :] / W >= 1.0)  # init chunks at pure noise
    if config.noise_mix != "none" and config.noise_mix_p > 0:
        alt = rolling & (u_mix < config.noise_mix_p)
        if config.noise_mix == "constant":
            alt_sigma = shifted_sigma_torch(u_lvl[:, :1], rho).expand(B, W)
            mode = torch.where(alt, MODE_CONSTANT, mode)
        else:
            alt_sigma = shifted_sigma_torch(u_lvl, rho)
            mode = torch.where(alt, MODE_RANDOM, mode)
        sigma = torch.where(alt[:, None], alt_sigma, sigma)
    sigma_action = None
    if config.action_lag_p > 0:  # drawn only when on: the default's stream of draws is unchanged
        lag = (mode == MODE_ROLLING) & (_draw(torch.rand, B, generator, device) < config.action_lag_p)
        L = config.action_lag
        ahead = torch.cat([sigma[:, L:], sigma.new_ones(B, min(L, W))], dim=1)
        sigma_action = torch.where(lag[:, None], ahead, sigma)
    return NoiseProfile(sigma=sigma, active=(~held).to(sigma.dtype), mode=mode, tau=tau, sigma_action=sigma_action)


def noise_weight(sigma: torch.Tensor, weighting: str = "uniform") -> torch.Tensor:
    """w(sigma) of eq. (8)."""
    if weighting == "uniform":
        return torch.ones_like(sigma)
    if weighting == "one_minus_sigma":
        return 1.0 - sigma
    raise ValueError(f"weighting must be 'uniform' or 'one_minus_sigma', got {weighting!r}")


def flow_matching_loss(model: MoTDenoiser, batch: dict, generator: torch.Generator,
                       config: WamConfig | None = None, profile: NoiseProfile | None = None):
    """Loss of eq. (8) on one batch.

    batch: obs_latent (B, Tv, Dv), text_ids (B, Lt) int64, state (B, state_dim),
           video (B, W, Tv, Dv) clean future latents, actions (B, W, K, A) clean actions.
    For ``config.method == "fast"`` the video is still co-trained but actions do not attend to it; with
    ``config.future_video`` False there are no video tokens and no video loss (``loss_video`` reads 0).
    Returns (loss scalar, stats dict of detached tensors).
    """
    cfg = config or model.config
    video, actions = batch["video"], batch["actions"]
    B, W = actions.shape[:2]
    if video.shape[:2] != (B, W):
        raise ValueError(f"batch['video'] must be (B, W, ...) = ({B}, {W}, ...), got {tuple(video.shape)}")
    prof = profile or sample_noise_profile(B, W, cfg, generator, device=actions.device)
    sig = prof.sigma.to(actions.dtype)
    sig_a = sig if prof.sigma_action is None else prof.sigma_action.to(actions.dtype)
    eps_v = _draw(torch.randn, video.shape, generator, video.device, video.dtype)
    eps_a = _draw(torch.randn, actions.shape, generator, actions.device, actions.dtype)
    s4 = sig[:, :, None, None]
    noisy_v = (1 - s4) * video + s4 * eps_v  # eq. (6)
    s4a = sig_a[:, :, None, None]
    noisy_a = (1 - s4a) * actions + s4a * eps_a
    own = {} if sig_a is sig else {"sigma_action": sig_a}
    state = batch["state"]
    if cfg.state_noise > 0:  # drawn only when on, after the rest: the default's stream of draws is unchanged
        state = state + cfg.state_noise * _draw(torch.randn, state.shape, generator, state.device, state.dtype)
    pred_v, pred_a = model(batch["obs_latent"], batch["text_ids"], state,
                           noisy_v if cfg.future_video else None, noisy_a, sig, actions_see_video=cfg.method != "fast",
                           **own)
    l_v = (((pred_v - (eps_v - video)) ** 2).mean(dim=(2, 3)) if cfg.future_video  # (B, W), eq. (7)
           else video.new_zeros(B, W))
    l_a = ((pred_a - (eps_a - actions)) ** 2).mean(dim=(2, 3))
    w = prof.active * noise_weight(sig, cfg.weighting)
    if sig_a is sig:
        per_sample = (w * (cfg.lambda_video * l_v + cfg.lambda_action * l_a)).sum(dim=1) / W  # eq. (8)
    else:  # each modality weighted at its own level
        w_a = prof.active * noise_weight(sig_a, cfg.weighting)
        per_sample = (w * cfg.lambda_video * l_v + w_a * cfg.lambda_action * l_a).sum(dim=1) / W
    loss = per_sample.mean()
    stats = {"loss": loss.detach(), "loss_video": (prof.active * l_v).sum(1).div(W).mean().detach(),
             "loss_action": (prof.active * l_a).sum(1).div(W).mean().detach(),
             "active_fraction": prof.active.mean().detach()}
    return loss, stats
