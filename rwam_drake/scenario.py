"""A run described by one typed, YAML-serializable ``Scenario``: task, seed, commander and its config,
world config. ``rwam_drake.world.build_world(scenario)`` builds its diagram.

    scenario = Scenario(task="plate_stack", seed=3, commander="rolling",
                        policy=PolicyConfig(checkpoint="runs/ck", latency_ms=30.0))
    scenario.save("run.yaml")                 # reproduce the run from this file
    Scenario.load("run.yaml") == scenario

YAML goes through Drake's ``yaml_dump_typed`` / ``yaml_load_typed`` (as Drake's ``hardware_sim``
scenarios do): unknown fields are refused by name.
"""

import math
from dataclasses import dataclass, field
from pathlib import Path

from rwam_drake import g1
from rwam_drake.wam.config import METHODS

POLICIES = ("expert", "expert_latent", "replay") + METHODS  # who drives the robot
LEARNED_POLICIES = METHODS                       # the learned ones: Rolling-WAM and its baselines


@dataclass
class WorldConfig:
    # 5 ms: the plant's cost is per step and the grasps hold at this step. It divides the 100 Hz layer's,
    # the 50 Hz decoder's and the 10 Hz camera/policy periods, so every update falls on a plant step.
    time_step_s: float = 0.005
    camera: bool = True
    camera_period_s: float = g1.CONTROL_PERIOD_S
    keep_frames: bool = True   # keep the 10 Hz head-camera frames (e.g. for --video)
    weld_pelvis: bool = False  # debugging only: never the default
    meshcat: bool = False      # serve a Meshcat view on 127.0.0.1


@dataclass
class PolicyConfig:
    """How a learned commander is made (and where the codec comes from, for any commander that uses it).

    ``checkpoint``: a ``rwam_drake.wam.save_checkpoint`` directory; without one ``untrained`` must be set
    (a seeded random initialisation runs). ``latency_ms``: None (chunks take effect at once),
    ``"measured"`` (their wall-clock compute time) or milliseconds; ``asynchronous``: with a latency, start
    each cycle early so that its chunk is ready when the current one is used up (``WamPolicy``);
    ``align_async`` (with it): start each such chunk at the action meant for the moment it takes effect.
    ``window`` (W) and ``num_steps`` (N) override the checkpoint's at run time (the window-size ablation):
    ``window`` alone takes N = W floor(N_model / W), the paper's rule (``schedule.steps_for_window``).
    ``noise_scale`` multiplies the sampler's fresh noise (a temperature beyond the paper; 1 = the paper's).
    ``instruction`` defaults to the task's,
    ``noise_seed`` to the episode seed; ``codec_dir`` / ``vision_dir`` to the shipped ``weights/``."""
    checkpoint: str | None = None
    untrained: bool = False
    latency_ms: float | str | None = None
    asynchronous: bool = False
    align_async: bool = False
    instruction: str | None = None
    noise_seed: int | None = None
    codec_dir: str | None = None
    vision_dir: str | None = None
    window: int | None = None
    num_steps: int | None = None
    noise_scale: float = 1.0


@dataclass
class MotionPerturbation:
    """Smooth noise on the motion the ``expert_latent`` commander executes (DART-style recovery data).

    With amplitudes > 0 the commander executes its plan plus a smooth per-joint offset (a sum of slow
    sinusoids, std = the amplitude, ramped in over the first ``ramp_s``) but still records the clean
    expert action: the latent that moves the robot from where the noise put it back onto the plan. A
    policy cloned from such episodes sees how to recover from its own drift. Zero (the default): none.
    ``seed`` defaults to the episode seed."""
    arms_rad: float = 0.0
    waist_rad: float = 0.0
    legs_rad: float = 0.0
    ramp_s: float = 1.0
    seed: int | None = None

    @property
    def active(self) -> bool:
        return max(self.arms_rad, self.waist_rad, self.legs_rad) > 0.0


@dataclass
class ReplayConfig:
    """The ``replay`` commander: episode ``episode`` of the dataset ``data`` played open loop, its motion
    latent optionally averaged over ``smooth_actions`` centred frames and/or given white Gaussian noise of
    ``noise_std`` x the dataset's per-dimension action std (seeded by ``noise_seed``). The scenario's task
    and seed must be the episode's. ``targets``: play its ``joint_targets`` labels instead (next-frame decoder
    commands and hand commands, ``windows.target_labels``), each encoded against the decoder's command."""
    data: str | None = None
    episode: int = 0
    smooth_actions: int = 1
    noise_std: float = 0.0
    noise_seed: int = 0
    targets: bool = False


