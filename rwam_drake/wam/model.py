"""Mixture-of-Transformers (MoT) denoiser of Rolling-WAM (paper Sec. III-D, Fig. 2a/2c).

Two experts share ONE masked joint attention per layer:

* the video expert (width d_v) runs DiT-style adaLN-Zero blocks over video-latent tokens: the clean
  observation latent (chunk index 0, noise level 0) and the W noisy future chunks;
* the action expert (narrower width d_a) runs the same kind of block over linearly projected noisy
  actions, K tokens per chunk. Its q/k/v are projected to the shared attention width d_v.

Each expert owns its QKV/out projections, cross-attention and MLP; the self-attention is computed once over
the concatenated tokens [obs | video chunks | action chunks] with the boolean mask of ``attention_mask``:

    query \\ key        obs    video        actions
    obs                 yes    no           no          (clean prefix: cacheable K/V)
    video (any chunk)   yes    yes (all)    no          (video never sees actions)
    action chunk j      yes    yes (all)    chunk j only (all chunks if a2a_bidirectional)

Text and proprioception tokens condition both experts through cross-attention. Every token is modulated
(adaLN-Zero, modulation and output layers zero-initialised) by its own chunk's noise level.

Two ways to run it, numerically equivalent (tested to 1e-5):
  ``forward``        one pass over all tokens, obs queries included (training);
  ``encode_context`` + ``denoise``: the clean obs/text/state tokens are run once per replanning cycle and
                     their per-layer keys/values are reused by every denoising step (inference).
Both return a ``DenoiserOutput(video, action)``. FLOP counts live in ``flops.py``.

Everything that depends on the noise levels alone (the sigma embeddings and every adaLN modulation) is
computed by ``levels`` into a ``Levels``; ``denoise`` takes one, so a sampler whose schedule repeats the
same levels every cycle computes them once (``WindowSampler`` caches them). Masks are passed to attention
as additive float biases (0 / -inf), built once: what SDPA would otherwise convert a boolean mask to on
every call.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import NamedTuple

import torch
import torch.nn.functional as F
from torch import nn

from .config import WamConfig

__all__ = ["MoTDenoiser", "DenoiserOutput", "Context", "Levels", "attention_mask", "attention_bias"]


# ----------------------------------------------------------------------------- small helpers


def modulate(x: torch.Tensor, shift: torch.Tensor, scale: torch.Tensor) -> torch.Tensor:
    return x * (1 + scale) + shift


def sinusoid(x: torch.Tensor, dim: int, max_period: float = 10000.0) -> torch.Tensor:
    """Sinusoidal features of a float tensor: (...,) -> (..., dim)."""
    half = dim // 2
    freqs = torch.exp(-math.log(max_period) * torch.arange(half, dtype=torch.float32, device=x.device) / half)
    args = x.float()[..., None] * freqs
    return torch.cat([torch.cos(args), torch.sin(args)], dim=-1)


class NoiseLevelEmbedder(nn.Module):
    """sigma in [0, 1] -> width-d vector (DiT's TimestepEmbedder, sigma scaled by 1000)."""

    def __init__(self, width: int, freq_dim: int = 256):
        super().__init__()
        self.freq_dim = freq_dim
        self.mlp = nn.Sequential(nn.Linear(freq_dim, width), nn.SiLU(), nn.Linear(width, width))

    def forward(self, sigma: torch.Tensor) -> torch.Tensor:
        return self.mlp(sinusoid(sigma * 1000.0, self.freq_dim))


@lru_cache(maxsize=64)
def attention_mask(n_obs: int, n_video_chunks: int, video_tokens: int, n_action_chunks: int,
                   chunk_len: int, a2a_bidirectional: bool = False, actions_see_video: bool = True,
                   obs_queries: bool = True) -> torch.Tensor:
    """Boolean joint-attention mask (True = may attend), shape (L_query, L_key).

    Keys are ordered [obs (n_obs) | video (n_video_chunks * video_tokens) | actions (n_action_chunks *
    chunk_len)]; queries are the same without the obs rows when ``obs_queries`` is False (cached path).
    ``actions_see_video=False`` hides future-video tokens from actions (Fast-WAM training).
    """
    OBS, VID, ACT = 0, 1, 2
    kind = torch.cat([torch.full((n_obs,), OBS), torch.full((n_video_chunks * video_tokens,), VID),
                      torch.full((n_action_chunks * chunk_len,), ACT)])
    chunk = torch.cat([torch.zeros(n_obs, dtype=torch.long),
                       torch.arange(n_video_chunks).repeat_interleave(video_tokens),
                       torch.arange(n_action_chunks).repeat_interleave(chunk_len)])
    qk, kk = kind[:, None], kind[None, :]
    same_chunk = chunk[:, None] == chunk[None, :]
    allowed = (kk == OBS).expand(len(kind), len(kind)).clone()  # everyone sees the obs; obs sees only obs
    allowed |= (qk == VID) & (kk == VID)  # video <-> video, whole window
    if actions_see_video:
        allowed |= (qk == ACT) & (kk == VID)  # actions see the whole visual window
    a2a = (qk == ACT) & (kk == ACT)
    allowed |= a2a if a2a_bidirectional else (a2a & same_chunk)
    if not obs_queries:
        allowed = allowed[n_obs:]
    return allowed


@lru_cache(maxsize=64)
def attention_bias(*mask_args, device: torch.device | str = "cpu") -> torch.Tensor:
    """``attention_mask(*mask_args)`` as the additive float mask SDPA applies (0 where allowed, -inf not), on
    ``device``: kept there, so a GPU forward copies no mask from the host."""
    return bias_of(attention_mask(*mask_args)).to(device)


def bias_of(mask: torch.Tensor) -> torch.Tensor:
    """A boolean attention mask as an additive float32 mask on the mask's device: SDPA's own conversion, done once."""
    return torch.zeros(mask.shape, device=mask.device).masked_fill_(~mask, float("-inf"))


def attend(q: torch.Tensor, k: torch.Tensor, v: torch.Tensor, bias: torch.Tensor | None) -> torch.Tensor:
    """Fused attention (SDPA). Under a CPU's bf16 autocast (``train --precision bf16``) it runs in fp32: the
    CPU's bf16 flash-attention backward is 3x slower than its fp32 one, while the matmuls around it gain 3x."""
    if q.device.type == "cpu" and torch.is_autocast_enabled("cpu"):
        with torch.autocast("cpu", enabled=False):
            return F.scaled_dot_product_attention(q.float(), k.float(), v.float(), attn_mask=bias)
    return F.scaled_dot_product_attention(q, k, v, attn_mask=bias)


def _heads(x: torch.Tensor, heads: int) -> torch.Tensor:
    """(B, L, H*hd) -> (B, H, L, hd)."""
    B, L, D = x.shape
    return x.view(B, L, heads, D // heads).transpose(1, 2)


def _merge(x: torch.Tensor) -> torch.Tensor:
    """(B, H, L, hd) -> (B, L, H*hd)."""
    B, H, L, hd = x.shape
    return x.transpose(1, 2).reshape(B, L, H * hd)


# ----------------------------------------------------------------------------- the MoT layer


class Expert(nn.Module):
    """One expert's half of a MoT layer: joint-attn projections, cross-attn, MLP, adaLN-Zero modulation."""

    def __init__(self, width: int, attn_width: int, cond_width: int, heads: int, mlp_ratio: float):
        super().__init__()
        self.heads = heads
        self.norm1 = nn.LayerNorm(width, elementwise_affine=False, eps=1e-6)
        self.qkv = nn.Linear(width, 3 * attn_width)
        self.attn_out = nn.Linear(attn_width, width)
        self.norm2 = nn.LayerNorm(width, elementwise_affine=False, eps=1e-6)
        self.cross_q = nn.Linear(width, width)
        self.cross_kv = nn.Linear(cond_width, 2 * width)
        self.cross_out = nn.Linear(width, width)
        self.norm3 = nn.LayerNorm(width, elementwise_affine=False, eps=1e-6)
        hidden = int(width * mlp_ratio)
        self.mlp = nn.Sequential(nn.Linear(width, hidden), nn.GELU(approximate="tanh"), nn.Linear(hidden, width))
        # 9 modulation vectors, in this order: (shift, scale, gate) for joint attention, cross-attention, MLP.
        self.ada = nn.Sequential(nn.SiLU(), nn.Linear(width, 9 * width))

    def cond_kv(self, cond: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        k, v = self.cross_kv(cond).chunk(2, dim=-1)
        return _heads(k, self.heads), _heads(v, self.heads)

    def modulation(self, c: torch.Tensor) -> tuple:
        """c (B, C, width), one noise embedding per chunk -> 9 x (B, C, 1, width)."""
        return self.ada(c).unsqueeze(2).chunk(9, dim=-1)

    def cross(self, x: torch.Tensor, kv, cond_bias: torch.Tensor) -> torch.Tensor:
        """x: (B, L, width) attends to the conditioning tokens."""
        q = _heads(self.cross_q(x), self.heads)
        return self.cross_out(_merge(attend(q, kv[0], kv[1], cond_bias)))


class MoTBlock(nn.Module):
    def __init__(self, cfg: WamConfig):
        super().__init__()
        self.heads = cfg.heads
        dv, da = cfg.video_width, cfg.action_width
        self.video = Expert(dv, dv, dv, cfg.heads, cfg.mlp_ratio)
        self.action = Expert(da, dv, dv, cfg.heads, cfg.action_mlp_ratio)

    def modulation(self, cv: torch.Tensor, ca: torch.Tensor) -> tuple:
        """(video, action) modulations of this layer from the per-chunk noise embeddings (None: no chunks)."""
        return tuple(ex.modulation(c) if c.shape[1] else None for ex, c in ((self.video, cv), (self.action, ca)))

    def forward(self, xv, xa, mod, bias, cond_kv_v, cond_kv_a, cond_bias, prefix_kv=None):
        """xv (B, Cv, Tv, dv), xa (B, Ca, K, da); ``mod``: this layer's ``modulation`` of their chunks' noise
        levels; ``bias``: the additive joint-attention mask (None: all), ``cond_bias`` the conditioning's.

        Either stream may be empty (Cv = 0: Fast-WAM; Ca = 0: the observation-only prefix pass); an empty
        stream costs nothing. ``prefix_kv``: cached (k, v) of the clean observation tokens, prepended to the
        keys. Returns the updated streams and this layer's own (k, v) (for filling the cache).
        """
        streams = [(name, ex, x, m) for name, ex, x, m in
                   (("video", self.video, xv, mod[0]), ("action", self.action, xa, mod[1])) if x.shape[1]]
        cond_kv = {"video": cond_kv_v, "action": cond_kv_a}
        B = xv.shape[0]
        mods, hs = [], []
        for _, ex, x, mod_x in streams:
            shift_msa, scale_msa = mod_x[:2]
            mods.append(mod_x)
            hs.append(ex.qkv(modulate(ex.norm1(x), shift_msa, scale_msa).flatten(1, 2)))  # (B, C*T, 3*dv)
        lengths = [h.shape[1] for h in hs]
        qkv = torch.cat(hs, dim=1) if len(hs) > 1 else hs[0]
        q, k, v = qkv.view(B, sum(lengths), 3, self.heads, -1).permute(2, 0, 3, 1, 4)  # (B, H, L, hd)
        own_kv = (k, v)
        if prefix_kv is not None:
            k = torch.cat([prefix_kv[0], k], dim=2)
            v = torch.cat([prefix_kv[1], v], dim=2)
        # --- ONE masked joint attention over [prefix | video | action]
        o = _merge(attend(q, k, v, bias)).split(lengths, dim=1)
        out = {"video": xv, "action": xa}
        for (name, ex, x, _), mod, o_s in zip(streams, mods, o):
            (shift_msa, scale_msa, gate_msa, shift_mca, scale_mca, gate_mca,
             shift_mlp, scale_mlp, gate_mlp) = mod
            x = x + gate_msa * ex.attn_out(o_s).view_as(x)
            # --- per-expert cross-attention to text + proprioception, then MLP
            h = modulate(ex.norm2(x), shift_mca, scale_mca).flatten(1, 2)
            x = x + gate_mca * ex.cross(h, cond_kv[name], cond_bias).view_as(x)
            out[name] = x + gate_mlp * ex.mlp(modulate(ex.norm3(x), shift_mlp, scale_mlp))
        return out["video"], out["action"], own_kv


class FinalLayer(nn.Module):
    def __init__(self, width: int, out_dim: int):
        super().__init__()
        self.norm = nn.LayerNorm(width, elementwise_affine=False, eps=1e-6)
        self.ada = nn.Sequential(nn.SiLU(), nn.Linear(width, 2 * width))
        self.linear = nn.Linear(width, out_dim)

    def modulation(self, c: torch.Tensor) -> tuple:
        return self.ada(c).unsqueeze(2).chunk(2, dim=-1)

    def forward(self, x: torch.Tensor, mod: tuple) -> torch.Tensor:
        shift, scale = mod
        return self.linear(modulate(self.norm(x), shift, scale))


@dataclass
class Context:
    """Per-cycle cache of the clean prefix: observation K/V and conditioning K/V for every layer."""

    obs_kv: list  # per layer: (k, v), each (B, H, Tv, hd)
    cond_kv_video: list  # per layer: (k, v) of text+state tokens for the video expert
    cond_kv_action: list  # per layer: (k, v) for the action expert
    cond_mask: torch.Tensor  # (B, 1, 1, Lc) bool, False at text padding
    obs_hidden: torch.Tensor  # (B, Tv, d_v) observation features after the last layer
    cond_bias: torch.Tensor | None = None  # cond_mask as an additive float mask


class Levels(NamedTuple):
    """What one denoiser evaluation derives from its chunks' noise levels alone: the modulation of every
    layer (``MoTBlock.modulation``) and of both output layers. ``MoTDenoiser.levels`` computes it."""

    blocks: list  # per layer: (video modulation or None, action modulation or None)
    video_out: tuple | None  # FinalLayer modulation of the video chunks (None without video)
    action_out: tuple


class DenoiserOutput(NamedTuple):
    """Velocities of one denoiser evaluation (``forward`` and ``denoise``); unpacks as ``v_video, v_action``."""

    video: torch.Tensor | None  # (B, C, Tv, Dv); None without future-video tokens (Fast-WAM)
    action: torch.Tensor  # (B, C, K, A)


# ----------------------------------------------------------------------------- the denoiser


class MoTDenoiser(nn.Module):
    """f_theta: noisy window (video chunks, action chunks, per-chunk sigma) + context -> velocities."""

    def __init__(self, config: WamConfig):
        super().__init__()
        self.config = cfg = config
        dv, da = cfg.video_width, cfg.action_width
        # inputs
        self.video_in = nn.Linear(cfg.video_dim, dv)
        self.action_in = nn.Linear(cfg.action_dim, da)
        self.video_tok_pos = nn.Parameter(torch.zeros(cfg.video_tokens, dv))  # learned token index
        self.action_tok_pos = nn.Parameter(torch.zeros(cfg.chunk_len, da))  # learned action step
        self.sigma_video = NoiseLevelEmbedder(dv)
        self.sigma_action = NoiseLevelEmbedder(da)
        # conditioning tokens (shared width d_v)
        self.text_emb = nn.Embedding(cfg.text_vocab, dv)
        self.text_pos = nn.Parameter(torch.zeros(cfg.text_len, dv))
        self.state_in = nn.Linear(cfg.state_dim, cfg.state_tokens * dv)
        self.state_pos = nn.Parameter(torch.zeros(cfg.state_tokens, dv))
        self.cond_norm = nn.LayerNorm(dv)
        # trunk and heads
        self.blocks = nn.ModuleList([MoTBlock(cfg) for _ in range(cfg.depth)])
        self.video_out = FinalLayer(dv, cfg.video_dim)
        self.action_out = FinalLayer(da, cfg.action_dim)
        self.initialize_weights()

    def initialize_weights(self) -> None:
        for m in self.modules():
            if isinstance(m, nn.Linear):
                nn.init.xavier_uniform_(m.weight)
                nn.init.zeros_(m.bias)
        for p in (self.video_tok_pos, self.action_tok_pos, self.text_pos, self.state_pos, self.text_emb.weight):
            nn.init.normal_(p, std=0.02)
        for emb in (self.sigma_video, self.sigma_action):
            nn.init.normal_(emb.mlp[0].weight, std=0.02)
            nn.init.normal_(emb.mlp[2].weight, std=0.02)
        # adaLN-Zero: every block starts as the identity, outputs start at zero
        for blk in self.blocks:
            for ex in (blk.video, blk.action):
                nn.init.zeros_(ex.ada[-1].weight)
                nn.init.zeros_(ex.ada[-1].bias)
        for fl in (self.video_out, self.action_out):
            for lin in (fl.ada[-1], fl.linear):
                nn.init.zeros_(lin.weight)
                nn.init.zeros_(lin.bias)

    # --------------------------------------------------------------- embeddings
    def _chunk_pos(self, first: int, n: int, width: int, device) -> torch.Tensor:
        """Sinusoidal chunk-index embedding for chunks first..first+n-1: (n, 1, width)."""
        idx = torch.arange(first, first + n, device=device, dtype=torch.float32)
        return sinusoid(idx, width)[:, None, :]

    def _embed_video(self, latents: torch.Tensor, first_chunk: int) -> torch.Tensor:
        """(B, C, Tv, Dv) -> (B, C, Tv, d_v)."""
        C = latents.shape[1]
        return (self.video_in(latents) + self.video_tok_pos
                + self._chunk_pos(first_chunk, C, self.config.video_width, latents.device))

    def _embed_actions(self, actions: torch.Tensor) -> torch.Tensor:
        C = actions.shape[1]
        return (self.action_in(actions) + self.action_tok_pos
                + self._chunk_pos(1, C, self.config.action_width, actions.device))

    def _conditioning(self, text_ids: torch.Tensor, state: torch.Tensor):
        B = state.shape[0]
        text = self.text_emb(text_ids) + self.text_pos[: text_ids.shape[1]]
        st = self.state_in(state).view(B, self.config.state_tokens, -1) + self.state_pos
        cond = self.cond_norm(torch.cat([text, st], dim=1))
        valid = torch.cat([text_ids != 0, torch.ones(B, self.config.state_tokens, dtype=torch.bool,
                                                      device=state.device)], dim=1)
        cond_mask = valid[:, None, None, :]
        kv_v = [blk.video.cond_kv(cond) for blk in self.blocks]
        kv_a = [blk.action.cond_kv(cond) for blk in self.blocks]
        return kv_v, kv_a, cond_mask, bias_of(cond_mask)

    def levels(self, sigma_video: torch.Tensor, sigma_action: torch.Tensor) -> Levels:
        """The ``Levels`` of video chunks at ``sigma_video`` (B, Cv) and action chunks at ``sigma_action``
        (B, Ca); either may have no chunks."""
        cv, ca = self.sigma_video(sigma_video), self.sigma_action(sigma_action)
        return Levels([blk.modulation(cv, ca) for blk in self.blocks],
                      self.video_out.modulation(cv) if cv.shape[1] else None, self.action_out.modulation(ca))

    def _check(self, obs_latent=None, video=None, actions=None, sigma=None):
        cfg = self.config
        if obs_latent is not None and tuple(obs_latent.shape[1:]) != (cfg.video_tokens, cfg.video_dim):
            raise ValueError(f"obs_latent must be (B, {cfg.video_tokens}, {cfg.video_dim}), got {tuple(obs_latent.shape)}")
        if actions is not None:
            if actions.dim() != 4 or tuple(actions.shape[2:]) != (cfg.chunk_len, cfg.action_dim):
                raise ValueError(f"actions must be (B, C, {cfg.chunk_len}, {cfg.action_dim}), got {tuple(actions.shape)}")
            if sigma is None or tuple(sigma.shape) != tuple(actions.shape[:2]):
                raise ValueError(f"sigma must be (B, C) = {tuple(actions.shape[:2])}, got "
                                 f"{None if sigma is None else tuple(sigma.shape)}")
        if video is not None and (video.dim() != 4 or tuple(video.shape[2:]) != (cfg.video_tokens, cfg.video_dim)
                                  or video.shape[:2] != actions.shape[:2]):
            raise ValueError(f"video must be (B, C, {cfg.video_tokens}, {cfg.video_dim}) with the actions' "
                             f"(B, C) = {tuple(actions.shape[:2])}, got {tuple(video.shape)}")

    # --------------------------------------------------------------- cached inference path
    def encode_context(self, obs_latent: torch.Tensor, text_ids: torch.Tensor, state: torch.Tensor) -> Context:
        """Run the clean prefix once: obs latent (B, Tv, Dv), text ids (B, Lt), state (B, state_dim)."""
        self._check(obs_latent=obs_latent)
        B = obs_latent.shape[0]
        kv_v, kv_a, cond_mask, cond_bias = self._conditioning(text_ids, state)
        xv = self._embed_video(obs_latent[:, None], first_chunk=0)  # (B, 1, Tv, dv)
        xa = obs_latent.new_zeros(B, 0, self.config.chunk_len, self.config.action_width)
        cv = self.sigma_video(obs_latent.new_zeros(B, 1))  # observation tokens: sigma = 0
        ca = obs_latent.new_zeros(B, 0, self.config.action_width)
        obs_kv = []
        for blk, kvv, kva in zip(self.blocks, kv_v, kv_a):
            xv, xa, own = blk(xv, xa, blk.modulation(cv, ca), None, kvv, kva, cond_bias)
            obs_kv.append(own)
        return Context(obs_kv, kv_v, kv_a, cond_mask, xv[:, 0], cond_bias)

    def denoise(self, ctx: Context, video: torch.Tensor | None, actions: torch.Tensor, sigma: torch.Tensor,
                actions_see_video: bool = True, levels: Levels | None = None) -> DenoiserOutput:
        """One denoiser evaluation with a cached context.

        video (B, C, Tv, Dv) or None (Fast-WAM: no future-video tokens), actions (B, C, K, A),
        sigma (B, C) noise level of each chunk (shared by its video and actions). ``levels``: this sigma's
        ``levels(sigma[:, :Cv], sigma)``, if the caller holds it (computed here otherwise).
        """
        self._check(video=video, actions=actions, sigma=sigma)
        cfg = self.config
        B, C = actions.shape[:2]
        Cv = 0 if video is None else C
        xv = (self._embed_video(video, first_chunk=1) if video is not None
              else actions.new_zeros(B, 0, cfg.video_tokens, cfg.video_width))
        xa = self._embed_actions(actions)
        lv = self.levels(sigma[:, :Cv], sigma) if levels is None else levels
        bias = attention_bias(cfg.video_tokens, Cv, cfg.video_tokens, C, cfg.chunk_len,
                              cfg.a2a_bidirectional, actions_see_video, False,
                              device=actions.device)
        cond_bias = bias_of(ctx.cond_mask) if ctx.cond_bias is None else ctx.cond_bias
        for blk, mod, kvv, kva, pkv in zip(self.blocks, lv.blocks, ctx.cond_kv_video, ctx.cond_kv_action, ctx.obs_kv):
            xv, xa, _ = blk(xv, xa, mod, bias, kvv, kva, cond_bias, prefix_kv=pkv)
        v_act = self.action_out(xa, lv.action_out)
        v_vid = self.video_out(xv, lv.video_out) if video is not None else None
        return DenoiserOutput(v_vid, v_act)

    # --------------------------------------------------------------- single-pass (training) path
    def forward(self, obs_latent, text_ids, state, video, actions, sigma,
                actions_see_video: bool = True, sigma_action=None) -> DenoiserOutput:
        """All tokens in one pass (obs queries included, no cache). Same outputs as encode_context+denoise.
        ``sigma_action`` (B, C): the action chunks' own levels, if they differ from the video's ``sigma``.
        A probe reads the last layer's tokens with a forward hook on ``blocks[-1]`` (it returns xv, xa, kv)."""
        self._check(obs_latent=obs_latent, video=video, actions=actions, sigma=sigma)
        if sigma_action is not None and tuple(sigma_action.shape) != tuple(sigma.shape):
            raise ValueError(f"sigma_action must be (B, C) = {tuple(sigma.shape)}, got {tuple(sigma_action.shape)}")
        cfg = self.config
        B, C = actions.shape[:2]
        Cv = 0 if video is None else C
        kv_v, kv_a, _, cond_bias = self._conditioning(text_ids, state)
        obs = self._embed_video(obs_latent[:, None], first_chunk=0)
        xv = obs if video is None else torch.cat([obs, self._embed_video(video, first_chunk=1)], dim=1)
        xa = self._embed_actions(actions)
        cv = self.sigma_video(torch.cat([sigma.new_zeros(B, 1), sigma[:, :Cv]], dim=1))
        ca = self.sigma_action(sigma if sigma_action is None else sigma_action)
        bias = attention_bias(cfg.video_tokens, Cv, cfg.video_tokens, C, cfg.chunk_len,
                              cfg.a2a_bidirectional, actions_see_video, True,
                              device=actions.device)
        for blk, kvv, kva in zip(self.blocks, kv_v, kv_a):
            xv, xa, _ = blk(xv, xa, blk.modulation(cv, ca), bias, kvv, kva, cond_bias)
        v_act = self.action_out(xa, self.action_out.modulation(ca))
        v_vid = self.video_out(xv[:, 1:], self.video_out.modulation(cv[:, 1:])) if video is not None else None
        return DenoiserOutput(v_vid, v_act)
