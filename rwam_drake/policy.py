"""The Rolling-WAM policy runtime, Drake-free: frame encoding, sampling, the chunk queue, latency.

``WamPolicy`` has the interface robot-learning code knows from LeRobot policies::

    policy = WamPolicy(model, vision, "stack the three plates on the middle plate", method="rolling", seed=0)
    policy.reset()
    action = policy.select_action({"observation.images.head": rgb, "observation.state": q})   # (78,)
    chunk = policy.predict_action_chunk(observation)                                          # (16, 78)

so the same policy runs in a plain loop, in a notebook, in another simulator or on a robot.
``rwam_drake.systems.policy.RollingWamPolicy`` is the thin Drake adapter: it keeps the runtime's
``PolicyState`` packed in its Context and calls the pure ``step``.

Observations: ``observation.images.head`` is the head camera's RGB (224, 320, 3) uint8,
``observation.state`` the 43 joint positions (``rwam_drake.g1``); a model trained with the decoder's
command (``train --command-state``, a 72-d state) also needs ``observation.command``, the decoder's 29
body targets before this tick's update (a ``joint_targets`` model, ``train --action-space joint_targets``,
reads it at every tick: it encodes each predicted body target into the 78-d action with the codec, relative
to that command, as the expert does); an optional ``task`` replaces the instruction. ``select_action`` also takes a zero-argument callable that returns the observation: it is
called only when the policy replans, so a simulator renders the camera only then.

Execution. Every control period (0.1 s) ``select_action`` emits the chunk's next action; when the chunk
is used up it encodes the observation and runs ONE sampler cycle (the initialization mode at the first
cycle of a rolling episode). Latency (``latency_ms``: None, ``"measured"`` or milliseconds): a newly
computed chunk takes effect only after its compute time has passed in (simulated) time, resolved to
the 20 ms tick at which the policy is then called; the last command is held meanwhile and the new
chunk starts from its first action (the robot pauses, as behind a slow planner).

Asynchronous execution (``asynchronous=True``, with a latency; the paper's future work): the next cycle
starts early, while the current chunk still runs, at the last action at which its chunk can still be
ready in time: when the actions left last no longer than the expected wait (the fixed latency, or the
last cycle's measured compute time, up to the 20 ms tick) rounded up to whole control periods. Its chunk
then takes effect when the current one is used up, so the robot does not pause unless a cycle takes
longer than expected; the price is that each chunk was planned from an observation that much older
(0.3 s at the paper's 215 ms). With ``align_async`` (beyond the paper) the new chunk starts at the
action meant for the moment it takes effect: its first actions, planned for the moments in which the
robot ran out the current chunk, are skipped, so the robot does not step back to where it was when it
was observed; the chunk then lasts that many actions less, so cycles come that much more often (every
13 actions at 215 ms), while the rolling window still shifts by one K-action chunk per cycle.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, fields, replace

import numpy as np
import torch

from rwam_drake import g1
from rwam_drake.codec import line_latent, load_codec
from rwam_drake.dataset import COMMAND_KEY, IMAGE_KEY, STATE_KEY  # the observation keys are the dataset's features
from rwam_drake.vision import FrameAutoencoder
from rwam_drake.wam import MoTDenoiser, Observation, WamConfig, WindowSampler, WindowState, load_checkpoint
from rwam_drake.wam.text import tokenize

MAX_JOINT_RAD = 4 * np.pi  # a bound on any joint position the policy is given (the G1's limits lie within ±3 rad)
# The fields a policy checkpoint must agree on with the G1 interface (the error names the field);
# action_dim must also match the config's action_space (78 for "latent", 43 for "joint_targets").
INTERFACE = {"action_dim": (g1.ACTION_SIZE, g1.TARGET_ACTION_SIZE), "state_dim": g1.STATE_DIMS,
             "video_tokens": (16,), "video_dim": (16,)}


def check_interface(config: WamConfig, source: str = "checkpoint") -> None:
    for name, allowed in INTERFACE.items():
        got = getattr(config, name)
        if got not in allowed:
            want = allowed[0] if len(allowed) == 1 else " or ".join(map(str, allowed))
            raise ValueError(f"{source}: config field '{name}' is {got!r}, the G1 diagram needs {want}")
    want = g1.action_size(config.action_space)
    if config.action_dim != want:
        raise ValueError(f"{source}: config field 'action_dim' is {config.action_dim}, but action_space "
                         f"{config.action_space!r} needs {want}")


def load_policy_model(checkpoint=None, untrained: bool = False, seed: int = 0,
                      config: WamConfig | None = None, method: str | None = None) -> tuple[MoTDenoiser, dict]:
    """The denoiser for a policy: from ``checkpoint`` (a ``save_checkpoint`` directory) or, only when
    ``untrained`` is set, a randomly initialised one seeded by ``seed`` (the global torch RNG is restored).
    ``method``: the sampler it will run under; a checkpoint trained for another one is refused (a
    rolling-trained model run as ``fast`` would see an attention mask it never saw in training).
    Returns (model, info) where info says which; a trained model's ``info["normalization"]`` is its
    ``windows.Normalization``."""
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
    if method is not None and cfg.method != method:
        raise ValueError(f"{checkpoint}: config field 'method' is {cfg.method!r}: the model was trained for "
                         f"{cfg.method!r} sampling and cannot run as {method!r}")
    info = {"untrained": False, "checkpoint": str(checkpoint), "extra": extra}
    if "normalization" in extra:
        from rwam_drake.windows import Normalization
        info["normalization"] = Normalization.from_dict(extra["normalization"], f"{checkpoint}/config.json")
    return model, info


def check_frozen_parts(checkpoint, extra: dict, codec_dir=None, vision_dir=None, *, codec: bool = True) -> None:
    """Refuse a frame encoder or codec other than the ones a checkpoint was trained with (its config's
    ``vision_sha256`` and ``codec_sha256``), naming the file: a policy fed another encoder's latents, or
    whose actions another codec decodes, runs and computes something else. ``codec=False`` checks the
    frame encoder only (offline, where no codec decodes the model's actions)."""
    from rwam_drake.codec import codec_weights_digest
    from rwam_drake.vision import vision_weights_digest
    trained_with = extra.get("vision_sha256")
    if trained_with is not None and trained_with != vision_weights_digest(vision_dir):
        raise ValueError(f"{checkpoint}/config.json: field 'vision_sha256' ({trained_with[:12]}...) names another frame "
                         f"encoder than {vision_dir or 'weights/vision'}: pass the one the policy was trained with "
                         f"(--vision DIR; vision_dir in a scenario)")
    codec_digest = extra.get("codec_sha256")  # recorded since issue 35; older checkpoints carry none
    if codec and codec_digest is not None and codec_digest != codec_weights_digest(codec_dir):
        raise ValueError(f"{checkpoint}/config.json: field 'codec_sha256' ({codec_digest[:12]}...) names another codec "
                         f"than {codec_dir or 'weights/codec'}: pass the one the policy was trained with "
                         f"(--codec DIR; codec_dir in a scenario)")


def load_policy(checkpoint="weights/policy", instruction: str | None = None, seed: int = 0, *, untrained: bool = False,
                method: str | None = None, codec=None, codec_dir=None, vision_dir=None, **runtime) -> "WamPolicy":
    """A ready ``WamPolicy`` from a checkpoint: its model, its normalization, the frame encoder it was
    trained with (checked against the checkpoint's ``vision_sha256``) and the codec a joint-target model
    encodes with (``codec``, loaded from ``codec_dir``, else ``codec_dir``'s; checked against the checkpoint's
    ``codec_sha256`` where it records one). ``instruction`` defaults to the checkpoint's first task's;
    ``runtime`` takes ``WamPolicy``'s execution options (``latency_ms``, ``asynchronous``, ``window``, ...).
    ``untrained``: a seeded random initialisation instead (``method`` picks its sampler). A trained model
    without its normalization is refused: it would act on unscaled inputs. The policy's ``source`` says where
    its model came from (``load_policy_model``'s info)."""
    from rwam_drake.codec import load_codec
    from rwam_drake.vision import load_vision
    if untrained:
        checkpoint = None
    model, info = load_policy_model(checkpoint, untrained, seed, method=method)
    extra = info.get("extra", {})
    if checkpoint is not None:
        if "normalization" not in info:
            raise ValueError(f"{checkpoint}/config.json: no 'extra.normalization': a trained model needs the "
                             f"statistics its inputs were scaled with")
        check_frozen_parts(checkpoint, extra, codec_dir, vision_dir)
    if instruction is None:
        from rwam_drake.tasks import make_task
        task = next(iter(extra.get("task_frames") or {"plate_stack": 0}))
        instruction = make_task(task, 0).instruction
    policy = WamPolicy(model, load_vision(vision_dir)[0], instruction, method=method or model.config.method, seed=seed,
                       normalization=info.get("normalization"), codec=codec or load_codec(codec_dir)[0], **runtime)
    policy.source = info
    return policy


def parse_latency_ms(value):
    """The one latency convention: None / "none" / 0 (chunks take effect at once), "measured" (their
    wall-clock compute time) or a number of milliseconds >= 0. Returns None, "measured" or ms (float)."""
    if value is None or (isinstance(value, str) and value.strip().lower() == "none"):
        return None
    if isinstance(value, str) and value.strip().lower() == "measured":
        return "measured"
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"latency must be none, measured or a number of milliseconds, got {value!r}") from None
    if not (np.isfinite(v) and v >= 0):
        raise ValueError(f"latency must be >= 0 ms, got {value!r}")
    return v if v > 0 else None


