"""Frame autoencoder for the head camera (torch, Drake-free).

``FrameEncoder``: RGB uint8 (224, 320, 3) -> latent (16, 16) float32 = a 4 x 4 grid of 16-channel
cells (token t = row * 4 + col), standardized per channel (zero mean, unit variance over the training
frames). This is the observation latent the Rolling-WAM core expects (``WamConfig.video_tokens=16,
video_dim=16``). ``FrameDecoder`` maps a latent back to a (224, 320, 3) uint8 image, so the policy's
predicted future video latents can be looked at.

The network: 2x average-pool to 112 x 160, four stride-2 convolutions (SiLU) to 7 x 10 x 32, a 1x1
convolution to 16 channels, adaptive average pooling to 4 x 4. The decoder mirrors it with transposed
convolutions and a bilinear resize to 224 x 320. About 70 k parameters.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from rwam_drake.g1 import IMAGE_HEIGHT as HEIGHT, IMAGE_WIDTH as WIDTH  # noqa: E402
from rwam_drake.io import weights_dir  # noqa: E402

TOKENS, DIM = 16, 16
GRID = 4
WEIGHTS_DIR = weights_dir("vision")
VISION_FORMAT = 1


@dataclass(frozen=True)
class VisionConfig:
    width: int = 32
    tokens: int = TOKENS
    dim: int = DIM


class FrameEncoder(nn.Module):
    def __init__(self, cfg: VisionConfig):
        super().__init__()
        w = cfg.width
        self.net = nn.Sequential(
            nn.Conv2d(3, 16, 4, 2, 1), nn.SiLU(),
            nn.Conv2d(16, w, 4, 2, 1), nn.SiLU(),
            nn.Conv2d(w, w, 4, 2, 1), nn.SiLU(),
            nn.Conv2d(w, w, 4, 2, 1), nn.SiLU(),
            nn.Conv2d(w, cfg.dim, 1),
        )

    def forward(self, img: torch.Tensor) -> torch.Tensor:
        """img (B, 3, 224, 320) in [0, 1] -> raw latent (B, 16, 4, 4)."""
        x = F.avg_pool2d(img, 2)
        return F.adaptive_avg_pool2d(self.net(x), (GRID, GRID))


class FrameDecoder(nn.Module):
    def __init__(self, cfg: VisionConfig):
        super().__init__()
        w = cfg.width
        self.inp = nn.Conv2d(cfg.dim, w, 1)
        self.net = nn.Sequential(
            nn.SiLU(), nn.ConvTranspose2d(w, w, 4, 2, 1),
            nn.SiLU(), nn.ConvTranspose2d(w, w, 4, 2, 1),
            nn.SiLU(), nn.ConvTranspose2d(w, 16, 4, 2, 1),
            nn.SiLU(), nn.ConvTranspose2d(16, 3, 4, 2, 1),
        )

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        """raw latent (B, 16, 4, 4) -> image (B, 3, 224, 320) logits (sigmoid -> [0, 1])."""
        x = F.interpolate(self.inp(z), size=(7, 10), mode="bilinear", align_corners=False)
        x = self.net(x)  # (B, 3, 112, 160)
        return F.interpolate(x, size=(HEIGHT, WIDTH), mode="bilinear", align_corners=False)


class FrameAutoencoder(nn.Module):
    def __init__(self, cfg: VisionConfig | None = None):
        super().__init__()
        self.config = cfg or VisionConfig()
        self.encoder = FrameEncoder(self.config)
        self.decoder = FrameDecoder(self.config)
        self.register_buffer("mean", torch.zeros(self.config.dim))
        self.register_buffer("std", torch.ones(self.config.dim))

    # ------------------------------------------------------------------ tensors
    @staticmethod
    def to_tensor(images: np.ndarray) -> torch.Tensor:
        """(B, 224, 320, 3) uint8 -> (B, 3, 224, 320) float in [0, 1]."""
        return torch.from_numpy(np.ascontiguousarray(images)).permute(0, 3, 1, 2).float() / 255.0

    def raw_to_tokens(self, raw: torch.Tensor) -> torch.Tensor:
        """(B, 16, 4, 4) -> standardized tokens (B, 16 tokens, 16 dims)."""
        tok = raw.flatten(2).transpose(1, 2)
        return (tok - self.mean) / self.std

    def tokens_to_raw(self, tok: torch.Tensor) -> torch.Tensor:
        raw = tok * self.std + self.mean
        return raw.transpose(1, 2).reshape(-1, self.config.dim, GRID, GRID)

    # ------------------------------------------------------------------ numpy API
    @torch.inference_mode()
    def encode(self, rgb: np.ndarray) -> np.ndarray:
        """(224, 320, 3) or (B, 224, 320, 3) uint8 RGB -> (16, 16) or (B, 16, 16) float32 latent."""
        x = np.asarray(rgb)
        single = x.ndim == 3
        x = x[None] if single else x
        if x.shape[1:] != (HEIGHT, WIDTH, 3) or x.dtype != np.uint8:
            raise ValueError(f"FrameAutoencoder.encode: expected uint8 images of shape (..., {HEIGHT}, {WIDTH}, 3), "
                             f"got {x.dtype} {x.shape}")
        z = self.raw_to_tokens(self.encoder(self.to_tensor(x))).numpy().astype(np.float32)
        return z[0] if single else z

    @torch.inference_mode()
    def decode(self, latent: np.ndarray) -> np.ndarray:
        """(16, 16) or (B, 16, 16) latent -> (224, 320, 3) or (B, ...) uint8 RGB."""
        z = np.asarray(latent, np.float32)
        single = z.ndim == 2
        z = z[None] if single else z
        img = torch.sigmoid(self.decoder(self.tokens_to_raw(torch.from_numpy(z))))
        out = (img.permute(0, 2, 3, 1).numpy() * 255.0 + 0.5).clip(0, 255).astype(np.uint8)
        return out[0] if single else out


def save_vision(path_dir, model: FrameAutoencoder, extra: dict | None = None) -> Path:
    from rwam_drake.wam.checkpoint import save_weights_dir
    meta = {"format_version": VISION_FORMAT, "config": asdict(model.config), "extra": extra or {}}
    return save_weights_dir(path_dir, "vision.safetensors", model.state_dict(), meta)


def load_vision(path_dir=None) -> tuple[FrameAutoencoder, dict]:
    """Load a frame-autoencoder directory (default: the shipped ``weights/vision``)."""
    from rwam_drake.wam.checkpoint import config_from_fields, load_state_checked, read_weights_meta
    meta, cfg_path, w_path = read_weights_meta(path_dir if path_dir is not None else WEIGHTS_DIR, "vision.safetensors",
                                               "frame-encoder checkpoint", "run `python -m rwam_drake.tools.train_vision`")
    model = load_state_checked(FrameAutoencoder(config_from_fields(VisionConfig, meta["config"], cfg_path)), w_path, cfg_path)
    return model.eval(), meta.get("extra", {})


def vision_weights_digest(path_dir=None) -> str:
    """SHA-256 of a frame-encoder directory's weights file: which encoder a policy was trained with."""
    import hashlib
    return hashlib.sha256((Path(path_dir if path_dir is not None else WEIGHTS_DIR) / "vision.safetensors").read_bytes()).hexdigest()