@dataclass
class Scenario:
    task: str = "plate_stack"
    seed: int = 0
    commander: str = "expert"  # one of POLICIES
    policy: PolicyConfig = field(default_factory=PolicyConfig)
    world: WorldConfig = field(default_factory=WorldConfig)
    perturbation: MotionPerturbation = field(default_factory=MotionPerturbation)
    replay: ReplayConfig = field(default_factory=ReplayConfig)
    # The scripted expert plans as if every object lay this far [m] from where it is (world x, y, z): a
    # probe of how much localization error its grasps tolerate (``expert_eval --plan-offset-mm``).
    expert_plan_offset_m: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # ... and grasps with each palm this far [m] further out than planned (negative: deeper) and both
    # palms turned by this yaw [rad] about their midpoint: the grasp errors seen in learned policies
    # (``grasp_tolerance --axes wr``). Zero by default.
    expert_grip_slack_m: float = 0.0
    expert_grip_yaw_rad: float = 0.0
    # Widen the task's object position jitter by this factor (training demonstrations only: the
    # evaluation layouts are scale 1). ``collect --layout-scale``.
    layout_scale: float = 1.0

    def validate(self) -> "Scenario":
        """Raise a ValueError naming the field that cannot work."""
        from rwam_drake.policy import parse_latency_ms
        from rwam_drake.tasks import TASKS
        from rwam_drake.tasks.base import MAX_LAYOUT_SCALE
        if self.task not in TASKS:
            raise ValueError(f"scenario field 'task': unknown task {self.task!r}; valid tasks: {', '.join(sorted(TASKS))}")
        if self.commander not in POLICIES:
            raise ValueError(f"scenario field 'commander': unknown policy {self.commander!r}; "
                             f"valid policies: {', '.join(POLICIES)}")
        if self.commander in LEARNED_POLICIES and not self.world.camera:
            raise ValueError(f"policy {self.commander!r} needs the head camera: scenario field 'world.camera' must be true")
        if parse_latency_ms(self.policy.latency_ms) is None and self.policy.asynchronous:
            raise ValueError("scenario field 'policy.asynchronous' needs a latency: set 'policy.latency_ms' "
                             "(measured or milliseconds)")
        if self.policy.align_async and not self.policy.asynchronous:
            raise ValueError("scenario field 'policy.align_async' needs 'policy.asynchronous' (and a latency)")
        ns = self.policy.noise_scale
        if isinstance(ns, bool) or not isinstance(ns, (int, float)) or not 0.0 <= ns <= 2.0:
            raise ValueError(f"scenario field 'policy.noise_scale' must lie in [0, 2] (1 = the paper's sampler), got {ns!r}")
        for name in ("window", "num_steps"):
            v = getattr(self.policy, name)
            if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 1):
                raise ValueError(f"scenario field 'policy.{name}' must be an integer >= 1 or unset, got {v!r}")
        if self.commander == "replay" and not self.replay.data:
            raise ValueError("scenario field 'replay.data' must name a dataset for the replay commander")
        if self.replay.noise_std < 0:
            raise ValueError(f"scenario field 'replay.noise_std' must be >= 0, got {self.replay.noise_std!r}")
        if self.replay.targets and (self.replay.smooth_actions != 1 or self.replay.noise_std > 0):
            raise ValueError("scenario field 'replay.targets' plays joint targets as recorded: leave "
                             "'replay.smooth_actions' at 1 and 'replay.noise_std' at 0")
        pt = self.perturbation
        for name in ("arms_rad", "waist_rad", "legs_rad", "ramp_s"):
            if not getattr(pt, name) >= 0.0:
                raise ValueError(f"scenario field 'perturbation.{name}' must be >= 0, got {getattr(pt, name)!r}")
        if pt.active and self.commander != "expert_latent":
            raise ValueError(f"scenario field 'perturbation' applies to the expert_latent commander only, "
                             f"not {self.commander!r}")
        off = self.expert_plan_offset_m
        if len(off) != 3 or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in off):
            raise ValueError(f"scenario field 'expert_plan_offset_m' must be 3 finite numbers (x, y, z in m), got {off!r}")
        ls = self.layout_scale
        if isinstance(ls, bool) or not isinstance(ls, (int, float)) or not 0.0 < ls <= MAX_LAYOUT_SCALE:
            raise ValueError(f"scenario field 'layout_scale' must lie in (0, {MAX_LAYOUT_SCALE}] (1 = the evaluation "
                             f"layouts), got {ls!r}")
        for name, bound in (("expert_grip_slack_m", 0.05), ("expert_grip_yaw_rad", math.pi / 2)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not abs(v) < bound:
                raise ValueError(f"scenario field {name!r} must be a number of magnitude below {bound:.3g}, got {v!r}")
        for name in ("expert_plan_offset_m", "expert_grip_slack_m", "expert_grip_yaw_rad"):
            v = getattr(self, name)
            if (any(v) if isinstance(v, list) else v) and self.commander not in ("expert", "expert_latent"):
                raise ValueError(f"scenario field {name!r} applies to the expert commanders only, "
                                 f"not {self.commander!r}")
        return self

    @property
    def learned(self) -> bool:
        return self.commander in LEARNED_POLICIES

    # ------------------------------------------------------------------ YAML
    def to_yaml(self) -> str:
        from pydrake.common.yaml import yaml_dump_typed
        return yaml_dump_typed(self)

    @classmethod
    def from_yaml(cls, text: str, source: str = "scenario") -> "Scenario":
        from pydrake.common.yaml import yaml_load_typed
        try:
            return yaml_load_typed(schema=cls, data=text)
        except RuntimeError as e:
            raise ValueError(f"{source}: {e}") from None

    def save(self, path) -> Path:
        from rwam_drake.io import atomic_write_text
        return atomic_write_text(path, self.to_yaml())

    @classmethod
    def load(cls, path) -> "Scenario":
        p = Path(path)
        if not p.is_file():
            raise FileNotFoundError(f"scenario file missing: {p}")
        return cls.from_yaml(p.read_text(), str(p))
