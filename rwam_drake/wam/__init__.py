"""Drake-free torch core of Rolling-WAM: schedules, MoT denoiser, window sampler, loss, checkpoints.

Importing this package imports torch but never pydrake.
"""

from .checkpoint import load_checkpoint, save_checkpoint
from .config import METHODS, WamConfig
from .flops import context_flops, denoiser_flops, flops_per_cycle
from .loss import NoiseProfile, flow_matching_loss, sample_noise_profile
from .model import Context, DenoiserOutput, Levels, MoTDenoiser, attention_bias, attention_mask
from .presets import PRESETS, WAM_B, WAM_S, WAM_T, preset
from .sampler import CycleOutput, Observation, WindowSampler, WindowState, cycle_generator
from .schedule import cycle_taus, init_levels, rolling_levels, shifted_sigma
from .text import tokenize
from .threads import set_torch_threads

__all__ = [
    "WamConfig", "METHODS", "MoTDenoiser", "DenoiserOutput", "Context", "Levels", "attention_mask", "attention_bias", "denoiser_flops",
    "context_flops", "flops_per_cycle", "PRESETS", "preset", "WAM_T", "WAM_S", "WAM_B", "set_torch_threads", "WindowSampler", "WindowState", "Observation", "CycleOutput",
    "cycle_generator", "flow_matching_loss", "sample_noise_profile", "NoiseProfile", "save_checkpoint",
    "load_checkpoint", "shifted_sigma", "rolling_levels", "init_levels", "cycle_taus", "tokenize",
]