@dataclass
class PolicyState:
    """Everything a ``WamPolicy`` carries from one call to the next (numpy only)."""

    window: WindowState          # the noisy rolling window (video + action chunks)
    cycle: int                   # sampler cycles run so far (the next cycle's index)
    seed: int                    # noise seed: with the cycle index it fixes every cycle's noise
    chunk: np.ndarray            # (K, A) the executable chunk
    cursor: int                  # index of the next action of ``chunk`` (K: used up, replan next)
    next_emit_s: float           # earliest time of the next emission
    stamp: int                   # actions emitted so far (a decoder restarts its phase when it changes)
    has_pending: bool            # a computed chunk is waiting out its latency
    pending: np.ndarray          # (K, A) that chunk
    pending_ready_s: float       # when it takes effect
    pending_start: int           # the action it starts at (align_async: those whose time has passed are skipped)
    action: np.ndarray           # (A,) the current command
    replan_t_s: float            # the last cycle: when it ran,
    replan_compute_ms: float     #   its wall-clock compute time,
    replan_latency_ms: float     #   the latency applied to its chunk
    sigma_window: np.ndarray     # (W,) noise level of every held chunk now
    sigma_before: np.ndarray     # (W,) levels at the start of the last cycle
    sigma_after: np.ndarray      # (W,) levels at its end
    predicted_video: np.ndarray  # (C, Tv, Dv) its predicted clean future video latents
    observation_latent: np.ndarray  # (Tv, Dv) the frame latent it was conditioned on

    def copy(self) -> "PolicyState":
        return replace(self, **{f.name: getattr(self, f.name).copy() for f in fields(self)
                                if isinstance(getattr(self, f.name), (np.ndarray, WindowState))})


