"""SONIC-style motion-latent codec (torch, Drake-free).

The policy's 78-d action is [64-d motion latent | 7 left hand | 7 right hand]. The motion latent is
2 tokens x 32 dims, finite-scalar-quantized (FSQ: 32 levels per dim on [-1, 1], straight-through
gradient), as in SONIC's vision-language-action interface.

* ``MotionEncoder``: the next 0.1 s of body joint targets at 50 Hz, (5, 29) rad -> latent (2, 32),
  given the decoder's current command (its last action, 29): the encoder sees the targets relative to
  where the decoder is, so a decoded motion never drifts (the latent carries the correction).
* ``MotionDecoder``: MLP (SiLU) from latent (64) + phase (which of the 5 ticks, one-hot 5) +
  proprioception (base angular velocity 3, 29 joint positions, 29 joint velocities, last action 29)
  -> the 29 normalized body actions of that tick; joint target = action * scale + default angle.

Timing convention (shared with ``rwam_drake.systems.sonic.SonicDecoder``): a latent emitted at time t
encodes the body targets of the decoder ticks t + 0.02 k for k = 1..5 ("phase" k - 1); the decoder's
"last action" is its own previous normalized output.

The phase input is this project's addition to SONIC's decoder inputs: with a latent held for 5 ticks,
the decoder must know which of the 5 targets to produce, and the phase makes that explicit.

Normalisation: ``scale`` = half the URDF range of each body joint, ``default`` = the standing pose.
Both are stored in the codec's ``config.json`` so a checkpoint is self-contained.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
from torch import nn

from rwam_drake import g1
from rwam_drake.g1 import LATENT_DIM, LATENT_SIZE, LATENT_TOKENS, NUM_BODY
from rwam_drake.io import weights_dir

FSQ_LEVELS = 32
STEPS = g1.DECODER_TICKS_PER_ACTION  # 50 Hz ticks per 0.1 s latent
DT = g1.DECODER_PERIOD_S
PROPRIO_SIZE = 3 + 3 * NUM_BODY  # base angular velocity + q + v + last action = 90
ANG_VEL_SCALE = 0.25
JOINT_VEL_SCALE = 0.05
DELTA_GAIN = 5.0  # encoder input gain on (future - last) normalized actions

WEIGHTS_DIR = weights_dir("codec")
CODEC_FORMAT = 1


def fsq_grid(x: torch.Tensor, levels: int = FSQ_LEVELS) -> torch.Tensor:
    """Nearest of ``levels`` evenly spaced values on [-1, 1] (no gradient)."""
    step = 2.0 / (levels - 1)
    x64 = x.double().clamp(-1.0, 1.0)  # float64, like quantize_latent: both give the same float32 values
    return (torch.round((x64 + 1.0) / step) * step - 1.0).to(x.dtype)


def fsq(x: torch.Tensor, levels: int = FSQ_LEVELS) -> torch.Tensor:
    """Finite scalar quantization of pre-activations: tanh to (-1, 1), then to the grid, with a
    straight-through gradient (the forward value is on the grid, the gradient is tanh's)."""
    z = torch.tanh(x)
    return z + (fsq_grid(z, levels) - z).detach()


def quantize_latent(latent: np.ndarray, levels: int = FSQ_LEVELS) -> np.ndarray:
    """Project any latent (e.g. a policy's continuous output) onto the FSQ grid (clip, round)."""
    step = 2.0 / (levels - 1)
    z = np.clip(np.asarray(latent, np.float64), -1.0, 1.0)
    return (np.round((z + 1.0) / step) * step - 1.0).astype(np.float32)


@dataclass(frozen=True)
class CodecConfig:
    hidden_enc: int = 256
    hidden_dec: int = 256
    layers_enc: int = 2
    layers_dec: int = 3
    levels: int = FSQ_LEVELS
    default: tuple = field(default_factory=tuple)  # 29 standing-pose angles [rad]
    scale: tuple = field(default_factory=tuple)    # 29 action scales [rad]

    def arrays(self):
        d, s = np.asarray(self.default, np.float64), np.asarray(self.scale, np.float64)
        if d.shape != (NUM_BODY,) or s.shape != (NUM_BODY,) or np.any(s <= 0):
            raise ValueError(f"CodecConfig.default/scale must hold {NUM_BODY} values (scale > 0), got "
                             f"{d.shape} / {s.shape}")
        return d, s


def _mlp(n_in: int, hidden: int, layers: int, n_out: int) -> nn.Sequential:
    mods, k = [], n_in
    for _ in range(layers):
        mods += [nn.Linear(k, hidden), nn.SiLU()]
        k = hidden
    mods.append(nn.Linear(k, n_out))
    return nn.Sequential(*mods)


class MotionEncoder(nn.Module):
    """(B, 5, 29) normalized future body actions + (B, 29) current (last) action -> (B, 2, 32) FSQ latent."""

    def __init__(self, cfg: CodecConfig):
        super().__init__()
        self.levels = cfg.levels
        self.net = _mlp(STEPS * NUM_BODY + NUM_BODY, cfg.hidden_enc, cfg.layers_enc, LATENT_SIZE)

    def pre(self, actions: torch.Tensor, last: torch.Tensor) -> torch.Tensor:
        delta = (actions - last[:, None, :]) * DELTA_GAIN
        return self.net(torch.cat([delta.flatten(1), last], dim=1))

    def forward(self, actions: torch.Tensor, last: torch.Tensor) -> torch.Tensor:
        """Training path (straight-through gradient)."""
        return fsq(self.pre(actions, last), self.levels).view(-1, LATENT_TOKENS, LATENT_DIM)

    def quantized(self, actions: torch.Tensor, last: torch.Tensor) -> torch.Tensor:
        """Inference path: exactly on the FSQ grid."""
        return fsq_grid(torch.tanh(self.pre(actions, last)), self.levels).view(-1, LATENT_TOKENS, LATENT_DIM)


class MotionDecoder(nn.Module):
    """latent (B, 64), phase (B,) int, proprio (B, 90) -> (B, 29) normalized action (residual on the
    last action, which is the last 29 entries of ``proprio``)."""

    def __init__(self, cfg: CodecConfig):
        super().__init__()
        self.net = _mlp(LATENT_SIZE + STEPS + PROPRIO_SIZE, cfg.hidden_dec, cfg.layers_dec, NUM_BODY)

    def forward(self, latent: torch.Tensor, phase: torch.Tensor, proprio: torch.Tensor) -> torch.Tensor:
        one_hot = nn.functional.one_hot(phase.long(), STEPS).to(latent.dtype)
        x = torch.cat([latent.flatten(1), one_hot, proprio], dim=1)
        return proprio[:, -NUM_BODY:] + self.net(x)


class MotionCodec(nn.Module):
    def __init__(self, cfg: CodecConfig):
        super().__init__()
        self.config = cfg
        self.encoder = MotionEncoder(cfg)
        self.decoder = MotionDecoder(cfg)
        d, s = cfg.arrays()
        self.register_buffer("default", torch.tensor(d, dtype=torch.float32), persistent=False)
        self.register_buffer("scale", torch.tensor(s, dtype=torch.float32), persistent=False)

    # ------------------------------------------------------------------ numpy helpers (inference)
    def normalize(self, targets_rad: np.ndarray) -> np.ndarray:
        d, s = self.config.arrays()
        return ((np.asarray(targets_rad, np.float64) - d) / s).astype(np.float32)

    def denormalize(self, actions: np.ndarray) -> np.ndarray:
        d, s = self.config.arrays()
        return np.asarray(actions, np.float64) * s + d

    @torch.inference_mode()
    def encode(self, targets_rad: np.ndarray, last_target_rad: np.ndarray) -> np.ndarray:
        """(5, 29) or (B, 5, 29) next body targets [rad], given the current command (29) or (B, 29)
        [rad] -> (64,) or (B, 64) latent on the FSQ grid."""
        x = np.asarray(targets_rad)
        single = x.ndim == 2
        if x.shape[-2:] != (STEPS, NUM_BODY):
            raise ValueError(f"encode: targets must have shape (..., {STEPS}, {NUM_BODY}), got {x.shape}")
        last = np.asarray(last_target_rad).reshape(-1, NUM_BODY)
        z = self.encoder.quantized(torch.from_numpy(self.normalize(x.reshape(-1, STEPS, NUM_BODY))),
                                   torch.from_numpy(self.normalize(last)))
        z = z.reshape(-1, LATENT_SIZE).numpy().copy()
        return z[0] if single else z

    @torch.inference_mode()
    def decode_step(self, latent: np.ndarray, phase: int, proprio: np.ndarray) -> np.ndarray:
        """One 50 Hz tick: latent (64,), phase in 0..4, proprio (90,) -> normalized action (29,)."""
        lat = torch.from_numpy(quantize_latent(np.asarray(latent).reshape(1, LATENT_SIZE), self.config.levels))
        pro = torch.from_numpy(np.asarray(proprio, np.float32).reshape(1, PROPRIO_SIZE))
        return self.decoder(lat, torch.tensor([int(phase)]), pro)[0].numpy().astype(np.float64)


def line_latent(codec: MotionCodec, target_rad: np.ndarray, command_rad: np.ndarray) -> np.ndarray:
    """The latent (64,) that takes the decoder from its command now (29) [rad] to ``target_rad`` (29) over its
    next five ticks, on a straight line: how a body target 0.1 s ahead (a ``joint_targets`` action) becomes
    the 64-d motion latent, relative to where the decoder is, as the expert's latents are."""
    cmd = np.asarray(command_rad, np.float64)
    frac = np.arange(1, STEPS + 1, dtype=np.float64)[:, None] / STEPS
    return codec.encode(cmd + (np.asarray(target_rad, np.float64) - cmd) * frac, cmd)


def proprioception(base_ang_vel, joint_q29, joint_v29, last_action29, codec_cfg: CodecConfig) -> np.ndarray:
    """The decoder's 90-d proprioception vector (scaled) from physical quantities (rad, rad/s)."""
    d, s = codec_cfg.arrays()
    return np.concatenate([np.asarray(base_ang_vel, np.float64) * ANG_VEL_SCALE,
                           (np.asarray(joint_q29, np.float64) - d) / s,
                           np.asarray(joint_v29, np.float64) * JOINT_VEL_SCALE,
                           np.asarray(last_action29, np.float64)]).astype(np.float32)


def decode_sequence(codec: MotionCodec, targets_rad: np.ndarray, lag_ticks: int = 2) -> np.ndarray:
    """Closed-loop reconstruction of a (T, 29) target trajectory: every 5 ticks encode the next 5
    targets, then decode tick by tick feeding the decoder its OWN previous output as last action and
    a lagged copy of its outputs as measured joint positions (a kinematic stand-in for the robot).
    Returns the (T', 29) decoded targets [rad] for T' = 5 * floor((T - 1) / 5) ticks after the first."""
    T = (len(targets_rad) - 1) // STEPS * STEPS
    out = [np.asarray(targets_rad[0], np.float64)]
    last = codec.normalize(targets_rad[0])
    for i in range(0, T, STEPS):
        z = codec.encode(targets_rad[1 + i:1 + i + STEPS], codec.denormalize(last))
        for k in range(STEPS):
            q = out[max(0, len(out) - 1 - lag_ticks)]
            q_prev = out[max(0, len(out) - 2 - lag_ticks)]
            pro = proprioception(np.zeros(3), q, (q - q_prev) / DT, last, codec.config)
            last = codec.decode_step(z, k, pro).astype(np.float32)
            out.append(codec.denormalize(last))
    return np.array(out[1:])


# ---------------------------------------------------------------------- checkpoints
def save_codec(path_dir, codec: MotionCodec, extra: dict | None = None) -> Path:
    from rwam_drake.wam.checkpoint import save_weights_dir
    meta = {"format_version": CODEC_FORMAT, "config": asdict(codec.config), "extra": extra or {}}
    return save_weights_dir(path_dir, "codec.safetensors", codec.state_dict(), meta)


def codec_weights_digest(path_dir=None) -> str:
    """SHA-256 of a codec directory's weights file: which codec a policy's actions were made with."""
    import hashlib
    return hashlib.sha256((Path(path_dir if path_dir is not None else WEIGHTS_DIR) / "codec.safetensors").read_bytes()).hexdigest()


def load_codec(path_dir=None) -> tuple[MotionCodec, dict]:
    """Load a codec directory (default: the shipped ``weights/codec``). Returns (codec.eval(), extra)."""
    from rwam_drake.wam.checkpoint import config_from_fields, load_state_checked, read_weights_meta
    meta, cfg_path, w_path = read_weights_meta(path_dir if path_dir is not None else WEIGHTS_DIR, "codec.safetensors",
                                               "codec checkpoint", "run `python -m rwam_drake.tools.train_codec`")
    codec = load_state_checked(MotionCodec(config_from_fields(CodecConfig, meta["config"], cfg_path)), w_path, cfg_path)
    return codec.eval(), meta.get("extra", {})
