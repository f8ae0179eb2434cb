"""Checkpoints: ``model.safetensors`` + ``config.json`` in one directory, each written atomically."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from safetensors.torch import load_file, save_file

from rwam_drake.io import atomic_write, atomic_write_text

from .config import WamConfig
from .model import MoTDenoiser

__all__ = ["save_checkpoint", "load_checkpoint", "save_weights_dir", "read_weights_meta", "load_state_checked",
           "config_from_fields", "file_sha256", "WEIGHTS_NAME", "CONFIG_NAME", "FORMAT_VERSION"]

WEIGHTS_NAME = "model.safetensors"
CONFIG_NAME = "config.json"
FORMAT_VERSION = 1


def save_weights_dir(path_dir, weights_name: str, state_dict: dict, meta: dict,
                     tensor_metadata: dict | None = None) -> Path:
    """Write ``path_dir/weights_name`` (safetensors) and ``path_dir/config.json`` (``meta`` and the weights
    file's ``weights_sha256``), each atomically. Shared by every model the project ships (denoiser, motion
    codec, frame autoencoder)."""
    d = Path(path_dir)
    d.mkdir(parents=True, exist_ok=True)
    tensors = {k: v.detach().cpu().contiguous() for k, v in state_dict.items()}
    atomic_write(d / weights_name, lambda p: save_file(tensors, p, metadata=tensor_metadata))
    meta = {**meta, "weights_sha256": file_sha256(d / weights_name)}
    atomic_write_text(d / CONFIG_NAME, json.dumps(meta, indent=2, sort_keys=True))
    return d


def file_sha256(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def read_weights_meta(path_dir, weights_name: str, what: str = "checkpoint", hint: str = "") -> tuple[dict, Path, Path]:
    """Check a weights directory holds ``config.json`` and ``weights_name``; return (meta, cfg_path, w_path).
    Errors name the missing file (``what`` says which model, ``hint`` how to make one)."""
    d = Path(path_dir)
    cfg_path, w_path = d / CONFIG_NAME, d / weights_name
    for p in (cfg_path, w_path):
        if not p.is_file():
            raise FileNotFoundError(f"{what} file missing: {p}" + (f" ({hint})" if hint else ""))
    try:
        meta = json.loads(cfg_path.read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"{cfg_path}: not valid JSON ({e})") from None
    if not isinstance(meta.get("config"), dict):
        raise ValueError(f"{cfg_path}: missing field 'config'")
    recorded = meta.get("weights_sha256")  # absent in directories written before it was recorded
    if recorded is not None and recorded != file_sha256(w_path):
        raise ValueError(f"{w_path}: its sha256 differs from {cfg_path}'s weights_sha256 (a replaced or "
                         f"corrupted weights file, or a config.json of other weights)")
    return meta, cfg_path, w_path


def config_from_fields(cls, raw: dict, cfg_path):
    """Build a config dataclass from JSON fields; unknown fields are named (lists become tuples)."""
    unknown = sorted(set(raw) - set(cls.__dataclass_fields__))
    if unknown:
        raise ValueError(f"{cfg_path}: unknown {cls.__name__} field(s) {unknown}")
    return cls(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in raw.items()})


def load_state_checked(model, w_path, cfg_path, device="cpu"):
    """Load safetensors weights into ``model``; an unreadable file, a missing, unexpected or mis-shaped tensor
    is named."""
    try:
        state = load_file(str(w_path), device=str(device))
    except Exception as e:  # safetensors raises its own error types for a truncated or corrupt file
        raise ValueError(f"{w_path}: not a readable safetensors file ({type(e).__name__}: {e})") from None
    own = model.state_dict()
    missing = sorted(set(own) - set(state))
    unexpected = sorted(set(state) - set(own))
    if missing or unexpected:
        raise ValueError(f"{w_path}: tensors do not match {cfg_path}: missing {missing[:5]}, unexpected {unexpected[:5]}")
    for k, v in state.items():
        if tuple(v.shape) != tuple(own[k].shape):
            raise ValueError(f"{w_path}: tensor '{k}' has shape {tuple(v.shape)}, config implies {tuple(own[k].shape)}")
    model.load_state_dict(state)
    return model


def save_checkpoint(path_dir, model: MoTDenoiser, config: WamConfig | None = None, extra: dict | None = None) -> Path:
    """Write ``path_dir/model.safetensors`` and ``path_dir/config.json`` (config + ``extra``, JSON-able)."""
    config = config or model.config
    meta = {"format_version": FORMAT_VERSION, "config": config.to_dict(), "extra": extra or {}}
    return save_weights_dir(path_dir, WEIGHTS_NAME, model.state_dict(), meta,
                            tensor_metadata={"format_version": str(FORMAT_VERSION)})


def load_checkpoint(path, expected_config: WamConfig | None = None, device="cpu"):
    """Rebuild the model from a checkpoint directory. Returns (model (eval mode), config, extra).

    ``expected_config``: if given, every architecture field must match (the error names the field).
    """
    meta, cfg_path, w_path = read_weights_meta(path, WEIGHTS_NAME)
    config = WamConfig.from_dict(meta["config"], source=str(cfg_path))
    extra = meta.get("extra", {})
    for name in ("method", "action_space", "window", "num_steps", "chunk_len"):
        recorded = extra.get(name)
        own = getattr(config, name) if name != "window" or config.method == "rolling" else 1
        if recorded is not None and recorded != own:
            raise ValueError(f"{cfg_path}: fields disagree: config.{name} is {getattr(config, name)!r}, "
                             f"extra.{name} is {recorded!r} (an edited or mixed checkpoint)")
    if expected_config is not None:
        for name in WamConfig.ARCH_FIELDS:
            a, b = getattr(config, name), getattr(expected_config, name)
            if a != b:
                raise ValueError(f"{cfg_path}: config field '{name}' is {a!r}, expected {b!r}")
    model = load_state_checked(MoTDenoiser(config), w_path, cfg_path, device)
    model.to(device).eval()
    return model, config, meta.get("extra", {})
