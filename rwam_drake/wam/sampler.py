"""Window sampler: rolling denoising (Rolling-WAM) and the Joint-WAM / Fast-WAM baselines.

Functional core (what a Drake LeafSystem calls from its discrete update)::

    sampler = WindowSampler(model, method="rolling")
    window = sampler.blank_window()                      # numpy-backed WindowState, nothing denoised yet
    out = sampler.cycle(window, obs, cycle_index=0, seed=7)
    out.action_chunk      # (K, A) float32, clean
    out.predicted_video   # (C, Tv, Dv) float32, predicted clean video of the window (C = W, 1 or 0)
    out.window            # the next WindowState (chunk 1 dropped, a sigma=1 Gaussian chunk appended)
    out.info              # {"mode", "model_evals", "sigma_before", "sigma_after", "sigma_next", ...}

The noise of cycle ``c`` comes from a ``torch.Generator`` seeded from (seed, c) only, so (window, cycle
index, seed) fully determine every later chunk. The stateful wrapper ``reset(seed)`` / ``next_chunk(obs)``
just threads these three values.

Rolling (``method="rolling"``): cycle 0 runs the initialization mode, N Euler steps (dtau = -1/N) with
``init_levels``; every later cycle runs N/W steps (dtau = -W/N) with ``rolling_levels``:
    X_j <- X_j + (sigma_j(tau + dtau) - sigma_j(tau)) f_theta_j         (eq. 5)
Joint-WAM (``"joint"``): one chunk (H = K) denoised from noise with all N steps every cycle, no carry-over.
Fast-WAM (``"fast"``): the observation is encoded once per cycle and one action chunk is denoised with N
steps with no future-video tokens at all (actions attend to the cached observation K/V).

``noise_scale`` (beyond the paper; 1 = the paper's sampler) multiplies every fresh Gaussian draw (the
initial window, each appended chunk, a baseline's chunk): a sampling temperature. Below 1 the samples
gather towards the flow's high-density paths and spread less between noise seeds.

``imagination="still"`` (a diagnostic, not the paper's sampler) replaces the carried video of every rolling
cycle by a still world: the current observation's latent, noised to each chunk's level
(x = (1 - sigma) latent + sigma eps, eps from a stream of its own), so that the actions see no imagined
motion. Comparing it with ``"carried"`` in closed loop says how much the imagination informs the actions.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import torch

from .config import METHODS, WamConfig
from .model import MoTDenoiser
from .schedule import cycle_taus, init_levels, rolling_levels
from .text import tokenize

__all__ = ["Observation", "WindowState", "CycleOutput", "WindowSampler", "cycle_generator"]


@dataclass
class Observation:
    """What one replanning cycle is conditioned on.

    latent: (Tv, Dv) float32 clean latent of the current camera frame (from the frame encoder);
    state: (state_dim,) robot state; instruction: the task text (or pre-tokenised ``text_ids``).
    """

    latent: np.ndarray
    state: np.ndarray
    instruction: str = ""
    text_ids: np.ndarray | None = None


@dataclass
class WindowState:
    """The carried window: float32 numpy arrays, no batch dimension.

    video (C, Tv, Dv) and actions (C, K, A) hold the partially denoised chunks; ``initialized`` is True once
    the window is in rolling mode (then chunk j sits at rolling_levels(1, W)[j]). The noise levels are a
    function of ``initialized`` and (W, rho), so they are not stored. Baselines carry nothing: their window
    stays blank.
    """

    video: np.ndarray
    actions: np.ndarray
    initialized: bool = False

    def to_vector(self) -> np.ndarray:
        """Flat float32 vector [initialized, video..., actions...] (lossless; also lossless through float64)."""
        return np.concatenate([np.array([1.0 if self.initialized else 0.0], np.float32),
                               self.video.astype(np.float32).ravel(), self.actions.astype(np.float32).ravel()])

    @classmethod
    def from_vector(cls, vec: np.ndarray, video_shape: tuple, action_shape: tuple) -> "WindowState":
        vec = np.asarray(vec)
        nv, na = int(np.prod(video_shape)), int(np.prod(action_shape))
        if vec.ndim != 1 or vec.size != 1 + nv + na:
            raise ValueError(f"window vector must have 1 + {nv} + {na} = {1 + nv + na} entries, got shape {vec.shape}")
        flag = float(vec[0])
        if flag not in (0.0, 1.0):
            raise ValueError(f"window vector[0] (initialized flag) must be 0 or 1, got {flag}")
        return cls(vec[1:1 + nv].astype(np.float32).reshape(video_shape),
                   vec[1 + nv:].astype(np.float32).reshape(action_shape), flag == 1.0)

    def copy(self) -> "WindowState":
        return WindowState(self.video.copy(), self.actions.copy(), self.initialized)


class CycleOutput(NamedTuple):
    action_chunk: np.ndarray  # (K, A)
    predicted_video: np.ndarray  # (C, Tv, Dv)
    window: WindowState  # next window
    info: dict


IMAGINATIONS = ("carried", "still")


def cycle_generator(seed: int, cycle_index: int, stream: int = 0) -> torch.Generator:
    """A CPU generator seeded deterministically from (seed, cycle_index) (numpy SeedSequence mixing);
    ``stream`` > 0 gives other independent draws of the same cycle."""
    if int(cycle_index) < 0:
        raise ValueError(f"cycle_index must be >= 0, got {cycle_index}")
    words = [int(seed) & 0xFFFFFFFFFFFFFFFF, int(cycle_index)] + ([int(stream)] if stream else [])
    state = np.random.SeedSequence(words).generate_state(2, np.uint32)
    g = torch.Generator(device="cpu")
    g.manual_seed((int(state[0]) << 31) ^ int(state[1]))
    return g


class WindowSampler:
    """Rolling / Joint-WAM / Fast-WAM sampling with one ``MoTDenoiser``.

    ``window``, ``chunk_len`` and ``num_steps`` default to the model's config (N must be a multiple of W).
    """

    def __init__(self, model: MoTDenoiser, method: str | None = None, seed: int = 0,
                 window: int | None = None, num_steps: int | None = None, noise_scale: float = 1.0,
                 imagination: str = "carried"):
        cfg: WamConfig = model.config
        if not (isinstance(noise_scale, (int, float)) and 0.0 <= noise_scale <= 2.0):
            raise ValueError(f"noise_scale must lie in [0, 2] (1 = the paper's sampler), got {noise_scale!r}")
        if imagination not in IMAGINATIONS:
            raise ValueError(f"imagination must be one of {IMAGINATIONS}, got {imagination!r}")
        self.noise_scale = float(noise_scale)
        self.imagination = imagination
        self.model = model
        self.config = cfg
        self.method = cfg.method if method is None else method
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {self.method!r}")
        W = cfg.window if window is None else window
        N = cfg.num_steps if num_steps is None else num_steps
        for name, v in (("window (W)", W), ("num_steps (N)", N), ("chunk_len (K)", cfg.chunk_len)):
            if isinstance(v, bool) or int(v) != v or v < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {v!r}")
        if self.method == "rolling" and N % W != 0:
            raise ValueError(f"num_steps (N={N}) must be a multiple of window (W={W}) for rolling sampling")
        self.W = int(W) if self.method == "rolling" else 1
        self.N = int(N)
        self.rho = cfg.rho
        self.n_video_chunks = 0 if self.method == "fast" or not cfg.future_video else self.W
        if imagination == "still" and not self.n_video_chunks:
            raise ValueError("imagination 'still' replaces the carried video: this sampler carries none "
                             f"(method {self.method}, future_video {cfg.future_video})")
        self.video_shape = (self.n_video_chunks, cfg.video_tokens, cfg.video_dim)
        self.action_shape = (self.W, cfg.chunk_len, cfg.action_dim)
        self._levels_cache: dict = {}
        self._levels_weights: tuple | None = None
        # every module's own parameter dict, read afresh at each check: model.parameters() walks the module
        # tree each time (1.4 ms a call at WAM-S, a tenth of a cycle), and a replaced parameter lands in these;
        # a replaced submodule does not: build a new sampler after changing the model's structure
        self._param_dicts = [m._parameters for m in self.model.modules()]
        self.reset(seed)

    # ----------------------------------------------------------------- functional core
    def blank_window(self) -> WindowState:
        return WindowState(np.zeros(self.video_shape, np.float32), np.zeros(self.action_shape, np.float32), False)

    @property
    def window_vector_size(self) -> int:
        return 1 + int(np.prod(self.video_shape)) + int(np.prod(self.action_shape))

    def window_sigma(self, window: WindowState) -> np.ndarray:
        """Current noise level of each chunk of ``window`` (float64, (C,))."""
        return rolling_levels(1.0, self.W, self.rho) if window.initialized else np.ones(self.W)

    # Drake-style flat state: [cycle_index, seed, window vector...] as float64 (integers < 2**53 are exact).
    @property
    def state_vector_size(self) -> int:
        return 2 + self.window_vector_size

    def pack_state(self, window: WindowState, cycle_index: int, seed: int) -> np.ndarray:
        """(window, cycle index, seed) -> one float64 vector, e.g. a LeafSystem's discrete state."""
        for name, v in (("cycle_index", cycle_index), ("seed", seed)):
            if not 0 <= int(v) < 2 ** 53:
                raise ValueError(f"{name} must lie in [0, 2**53) to be stored exactly as float64, got {v}")
        return np.concatenate([[float(cycle_index), float(seed)], window.to_vector().astype(np.float64)])

    def unpack_state(self, vec: np.ndarray) -> tuple[WindowState, int, int]:
        """Inverse of ``pack_state``: returns (window, cycle_index, seed)."""
        vec = np.asarray(vec)
        if vec.ndim != 1 or vec.size != self.state_vector_size:
            raise ValueError(f"state vector must have {self.state_vector_size} entries, got shape {vec.shape}")
        return (WindowState.from_vector(vec[2:], self.video_shape, self.action_shape), int(vec[0]), int(vec[1]))

    def still_world(self, obs: Observation, sigma: np.ndarray, seed: int, cycle_index: int) -> torch.Tensor:
        """(1, C, Tv, Dv): the observation's latent as every chunk's clean video, noised to ``sigma`` (C,)."""
        latent = torch.from_numpy(np.asarray(obs.latent, np.float32))
        eps = torch.randn((1,) + self.video_shape, generator=cycle_generator(seed, cycle_index, stream=1))
        s = torch.from_numpy(np.asarray(sigma, np.float32))[None, :, None, None]
        return (1 - s) * latent + s * eps

    def _encode(self, obs: Observation):
        cfg = self.config
        latent = np.asarray(obs.latent, np.float32)
        state = np.asarray(obs.state, np.float32)
        if latent.shape != (cfg.video_tokens, cfg.video_dim):
            raise ValueError(f"obs.latent must have shape ({cfg.video_tokens}, {cfg.video_dim}), got {latent.shape}")
        if state.shape != (cfg.state_dim,):
            raise ValueError(f"obs.state must have shape ({cfg.state_dim},), got {state.shape}")
        ids = (tokenize(obs.instruction, cfg.text_vocab, cfg.text_len) if obs.text_ids is None
               else np.asarray(obs.text_ids, np.int64))
        return self.model.encode_context(torch.from_numpy(latent)[None], torch.from_numpy(ids)[None],
                                         torch.from_numpy(state)[None])

    def _levels(self, s: torch.Tensor, n_video: int):
        """The model's ``Levels`` at the noise levels ``s`` (1, C): the schedule visits the same few levels
        every cycle, so they are computed once per sampler and weights (a change of any parameter, in place
        or by replacement, empties the cache)."""
        weights = tuple((p.data_ptr(), p._version) for d in self._param_dicts for p in d.values() if p is not None)
        if weights != self._levels_weights:
            self._levels_cache.clear()
            self._levels_weights = weights
        key = (s.numpy().tobytes(), n_video)
        if key not in self._levels_cache:
            if len(self._levels_cache) >= 64:  # a schedule has at most N + W distinct levels: never reached
                self._levels_cache.clear()
            self._levels_cache[key] = self.model.levels(s[:, :n_video], s)
        return self._levels_cache[key]

    def _integrate(self, ctx, video, actions, taus, levels):
        """Euler steps of eq. (5) from taus[0] to taus[-1]; returns final (video, actions, x0-video, evals)."""
        with_video = video is not None
        see_video = self.method != "fast"
        x0_video = video
        sig = levels(taus[0])
        for tau_next in taus[1:]:
            sig_next = levels(tau_next)
            s = torch.from_numpy(sig.astype(np.float32))[None]  # (1, C)
            ds = torch.from_numpy((sig_next - sig).astype(np.float32))[None, :, None, None]
            f_vid, f_act = self.model.denoise(ctx, video, actions, s, actions_see_video=see_video,
                                              levels=self._levels(s, video.shape[1] if with_video else 0))
            if with_video:
                x0_video = video - s[:, :, None, None] * f_vid  # clean estimate x = x_sigma - sigma v
                video = video + ds * f_vid
            actions = actions + ds * f_act
            sig = sig_next
        return video, actions, x0_video, len(taus) - 1

    @torch.inference_mode()
    def cycle(self, window: WindowState, obs: Observation, cycle_index: int, seed: int | None = None) -> CycleOutput:
        """One replanning cycle; pure function of (window, obs, cycle_index, seed) and the model weights."""
        seed = self.seed if seed is None else int(seed)
        gen = cycle_generator(seed, cycle_index)
        cfg, W = self.config, self.W
        if window.video.shape != self.video_shape or window.actions.shape != self.action_shape:
            raise ValueError(f"window must hold video {self.video_shape} and actions {self.action_shape}, got "
                             f"{window.video.shape} and {window.actions.shape}")

        def noise(shape):
            return self.noise_scale * torch.randn(shape, generator=gen, dtype=torch.float32)

        ctx = self._encode(obs)
        Tv, Dv, K, A = cfg.video_tokens, cfg.video_dim, cfg.chunk_len, cfg.action_dim
        if self.method == "rolling" and window.initialized:
            mode = "rolling"
            video = torch.from_numpy(np.array(window.video, np.float32))[None] if self.n_video_chunks else None
            actions = torch.from_numpy(np.array(window.actions, np.float32))[None]
            taus = cycle_taus(self.N, W, "rolling")
            levels = lambda t: rolling_levels(t, W, self.rho)  # noqa: E731
            if self.imagination == "still":
                video = self.still_world(obs, levels(taus[0]), seed, cycle_index)
        else:  # initialization mode, or a baseline that starts from noise every cycle
            mode = "init" if self.method == "rolling" else self.method
            video = noise((1,) + self.video_shape) if self.n_video_chunks else None
            actions = noise((1,) + self.action_shape)
            taus = cycle_taus(self.N, W, "init")
            levels = lambda t: init_levels(t, W, self.rho)  # noqa: E731  (W=1: plain sigma(tau))
        sigma_before = levels(taus[0])
        video, actions, x0_video, evals = self._integrate(ctx, video, actions, taus, levels)
        sigma_after = levels(taus[-1])

        action_chunk = actions[0, 0].numpy().copy()
        pred_video = (x0_video[0].numpy().copy() if x0_video is not None
                      else np.zeros((0, Tv, Dv), np.float32))
        if self.method == "rolling":  # slide: drop chunk 1, append a Gaussian chunk at sigma = 1
            new_video = (torch.cat([video[:, 1:], noise((1, 1, Tv, Dv))], dim=1)[0].numpy().copy()
                         if video is not None else np.zeros(self.video_shape, np.float32))
            new_actions = torch.cat([actions[:, 1:], noise((1, 1, K, A))], dim=1)
            new_window = WindowState(new_video, new_actions[0].numpy().copy(), True)
        else:
            new_window = self.blank_window()
        info = {"mode": mode, "method": self.method, "cycle_index": int(cycle_index), "model_evals": evals,
                "sigma_before": sigma_before, "sigma_after": sigma_after,
                "sigma_next": self.window_sigma(new_window)}
        return CycleOutput(action_chunk, pred_video, new_window, info)

    # ----------------------------------------------------------------- stateful wrapper
    def reset(self, seed: int | None = None) -> None:
        """Start a new episode: blank window, cycle index 0 (and a new seed if given)."""
        if seed is not None:
            self.seed = int(seed)
        self.window = self.blank_window()
        self.cycle_index = 0
        self.last_info: dict | None = None
        self.last_video: np.ndarray | None = None

    def next_chunk(self, obs: Observation) -> np.ndarray:
        """Run the next cycle on ``obs`` and return its clean action chunk (K, A)."""
        out = self.cycle(self.window, obs, self.cycle_index)
        self.window, self.cycle_index = out.window, self.cycle_index + 1
        self.last_info, self.last_video = out.info, out.predicted_video
        return out.action_chunk
