"""``RollingWamPolicy``: the Rolling-WAM (or Joint-WAM / Fast-WAM) sampler as a Drake LeafSystem.

Input ports
  ``camera_image`` (abstract ``ImageRgba8U``, 320 x 224): the head camera;
  ``robot_state``: the G1 instance state of the plant; the policy uses the 43 joint positions.
Output ports
  ``action`` (78): [64 motion latent | 7 left hand | 7 right hand], the current command;
  ``action_stamp`` (1): incremented with every newly emitted action (0 before the first);
  ``window_noise_levels`` (W): the noise level of every chunk of the held window now;
  ``cycle_noise_levels`` (2 W): the levels at the start and at the end of the last cycle;
  ``predicted_video_latents`` (C * 16 * 16): the last cycle's predicted clean future video latents
      (C = W for rolling, 1 for joint, 0 for fast);
  ``observation_latent`` (16 * 16): the frame encoder's latent of the last observed image.

Discrete state (numpy only; the torch model, the sampler and the frame encoder are attributes):
  ``sampler``: ``WindowSampler.pack_state`` = [cycle index, seed, window (noisy video + actions)];
  ``chunk`` (K * 78): the executable chunk; ``pending`` (K * 78): a computed chunk waiting out its latency;
  ``exec``: [cursor, next emission time, stamp, pending flag, pending ready time, last compute ms];
  ``action`` (78); ``diag``: the diagnostics above.

Every control period (0.1 s) the policy emits the chunk's next action; when the chunk is used up it
encodes the camera frame, reads the joint state and runs ONE sampler cycle (the initialization mode at
the first cycle of a rolling episode). Latency-aware execution (``latency`` = None, ``"measured"`` or a
number of seconds): a newly computed chunk takes effect only after its compute time has passed in
simulated time (resolved to the 20 ms decoder tick); the last command is held meanwhile and the new
chunk then starts from its first action (the robot pauses, as a slow planner would make it).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageRgba8U

from rwam_drake import robots

import torch  # noqa: E402  (after pydrake)

from rwam_drake.vision import HEIGHT, WIDTH, FrameAutoencoder, load_vision  # noqa: E402
from rwam_drake.wam import MoTDenoiser, Observation, WamConfig, WindowSampler, load_checkpoint, set_torch_threads  # noqa: E402
from rwam_drake.wam.text import tokenize  # noqa: E402

CONTROL_PERIOD_S = 0.1
LATENCY_TICK_S = 0.02
# The fields a policy checkpoint must agree on with this diagram (the error names the field).
INTERFACE = {"action_dim": 78, "state_dim": 43, "video_tokens": 16, "video_dim": 16}


def check_interface(config: WamConfig, source: str = "checkpoint") -> None:
    for name, want in INTERFACE.items():
        got = getattr(config, name)
        if got != want:
            raise ValueError(f"{source}: config field '{name}' is {got!r}, the G1 diagram needs {want!r}")


def load_policy_model(checkpoint=None, untrained: bool = False, seed: int = 0,
                      config: WamConfig | None = None) -> tuple[MoTDenoiser, dict]:
    """The denoiser for a policy: from ``checkpoint`` (a ``save_checkpoint`` directory) or, only when
    ``untrained`` is set, a randomly initialised one seeded by ``seed`` (the global torch RNG is restored).
    Returns (model, info) where info says which."""
    if checkpoint is None:
        if not untrained:
            raise ValueError("no policy checkpoint: pass --checkpoint PATH (a directory with model.safetensors "
                             "and config.json), or --untrained to run a randomly initialised policy")
        cfg = config or WamConfig()
        check_interface(cfg, "config")
        with torch.random.fork_rng():
            torch.manual_seed(int(seed))
            model = MoTDenoiser(cfg).eval()
        return model, {"untrained": True, "init_seed": int(seed), "checkpoint": None}
    model, cfg, extra = load_checkpoint(checkpoint)
    check_interface(cfg, str(checkpoint))
    return model, {"untrained": False, "checkpoint": str(checkpoint), "extra": extra}


@dataclass
class ReplanRecord:
    t: float
    cycle: int
    mode: str
    compute_ms: float
    latency_ms: float


class RollingWamPolicy(LeafSystem):
    def __init__(self, plant, instance, model: MoTDenoiser, instruction: str, method: str = "rolling",
                 seed: int = 0, latency=None, vision: FrameAutoencoder | None = None, threads: int = 1,
                 period_s: float = CONTROL_PERIOD_S):
        super().__init__()
        set_torch_threads(threads)
        self.model = model.eval()
        self.sampler = WindowSampler(self.model, method=method, seed=int(seed))
        self.vision = vision if vision is not None else load_vision()[0]
        self.method = method
        self.set_instruction(instruction)
        self.latency = self._parse_latency(latency)
        self.period_s = float(period_s)
        self.tick_s = self.period_s if self.latency is None else LATENCY_TICK_S
        self.layout = robots.G1StateLayout.from_plant(plant, instance)
        cfg = self.model.config
        check_interface(cfg, "model")
        self.K, self.A = cfg.chunk_len, cfg.action_dim
        W, nv = self.sampler.W, self.sampler.n_video_chunks
        self.W, self.n_video = W, nv
        self.latent_size = cfg.video_tokens * cfg.video_dim

        self.DeclareAbstractInputPort("camera_image", Value(ImageRgba8U(WIDTH, HEIGHT)))
        self.DeclareVectorInputPort("robot_state", self.layout.nq + self.layout.nv)

        s0 = self.sampler.pack_state(self.sampler.blank_window(), 0, int(seed))
        self._s = self.DeclareDiscreteState(s0)
        self._chunk = self.DeclareDiscreteState(np.zeros(self.K * self.A))
        self._pending = self.DeclareDiscreteState(np.zeros(self.K * self.A))
        # cursor = K: the (empty) chunk is used up, so the first tick replans
        self._exec = self.DeclareDiscreteState(np.array([self.K, 0.0, 0.0, 0.0, 0.0, 0.0]))
        self._action = self.DeclareDiscreteState(np.zeros(self.A))
        self.n_diag = W + 2 * W + nv * self.latent_size + self.latent_size
        self._diag = self.DeclareDiscreteState(np.r_[np.ones(W), np.ones(2 * W), np.zeros(nv * self.latent_size + self.latent_size)])
        self.DeclarePeriodicDiscreteUpdateEvent(self.tick_s, 0.0, self._update)

        self.DeclareVectorOutputPort("action", self.A, lambda c, o: o.SetFromVector(c.get_discrete_state(self._action).value()))
        self.DeclareVectorOutputPort("action_stamp", 1, lambda c, o: o.SetAtIndex(0, c.get_discrete_state(self._exec).value()[2]))
        d = lambda a, b: (lambda c, o: o.SetFromVector(c.get_discrete_state(self._diag).value()[a:b]))  # noqa: E731
        o1, o2, o3 = W, 3 * W, 3 * W + nv * self.latent_size
        self.DeclareVectorOutputPort("window_noise_levels", W, d(0, o1))
        self.DeclareVectorOutputPort("cycle_noise_levels", 2 * W, d(o1, o2))
        self.DeclareVectorOutputPort("predicted_video_latents", nv * self.latent_size, d(o2, o3))
        self.DeclareVectorOutputPort("observation_latent", self.latent_size, d(o3, o3 + self.latent_size))
        self.replans: list[ReplanRecord] = []  # a log (not state): one record per cycle

    # ------------------------------------------------------------------ parameters
    def set_instruction(self, instruction: str) -> None:
        """The task instruction for this episode (a non-empty string)."""
        if not isinstance(instruction, str) or not instruction.strip():
            raise ValueError(f"RollingWamPolicy: parameter 'instruction' must be a non-empty string, got {instruction!r}")
        cfg = self.model.config
        self.instruction = instruction
        self.text_ids = tokenize(instruction, cfg.text_vocab, cfg.text_len)

    @staticmethod
    def _parse_latency(latency):
        if latency in (None, "none", 0, 0.0):
            return None
        if latency == "measured":
            return "measured"
        try:
            v = float(latency)
        except (TypeError, ValueError):
            raise ValueError(f"RollingWamPolicy: parameter 'latency' must be None, 'measured' or seconds, got {latency!r}") from None
        if not np.isfinite(v) or v < 0:
            raise ValueError(f"RollingWamPolicy: parameter 'latency' must be >= 0 seconds, got {latency!r}")
        return v if v > 0 else None

    # ------------------------------------------------------------------ inputs
    def observe(self, context) -> Observation:
        """Encode the camera image and read the joint state (the checks name the port)."""
        img = self.get_input_port(0).Eval(context)
        if not isinstance(img, ImageRgba8U):
            raise ValueError(f"RollingWamPolicy: input port 'camera_image' must carry an ImageRgba8U, got {type(img).__name__}")
        if (img.width(), img.height()) != (WIDTH, HEIGHT):
            raise ValueError(f"RollingWamPolicy: input port 'camera_image' must be {WIDTH}x{HEIGHT} (width x height), "
                             f"got {img.width()}x{img.height()}")
        rgb = np.asarray(img.data)[:, :, :3]
        x = np.asarray(self.get_input_port(1).Eval(context), float)
        if not np.all(np.isfinite(x)):
            bad = np.flatnonzero(~np.isfinite(x))[:5].tolist()
            raise ValueError(f"RollingWamPolicy: input port 'robot_state' holds NaN/inf (entries {bad})")
        _, _, q, _, _ = self.layout.split(x)
        latent = self.vision.encode(np.ascontiguousarray(rgb, dtype=np.uint8))
        return Observation(latent=latent, state=q.astype(np.float32), instruction=self.instruction, text_ids=self.text_ids)

    # ------------------------------------------------------------------ the update
    def _update(self, context, ds):
        t = context.get_time()
        eps = 1e-9
        ex = context.get_discrete_state(self._exec).value().copy()
        cursor, next_emit, stamp, pending, ready = int(ex[0]), ex[1], ex[2], ex[3], ex[4]
        chunk = context.get_discrete_state(self._chunk).value()
        if pending and t + eps >= ready:
            chunk = context.get_discrete_state(self._pending).value().copy()
            ds.get_mutable_vector(self._chunk).set_value(chunk)
            cursor, next_emit, pending = 0, t, 0.0
        if pending or t + eps < next_emit:
            ds.get_mutable_vector(self._exec).set_value(np.r_[cursor, next_emit, stamp, pending, ready, ex[5]])
            return  # holding the last command
        if cursor >= self.K:  # chunk used up: one sampler cycle on the current observation
            new_chunk, compute_ms = self._replan(context, ds, t)
            ex[5] = compute_ms
            lat = self.latency if self.latency != "measured" else compute_ms / 1000.0
            if lat is None:
                chunk, cursor = new_chunk, 0
                ds.get_mutable_vector(self._chunk).set_value(chunk)
                self.replans[-1].latency_ms = 0.0
            else:
                # takes effect at the first tick at or after t + latency
                ready = t + max(1, int(np.ceil(lat / self.tick_s - 1e-9))) * self.tick_s
                self.replans[-1].latency_ms = (ready - t) * 1000.0
                ds.get_mutable_vector(self._pending).set_value(new_chunk)
                ds.get_mutable_vector(self._exec).set_value(np.r_[cursor, next_emit, stamp, 1.0, ready, ex[5]])
                return
        action = chunk.reshape(self.K, self.A)[cursor]
        ds.get_mutable_vector(self._action).set_value(action)
        ds.get_mutable_vector(self._exec).set_value(np.r_[cursor + 1, t + self.period_s, stamp + 1, 0.0, ready, ex[5]])

    def _replan(self, context, ds, t):
        t0 = time.perf_counter()
        obs = self.observe(context)
        window, c, seed = self.sampler.unpack_state(context.get_discrete_state(self._s).value())
        out = self.sampler.cycle(window, obs, c, seed)
        compute_ms = (time.perf_counter() - t0) * 1000.0
        ds.get_mutable_vector(self._s).set_value(self.sampler.pack_state(out.window, c + 1, seed))
        W = self.W
        before = np.ones(W); before[:len(out.info["sigma_before"])] = out.info["sigma_before"]
        after = np.ones(W); after[:len(out.info["sigma_after"])] = out.info["sigma_after"]
        ds.get_mutable_vector(self._diag).set_value(np.r_[out.info["sigma_next"], before, after,
                                                          out.predicted_video.ravel(), obs.latent.ravel()])
        self.replans.append(ReplanRecord(float(t), int(c), out.info["mode"], compute_ms, 0.0))
        return out.action_chunk.astype(np.float64).ravel(), compute_ms


__all__ = ["RollingWamPolicy", "load_policy_model", "check_interface", "INTERFACE", "ReplanRecord"]