@dataclass(frozen=True)
class ReplanRecord:
    t: float
    cycle: int
    mode: str
    compute_ms: float
    latency_ms: float


class WamPolicy:
    """Rolling-WAM (``method="rolling"``) or the Joint-WAM / Fast-WAM baselines on the G1 interface."""

    def __init__(self, model: MoTDenoiser, vision: FrameAutoencoder, instruction: str, method: str = "rolling",
                 seed: int = 0, latency_ms=None, period_s: float = g1.CONTROL_PERIOD_S,
                 latency_tick_s: float = g1.DECODER_PERIOD_S, normalization=None, asynchronous: bool = False,
                 window: int | None = None, num_steps: int | None = None, noise_scale: float = 1.0, codec=None,
                 align_async: bool = False, imagination: str = "carried"):
        cfg = model.config
        check_interface(cfg, "model")
        # a joint_targets model's rows are body targets: the codec's encoder turns each into the 78-d action
        self.encodes_targets = cfg.action_space == "joint_targets"
        if self.encodes_targets and codec is None:
            codec, _ = load_codec()
        self.codec = codec if self.encodes_targets else None
        if window is not None and num_steps is None:  # the baselines take the same budget (the paper's sweep)
            from rwam_drake.wam.schedule import steps_for_window
            num_steps = steps_for_window(window, cfg.num_steps)
        self.normalization = normalization  # windows.Normalization of a trained model (None: raw values)
        self.model = model.eval()
        self.vision = vision.eval()
        self.sampler = WindowSampler(self.model, method=method, seed=int(seed),
                                     window=window if method == "rolling" else None, num_steps=num_steps,
                                     noise_scale=noise_scale, imagination=imagination)
        self.method, self.seed = method, int(seed)
        self.observes_command = cfg.state_dim == g1.COMMAND_STATE_DIM  # needs observation.command
        self.set_instruction(instruction)
        lat = parse_latency_ms(latency_ms)
        self.latency_ms = lat
        self.asynchronous = bool(asynchronous)
        if align_async and not (self.asynchronous and lat is not None):
            raise ValueError("WamPolicy: parameter 'align_async' needs asynchronous execution with a latency")
        self.align_async = bool(align_async)
        self.period_s = float(period_s)
        self.tick_s = self.period_s if lat is None else float(latency_tick_s)  # how often to call select_action
        self.K, self.A, self.W = cfg.chunk_len, cfg.action_dim, self.sampler.W
        self.video_shape = self.sampler.video_shape
        self.latent_shape = (cfg.video_tokens, cfg.video_dim)
        self._sizes = {"chunk": self.K * self.A, "pending": self.K * self.A, "action": g1.ACTION_SIZE,
                       "sigma_window": self.W, "sigma_before": self.W, "sigma_after": self.W,
                       "predicted_video": int(np.prod(self.video_shape)),
                       "observation_latent": int(np.prod(self.latent_shape))}
        self.reset()

    # ------------------------------------------------------------------ parameters
    def set_instruction(self, instruction: str) -> None:
        """The task instruction for this episode (a non-empty string)."""
        if not isinstance(instruction, str) or not instruction.strip():
            raise ValueError(f"WamPolicy: parameter 'instruction' must be a non-empty string, got {instruction!r}")
        cfg = self.model.config
        self.instruction = instruction
        self.text_ids = tokenize(instruction, cfg.text_vocab, cfg.text_len)

    # ------------------------------------------------------------------ state
    def initial_state(self, seed: int | None = None) -> PolicyState:
        """Nothing denoised, the (empty) chunk used up so the first call replans."""
        K, A, W = self.K, self.A, self.W
        return PolicyState(window=self.sampler.blank_window(), cycle=0, seed=self.seed if seed is None else int(seed),
                           chunk=np.zeros((K, A)), cursor=K, next_emit_s=0.0, stamp=0, has_pending=False,
                           pending=np.zeros((K, A)), pending_ready_s=0.0, pending_start=0, action=np.zeros(g1.ACTION_SIZE),
                           replan_t_s=np.nan, replan_compute_ms=0.0, replan_latency_ms=0.0,
                           sigma_window=np.ones(W), sigma_before=np.ones(W), sigma_after=np.ones(W),
                           predicted_video=np.zeros(self.video_shape), observation_latent=np.zeros(self.latent_shape))

    _SCALARS = ("cursor", "next_emit_s", "stamp", "has_pending", "pending_ready_s", "pending_start",
                "replan_t_s", "replan_compute_ms", "replan_latency_ms")

    @property
    def state_size(self) -> int:
        return self.sampler.state_vector_size + len(self._SCALARS) + sum(self._sizes.values())

    def state_slices(self) -> dict[str, slice]:
        """Where each field lies in ``pack_state``'s vector (the sampler's [cycle, seed, window] first)."""
        out, k = {"sampler": slice(0, self.sampler.state_vector_size)}, self.sampler.state_vector_size
        for name in self._SCALARS:
            out[name], k = slice(k, k + 1), k + 1
        for name, n in self._sizes.items():
            out[name], k = slice(k, k + n), k + n
        return out

    def pack_state(self, s: PolicyState) -> np.ndarray:
        """One float64 vector (e.g. a LeafSystem's discrete state); integers < 2**53 are exact."""
        parts = [self.sampler.pack_state(s.window, s.cycle, s.seed)]
        parts += [np.array([float(getattr(s, n)) for n in self._SCALARS])]
        parts += [np.asarray(getattr(s, n), np.float64).ravel() for n in self._sizes]
        return np.concatenate(parts)

    def unpack_state(self, vec: np.ndarray) -> PolicyState:
        vec = np.asarray(vec, np.float64)
        if vec.shape != (self.state_size,):
            raise ValueError(f"WamPolicy: state vector must have {self.state_size} entries, got shape {vec.shape}")
        sl = self.state_slices()
        window, cycle, seed = self.sampler.unpack_state(vec[sl["sampler"]])
        sc = {n: float(vec[sl[n]][0]) for n in self._SCALARS}
        shapes = {"chunk": (self.K, self.A), "pending": (self.K, self.A), "predicted_video": self.video_shape,
                  "observation_latent": self.latent_shape}
        arrays = {n: vec[sl[n]].reshape(shapes.get(n, (-1,))).copy() for n in self._sizes}
        return PolicyState(window=window, cycle=cycle, seed=seed, cursor=int(sc["cursor"]),
                           next_emit_s=sc["next_emit_s"], stamp=int(sc["stamp"]), has_pending=sc["has_pending"] == 1.0,
                           pending_ready_s=sc["pending_ready_s"], pending_start=int(sc["pending_start"]),
                           replan_t_s=sc["replan_t_s"],
                           replan_compute_ms=sc["replan_compute_ms"], replan_latency_ms=sc["replan_latency_ms"], **arrays)

    def cycle_mode(self, cycle: int) -> str:
        """What cycle ``cycle`` ran: "init" / "rolling" (Rolling-WAM), or the baseline's name."""
        return ("init" if cycle == 0 else "rolling") if self.method == "rolling" else self.method

    def replan_record(self, s: PolicyState) -> ReplanRecord | None:
        """The last cycle of state ``s`` (None before the first)."""
        if s.cycle == 0:
            return None
        c = s.cycle - 1
        return ReplanRecord(float(s.replan_t_s), c, self.cycle_mode(c), float(s.replan_compute_ms),
                            float(s.replan_latency_ms))

    # ------------------------------------------------------------------ observations
    def encode(self, observation) -> Observation:
        """The sampler's ``Observation`` from a mapping with the head image and the 43 joint positions."""
        try:
            rgb, state = observation[IMAGE_KEY], observation[STATE_KEY]
        except (KeyError, TypeError):
            raise ValueError(f"WamPolicy: an observation must map {IMAGE_KEY!r} and {STATE_KEY!r}, got "
                             f"{sorted(observation) if hasattr(observation, 'keys') else type(observation).__name__}") from None
        rgb = np.asarray(rgb)
        if rgb.shape != (g1.IMAGE_HEIGHT, g1.IMAGE_WIDTH, 3) or rgb.dtype != np.uint8:
            raise ValueError(f"WamPolicy: {IMAGE_KEY!r} must be uint8 RGB of shape ({g1.IMAGE_HEIGHT}, {g1.IMAGE_WIDTH}, 3), "
                             f"got {rgb.dtype} {rgb.shape}")
        q = np.asarray(state, float)
        if q.shape != (g1.STATE_DIM,):
            raise ValueError(f"WamPolicy: {STATE_KEY!r} must hold the {g1.STATE_DIM} joint positions, got shape {q.shape}")
        if not np.all(np.isfinite(q)):
            raise ValueError(f"WamPolicy: {STATE_KEY!r} holds NaN/inf (entries {np.flatnonzero(~np.isfinite(q))[:5].tolist()})")
        if np.max(np.abs(q)) > MAX_JOINT_RAD:  # no joint turns that far: a unit or wiring error, not a state
            raise ValueError(f"WamPolicy: {STATE_KEY!r} holds joint positions beyond ±{MAX_JOINT_RAD:g} rad (entries "
                             f"{np.flatnonzero(np.abs(q) > MAX_JOINT_RAD)[:5].tolist()}, largest {np.max(np.abs(q)):.3g})")
        command = None
        if self.observes_command:
            if COMMAND_KEY not in observation:
                raise ValueError(f"WamPolicy: the model observes the decoder command: an observation must also map "
                                 f"{COMMAND_KEY!r} (the {g1.NUM_BODY} body targets)")
            command = np.asarray(observation[COMMAND_KEY], float)
            if command.shape != (g1.NUM_BODY,) or not np.all(np.isfinite(command)):
                raise ValueError(f"WamPolicy: {COMMAND_KEY!r} must hold {g1.NUM_BODY} finite body targets, "
                                 f"got shape {command.shape}")
        if "task" in observation and observation["task"] != self.instruction:
            self.set_instruction(observation["task"])
        latent = self.vision.encode(np.ascontiguousarray(rgb, dtype=np.uint8))
        state = g1.policy_state(q, command)
        state = state if self.normalization is None else self.normalization.state(state)
        return Observation(latent=latent, state=state, instruction=self.instruction, text_ids=self.text_ids)

    def target_action(self, row: np.ndarray, command_rad: np.ndarray) -> np.ndarray:
        """A joint_targets row (43: body targets [rad] 0.1 s ahead, hand commands) -> the 78-d action: the
        latent of the straight line from the decoder's current command to the target over its next five
        ticks (encoded relative to where the decoder is, as the expert's are), then the hand commands."""
        cmd = np.asarray(command_rad, np.float64)
        if cmd.shape != (g1.NUM_BODY,) or not np.all(np.isfinite(cmd)):
            raise ValueError(f"WamPolicy: the body command must hold {g1.NUM_BODY} finite targets [rad], "
                             f"got shape {cmd.shape}")
        return np.r_[line_latent(self.codec, row[g1.TARGET_BODY], cmd), row[g1.TARGET_HANDS]].astype(np.float64)

    def _command_of(self, observe) -> np.ndarray:
        obs = observe()
        if isinstance(obs, Observation) or not hasattr(obs, "keys") or COMMAND_KEY not in obs:
            raise ValueError(f"WamPolicy: a joint_targets model encodes its targets against the decoder's "
                             f"command: pass step(..., command=...) or an observation mapping {COMMAND_KEY!r}")
        return np.asarray(obs[COMMAND_KEY], np.float64)

    # ------------------------------------------------------------------ the pure core
    def _cycle(self, s: PolicyState, t: float, observe) -> tuple[PolicyState, np.ndarray]:
        """One sampler cycle on the observation ``observe()`` returns -> (state after it, its (K, A) chunk)."""
        obs = observe()  # reading the sensors is not planning: in simulation it renders the camera frame
        t0 = time.perf_counter()  # the compute time: encoding the frame and the sampler cycle
        obs = obs if isinstance(obs, Observation) else self.encode(obs)
        out = self.sampler.cycle(s.window, obs, s.cycle, s.seed)
        compute_ms = (time.perf_counter() - t0) * 1000.0
        W = self.W
        before = np.ones(W); before[:len(out.info["sigma_before"])] = out.info["sigma_before"]
        after = np.ones(W); after[:len(out.info["sigma_after"])] = out.info["sigma_after"]
        s = replace(s, window=out.window, cycle=s.cycle + 1, replan_t_s=float(t), replan_compute_ms=compute_ms,
                    replan_latency_ms=0.0, sigma_window=np.asarray(out.info["sigma_next"], np.float64),
                    sigma_before=before, sigma_after=after,
                    predicted_video=out.predicted_video.astype(np.float64),
                    observation_latent=np.asarray(obs.latent, np.float64))
        chunk = out.action_chunk if self.normalization is None else self.normalization.actions_back(out.action_chunk)
        if not np.all(np.isfinite(chunk)):  # never emit a non-finite action: say what the cycle was given
            bad = [name for name, v in (("observation latent", obs.latent), ("state", obs.state))
                   if not np.all(np.isfinite(np.asarray(v, np.float32)))]
            raise ValueError(f"WamPolicy: cycle {s.cycle - 1} gave non-finite actions (non-finite inputs after the "
                             f"float32 cast: {', '.join(bad) or 'none'}; largest |state| {np.max(np.abs(obs.state)):.3g})")
        return s, chunk.astype(np.float64)

    def _latency_ms(self, s: PolicyState) -> float:
        """The latency of the last cycle of ``s``: the fixed one, or its measured compute time."""
        return self.latency_ms if self.latency_ms != "measured" else s.replan_compute_ms

    def _delay_s(self, latency_ms: float) -> float:
        """How long a chunk computed at a tick waits: its latency, up to the next latency tick."""
        return max(1, int(np.ceil(latency_ms / 1000.0 / self.tick_s - 1e-9))) * self.tick_s

    def _hold_back(self, s: PolicyState, t: float, chunk: np.ndarray, not_before_s: float = 0.0, start: int = 0) -> None:
        """Make ``chunk`` (computed at ``t``) pending: it takes effect at the first tick at or after
        t + latency, and not before ``not_before_s``, from its action ``start``."""
        ready = t + self._delay_s(self._latency_ms(s))
        s.pending_ready_s = max(ready, not_before_s)
        s.replan_latency_ms = (ready - t) * 1000.0
        s.pending, s.has_pending, s.pending_start = chunk, True, int(start)

    def step(self, s: PolicyState, t: float, observe, command=None) -> PolicyState:
        """One tick at time ``t`` (every ``tick_s``): the state afterwards; its ``action`` is the command.
        ``observe()`` returns the observation (a mapping or an encoded ``Observation``); it is called
        only when the policy replans. ``command``: the decoder's 29 body targets now [rad], which a
        joint_targets model encodes its next target against (None: read from ``observe()`` when needed).
        Pure: ``s`` is not modified."""
        eps = 1e-9
        s = s.copy()
        if s.has_pending and t + eps >= s.pending_ready_s:
            s.chunk, s.cursor, s.next_emit_s, s.has_pending = s.pending.copy(), s.pending_start, t, False
        if (s.has_pending and s.cursor >= self.K) or t + eps < s.next_emit_s:
            return s  # holding the last command (the chunk is used up and the next is not ready)
        if self.asynchronous and self.latency_ms is not None and not s.has_pending and 0 < s.cycle and s.cursor < self.K:
            # start at the last action at which the chunk can still be ready in time: the expected wait
            # (the last cycle's latency, up to the latency tick), up to a whole control period
            lead_s = np.ceil(self._delay_s(self._latency_ms(s)) / self.period_s - 1e-9) * self.period_s
            left_s = (self.K - s.cursor) * self.period_s  # until the current chunk is used up
            if left_s <= lead_s + eps:
                used_up_s = t + left_s
                # aligned: the robot runs the current chunk's last actions meanwhile, so the new chunk's first
                # as many actions are meant for moments that will have passed
                skip = min(self.K - s.cursor, self.K - 1) if self.align_async else 0
                s, new_chunk = self._cycle(s, t, observe)
                self._hold_back(s, t, new_chunk, not_before_s=used_up_s, start=skip)
        if s.cursor >= self.K:  # chunk used up: one sampler cycle on the current observation
            s, new_chunk = self._cycle(s, t, observe)
            if self.latency_ms is None:
                s.chunk, s.cursor = new_chunk, 0
            else:
                self._hold_back(s, t, new_chunk)
                return s
        row = s.chunk[s.cursor]
        if self.encodes_targets:
            s.action = self.target_action(row, self._command_of(observe) if command is None else command)
        else:
            s.action = row.copy()
        s.cursor, s.next_emit_s, s.stamp = s.cursor + 1, t + self.period_s, s.stamp + 1
        return s

    # ------------------------------------------------------------------ the LeRobot-style API
    def reset(self, seed: int | None = None) -> None:
        """Start an episode: blank window, empty queue, clock at 0 (and a new noise seed if given)."""
        if seed is not None:
            self.seed = int(seed)
        self.state = self.initial_state()
        self._ticks = 0
        self.replans: list[ReplanRecord] = []

    @property
    def clock_s(self) -> float:
        """The runtime's own clock: the time of the next ``select_action`` tick (0, tick_s, 2 tick_s, ...)."""
        return self._ticks * self.tick_s

    def select_action(self, observation, t_s: float | None = None) -> np.ndarray:
        """The command (A,) for this tick. Call it every ``tick_s`` (the control period, or the 20 ms
        latency tick); ``t_s`` defaults to the runtime's own clock (0, tick_s, 2 tick_s, ...)."""
        t = self.clock_s if t_s is None else float(t_s)
        observe = observation if callable(observation) else (lambda: observation)
        cycle = self.state.cycle
        self.state = self.step(self.state, t, observe)
        if self.state.cycle != cycle:
            self.replans.append(self.replan_record(self.state))
        self._ticks = int(round(t / self.tick_s)) + 1
        return self.state.action.copy()

    def predict_action_chunk(self, observation) -> np.ndarray:
        """Run one sampler cycle on ``observation`` and return its clean (K, A) chunk. The rolling window
        advances; the action queue ``select_action`` plays from is left alone."""
        self.state, chunk = self._cycle(self.state, self.clock_s, lambda: observation)
        self.replans.append(self.replan_record(self.state))
        return chunk


__all__ = ["WamPolicy", "PolicyState", "ReplanRecord", "load_policy_model", "check_interface", "parse_latency_ms",
           "INTERFACE", "IMAGE_KEY", "STATE_KEY", "COMMAND_KEY"]
