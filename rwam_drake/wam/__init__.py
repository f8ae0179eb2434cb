"""Drake-free torch core of Rolling-WAM: schedules, MoT denoiser, window sampler, loss, checkpoints.

Importing this package imports torch but never pydrake.
"""

from .checkpoint import load_checkpoint, save_checkpoint
from .config import METHODS, WamConfig
from .loss import NoiseProfile, ObjectPositionHead, flow_matching_loss, sample_noise_profile
from .model import Context, MoTDenoiser, attention_mask, context_flops, denoiser_flops, set_torch_threads
from .sampler import CycleOutput, Observation, WindowSampler, WindowState, cycle_generator
from .schedule import cycle_taus, init_levels, rolling_levels, shifted_sigma
from .text import tokenize

__all__ = [
    "WamConfig", "METHODS", "MoTDenoiser", "Context", "attention_mask", "denoiser_flops", "context_flops",
    "set_torch_threads", "WindowSampler", "WindowState", "Observation", "CycleOutput", "cycle_generator",
    "flow_matching_loss", "ObjectPositionHead", "sample_noise_profile", "NoiseProfile", "save_checkpoint", "load_checkpoint",
    "shifted_sigma", "rolling_levels", "init_levels", "cycle_taus", "tokenize",
]
