"""A run described by one typed, YAML-serializable ``Scenario``: task, seed, the commander (a typed union of
the expert, expert_latent, replay and learned-policy configs) and the world (Drake's own plant, camera and
visualization configs). ``rwam_drake.world.build_world(scenario)`` builds its diagram.

    scenario = Scenario(task="plate_stack", seed=3,
                        commander=PolicyConfig(method="rolling", checkpoint="runs/ck", latency_ms=30.0))
    scenario.save("run.yaml")                 # reproduce the run from this file
    Scenario.load("run.yaml") == scenario

In YAML the commander's type is its tag: ``commander: !PolicyConfig {method: rolling, checkpoint: runs/ck}``.

YAML goes through Drake's ``yaml_dump_typed`` / ``yaml_load_typed`` (as Drake's ``hardware_sim``
scenarios do): unknown fields are refused by name.
"""

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Union

from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.sensors import CameraConfig
from pydrake.visualization import VisualizationConfig

from rwam_drake import g1
from rwam_drake.wam.config import METHODS

POLICIES = ("expert", "expert_latent", "replay") + METHODS  # who drives the robot
LEARNED_POLICIES = METHODS                       # the learned ones: Rolling-WAM and its baselines


# The scenes' physics, numbered: raise it at every change that moves a rollout (plant defaults, contact
# properties). Evaluation records and collections carry it, so that a resume never mixes two physics.
# 1: every task at 5 ms and Drake's near-rigid threshold; 2: each task's own plant (Task.plant_time_step_s):
# plate_stack and doll_place at 10 ms and 0.1, bead_pour as before (thirty-ninth session).
PHYSICS_VERSION = 2


def plant_config(task, time_step_s: float | None = None) -> MultibodyPlantConfig:
    """The plant of ``task`` (a task name or ``Task``): SAP (the implicit PD gains need it) at the task's step
    and near-rigid threshold (``Task.plant_time_step_s``: 10 ms, bead_pour 5 ms), or at ``time_step_s``. Each
    step divides the 100 Hz layer's, the 50 Hz decoder's and the 10 Hz camera/policy periods, so every update
    falls on a plant step."""
    if isinstance(task, str):
        from rwam_drake.tasks import TASKS
        if task not in TASKS:
            raise ValueError(f"unknown task {task!r}; valid tasks: {', '.join(sorted(TASKS))}")
        task = TASKS[task]
    step = task.plant_time_step_s if time_step_s is None else float(time_step_s)
    return MultibodyPlantConfig(time_step=step, discrete_contact_approximation="sap",
                                sap_near_rigid_threshold=task.sap_near_rigid_threshold)


def head_camera_config() -> CameraConfig:
    """The head camera (a RealSense D435 colour camera): 320x224 at a 58 deg vertical field of view, 10 Hz."""
    return CameraConfig(name="head_camera", width=g1.IMAGE_WIDTH, height=g1.IMAGE_HEIGHT,
                        focal=CameraConfig.FovDegrees(y=58.0), clipping_near=0.05, clipping_far=5.0, z_near=0.06,
                        z_far=4.9, renderer_name="vtk_renderer", renderer_class="RenderEngineVtk",
                        fps=1.0 / g1.CONTROL_PERIOD_S)


@dataclass(eq=False)
class WorldConfig:
    """The station: Drake's own configs for the plant, the head camera and the Meshcat visualization (as
    Drake's ``examples/hardware_sim`` scenarios compose them), and what to keep."""
    plant: MultibodyPlantConfig | None = None  # None: the task's (``plant_config(task)``)
    camera: bool = True          # the head camera (a learned policy needs it)
    head_camera: CameraConfig = field(default_factory=head_camera_config)
    keep_frames: bool = True     # keep the head-camera frames (e.g. for --video)
    weld_pelvis: bool = False    # debugging only: never the default
    meshcat: bool = False        # serve a Meshcat view on 127.0.0.1, drawn as ``visualization`` says
    visualization: VisualizationConfig = field(default_factory=VisualizationConfig)

    @property
    def camera_period_s(self) -> float:
        return 1.0 / self.head_camera.fps

    def __eq__(self, other) -> bool:  # Drake's config classes compare by identity: compare what they hold
        from pydrake.common.yaml import yaml_dump_typed
        return isinstance(other, WorldConfig) and yaml_dump_typed(self) == yaml_dump_typed(other)

    def validate(self) -> None:
        """Raise a ValueError naming the field that cannot work."""
        step = 0.01 if self.plant is None else self.plant.time_step
        if not (isinstance(step, (int, float)) and math.isfinite(step) and 0.0 < step <= 0.01):
            raise ValueError(f"scenario field 'world.plant.time_step' must lie in (0, 0.01] s, got {step!r}")
        if self.plant is not None and self.plant.discrete_contact_approximation != "sap":
            raise ValueError(f"scenario field 'world.plant.discrete_contact_approximation' must be 'sap' (the "
                             f"actuators' implicit PD gains need it), got {self.plant.discrete_contact_approximation!r}")
        cam = self.head_camera
        if (cam.width, cam.height) != (g1.IMAGE_WIDTH, g1.IMAGE_HEIGHT):
            raise ValueError(f"scenario field 'world.head_camera' width x height must be {g1.IMAGE_WIDTH}x"
                             f"{g1.IMAGE_HEIGHT} (the frame encoder's input), got {cam.width}x{cam.height}")
        if not cam.fps > 0:
            raise ValueError(f"scenario field 'world.head_camera.fps' must be > 0, got {cam.fps!r}")
        default = head_camera_config()
        for name in ("capture_offset", "output_delay", "rgb", "depth", "label", "show_rgb", "background",
                     "renderer_class", "do_compress", "lcm_bus"):
            if repr(getattr(cam, name)) != repr(getattr(default, name)):  # fields the station's camera has no use for
                raise ValueError(f"scenario field 'world.head_camera.{name}' is not used by the station's head camera "
                                 f"(an unsampled RgbdSensor that renders when asked): leave it at "
                                 f"{getattr(default, name)!r}")
        for name in ("X_PB", "X_BC", "X_BD"):
            X = getattr(cam, name).GetDeterministicValue()
            if getattr(cam, name).base_frame or not X.IsExactlyIdentity():
                raise ValueError(f"scenario field 'world.head_camera.{name}': the head camera is mounted on "
                                 f"d435_link by the station; leave its poses at the identity")


def _finite(v) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)


def _check_probe(c, where: str) -> None:
    """The expert's localization and grasp probes (``plan_offset_m``, ``grip_slack_m``, ``grip_yaw_rad``)."""
    off = c.plan_offset_m
    if len(off) != 3 or not all(_finite(v) for v in off):
        raise ValueError(f"scenario field '{where}.plan_offset_m' must be 3 finite numbers (x, y, z in m), got {off!r}")
    for name, bound in (("grip_slack_m", 0.05), ("grip_yaw_rad", math.pi / 2)):
        v = getattr(c, name)
        if not (_finite(v) and abs(v) < bound):
            raise ValueError(f"scenario field '{where}.{name}' must be a number of magnitude below {bound:.3g}, got {v!r}")


@dataclass
class ExpertConfig:
    """The ``expert`` commander: the task's scripted expert drives the whole-body layer directly.

    ``plan_offset_m``: it plans as if every object lay this far [m] from where it is (world x, y, z), a probe of
    how much localization error its grasps tolerate (``expert_eval --plan-offset-mm``). ``grip_slack_m`` /
    ``grip_yaw_rad``: it grasps with each palm this far further out than planned (negative: deeper) and both
    palms turned by this yaw about their midpoint (``grasp_tolerance``). Zero by default."""
    plan_offset_m: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    grip_slack_m: float = 0.0
    grip_yaw_rad: float = 0.0

    @property
    def name(self) -> str:
        return "expert"

    def validate(self) -> None:
        _check_probe(self, "commander")


@dataclass
class MotionPerturbation:
    """Smooth noise on the motion the ``expert_latent`` commander executes (DART-style recovery data).

    With amplitudes > 0 the commander executes its plan plus a smooth per-joint offset (a sum of slow
    sinusoids, std = the amplitude, ramped in over the first ``ramp_s``) but still records the clean
    expert action: the latent that moves the robot from where the noise put it back onto the plan. A
    policy cloned from such episodes sees how to recover from its own drift. Zero (the default): none.

    ``layout_shift_m`` > 0: the body executes the plan made for the objects shifted by a seeded horizontal
    offset (each of x, y uniform in +-this), faded to the true plan on the way into each contact (so the
    grasps still hold) and back out after it, while the recorded labels stay the true plan's. The states
    then point at a wrong layout and only the frame at the right one: the data that a policy copying its
    own state (instead of looking) is wrong on. ``seed`` defaults to the episode seed."""
    arms_rad: float = 0.0
    waist_rad: float = 0.0
    legs_rad: float = 0.0
    ramp_s: float = 1.0
    seed: int | None = None
    layout_shift_m: float = 0.0

    @property
    def active(self) -> bool:
        return max(self.arms_rad, self.waist_rad, self.legs_rad, self.layout_shift_m) > 0.0

    def layout_offset_m(self, episode_seed: int) -> tuple[float, float]:
        """The (x, y) offset, in metres, of the layout the body plans for: each uniform in +-layout_shift_m,
        from its own stream of the seed (apart from the task's and the noise's); (0, 0) when off."""
        if self.layout_shift_m <= 0:
            return 0.0, 0.0
        import numpy as np
        rng = np.random.default_rng([int(episode_seed if self.seed is None else self.seed), 0x736866])
        x, y = rng.uniform(-self.layout_shift_m, self.layout_shift_m, 2)
        return float(x), float(y)


@dataclass
class ExpertLatentConfig:
    """The ``expert_latent`` commander: the scripted expert through the motion-latent codec (encode ->
    decode), the path every demonstration takes. The probes are ``ExpertConfig``'s; ``perturbation`` adds
    recovery noise; ``codec_dir`` defaults to the shipped ``weights/codec``. ``plan_labels``: record the plan's
    joint targets (``plan_targets``) unperturbed too, clean ``joint_targets`` labels (the recorded commands
    carry the codec's reconstruction error, 2-5 mrad on the legs); a perturbed episode always records them."""
    plan_offset_m: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    grip_slack_m: float = 0.0
    grip_yaw_rad: float = 0.0
    perturbation: MotionPerturbation = field(default_factory=MotionPerturbation)
    codec_dir: str | None = None
    plan_labels: bool = False

    @property
    def name(self) -> str:
        return "expert_latent"

    def validate(self) -> None:
        _check_probe(self, "commander")
        for name in ("arms_rad", "waist_rad", "legs_rad", "ramp_s", "layout_shift_m"):
            v = getattr(self.perturbation, name)
            if not (_finite(v) and v >= 0.0):
                raise ValueError(f"scenario field 'commander.perturbation.{name}' must be >= 0, got {v!r}")


@dataclass
class ReplayConfig:
    """The ``replay`` commander: episode ``episode`` of the dataset ``data`` played open loop, its motion
    latent optionally averaged over ``smooth_actions`` centred frames and/or given white Gaussian noise of
    ``noise_std`` x the dataset's per-dimension action std (seeded by ``noise_seed``). The scenario's task
    and seed must be the episode's. ``targets``: play its ``joint_targets`` labels instead (next-frame decoder
    commands and hand commands, or a perturbed episode's recorded plan targets: ``windows.target_labels``),
    each encoded against the decoder's command."""
    data: str | None = None
    episode: int = 0
    smooth_actions: int = 1
    noise_std: float = 0.0
    noise_seed: int = 0
    targets: bool = False
    codec_dir: str | None = None

    @property
    def name(self) -> str:
        return "replay"

    def validate(self) -> None:
        if not self.data:
            raise ValueError("scenario field 'commander.data' must name a dataset for the replay commander")
        if not (_finite(self.noise_std) and self.noise_std >= 0):
            raise ValueError(f"scenario field 'commander.noise_std' must be >= 0, got {self.noise_std!r}")
        if self.targets and (self.smooth_actions != 1 or self.noise_std > 0):
            raise ValueError("scenario field 'commander.targets' plays joint targets as recorded: leave "
                             "'commander.smooth_actions' at 1 and 'commander.noise_std' at 0")


@dataclass
class PolicyConfig:
    """A learned commander: ``method`` rolling (Rolling-WAM) or a baseline (joint, fast).

    ``checkpoint``: a ``rwam_drake.wam.save_checkpoint`` directory; without one ``untrained`` must be set
    (a seeded random initialisation runs). ``latency_ms``: None (chunks take effect at once),
    ``"measured"`` (their wall-clock compute time) or milliseconds; ``asynchronous``: with a latency, start
    each cycle early so that its chunk is ready when the current one is used up (``WamPolicy``);
    ``align_async`` (with it): start each such chunk at the action meant for the moment it takes effect.
    ``window`` (W) and ``num_steps`` (N) override the checkpoint's at run time (the window-size ablation):
    ``window`` alone takes N = W floor(N_model / W), the paper's rule (``schedule.steps_for_window``).
    ``noise_scale`` multiplies the sampler's fresh noise (a temperature beyond the paper; 1 = the paper's).
    ``instruction`` defaults to the task's, ``noise_seed`` to the episode seed; ``codec_dir`` /
    ``vision_dir`` to the shipped ``weights/``."""
    method: str = "rolling"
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
    imagination: str = "carried"  # "still": each rolling cycle's carried video replaced by the still world

    @property
    def name(self) -> str:
        return self.method

    def validate(self) -> None:
        from rwam_drake.policy import parse_latency_ms
        if self.method not in METHODS:
            raise ValueError(f"scenario field 'commander.method': unknown method {self.method!r}; "
                             f"valid methods: {', '.join(METHODS)}")
        if parse_latency_ms(self.latency_ms) is None and self.asynchronous:
            raise ValueError("scenario field 'commander.asynchronous' needs a latency: set 'commander.latency_ms' "
                             "(measured or milliseconds)")
        if self.align_async and not self.asynchronous:
            raise ValueError("scenario field 'commander.align_async' needs 'commander.asynchronous' (and a latency)")
        if self.checkpoint is not None and self.untrained:
            raise ValueError("scenario fields 'commander.checkpoint' and 'commander.untrained' exclude each other "
                             "(a checkpoint's weights, or a seeded random initialisation)")
        ns = self.noise_scale
        if not (_finite(ns) and 0.0 <= ns <= 2.0):
            raise ValueError(f"scenario field 'commander.noise_scale' must lie in [0, 2] (1 = the paper's sampler), "
                             f"got {ns!r}")
        if self.imagination not in ("carried", "still"):
            raise ValueError(f"scenario field 'commander.imagination' must be carried or still, got {self.imagination!r}")
        for name in ("window", "num_steps"):
            v = getattr(self, name)
            if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 1):
                raise ValueError(f"scenario field 'commander.{name}' must be an integer >= 1 or unset, got {v!r}")


# Who drives the robot: the YAML names the type (``commander: !PolicyConfig {method: rolling, ...}``);
# an untagged mapping is an ExpertConfig.
Commander = Union[ExpertConfig, ExpertLatentConfig, ReplayConfig, PolicyConfig]


def commander_for(name: str, **fields) -> Commander:
    """The commander config of a policy name (``POLICIES``: expert, expert_latent, replay, rolling, ...)."""
    if name in LEARNED_POLICIES:
        return PolicyConfig(method=name, **fields)
    types = {"expert": ExpertConfig, "expert_latent": ExpertLatentConfig, "replay": ReplayConfig}
    if name not in types:
        raise ValueError(f"unknown policy {name!r}; valid policies: {', '.join(POLICIES)}")
    return types[name](**fields)


def _written_plant(text: str) -> dict | None:
    """The ``world.plant`` mapping as a scenario file writes it, or None (the commander's ``!Tag`` read as
    a plain mapping: only the plant is wanted here)."""
    import yaml

    class Untagged(yaml.SafeLoader):
        pass
    Untagged.add_multi_constructor("!", lambda loader, _tag, node: loader.construct_mapping(node)
                                   if isinstance(node, yaml.MappingNode) else None)
    try:
        raw = yaml.load(text, Loader=Untagged)  # noqa: S506 (a SafeLoader)
    except yaml.YAMLError:
        return None
    world = raw.get("world") if isinstance(raw, dict) else None
    plant = world.get("plant") if isinstance(world, dict) else None
    return plant if isinstance(plant, dict) else None


def _refuse_old_format(text: str, source: str) -> None:
    """A scenario written before the commander was typed (``commander: rolling`` beside ``policy:``) names
    the new form instead of failing on a field it cannot place."""
    import yaml
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError:
        return  # the typed loader reports the syntax error
    if not isinstance(raw, dict):
        return
    old = [k for k in ("policy", "replay", "perturbation", "expert_plan_offset_m", "expert_grip_slack_m",
                       "expert_grip_yaw_rad") if k in raw]
    if isinstance(raw.get("commander"), str) or old or "time_step_s" in (raw.get("world") or {}):
        raise ValueError(f"{source}: an older scenario format ({', '.join(old) or 'commander: ' + str(raw.get('commander'))}"
                         f"): the commander is now a typed config, e.g. 'commander: !PolicyConfig {{method: rolling, "
                         f"checkpoint: weights/policy}}' or '!ExpertLatentConfig {{perturbation: ...}}', and the plant's "
                         f"step is 'world: {{plant: {{time_step: 0.01}}}}' (docs/integration.md)")


@dataclass
class Scenario:
    task: str = "plate_stack"
    seed: int = 0
    commander: Commander = field(default_factory=ExpertConfig)
    world: WorldConfig = field(default_factory=WorldConfig)
    # Widen the task's object position jitter by this factor (a diagnostic of the experts: the evaluation
    # and training layouts are scale 1; ``expert_eval --layout-scale``).
    layout_scale: float = 1.0

    def validate(self) -> "Scenario":
        """Raise a ValueError naming the field that cannot work."""
        from rwam_drake.tasks import TASKS
        from rwam_drake.tasks.base import MAX_LAYOUT_SCALE
        if self.task not in TASKS:
            raise ValueError(f"scenario field 'task': unknown task {self.task!r}; valid tasks: {', '.join(sorted(TASKS))}")
        if not isinstance(self.commander, Commander.__args__):
            raise ValueError(f"scenario field 'commander' must be one of {[t.__name__ for t in Commander.__args__]}, "
                             f"got {self.commander!r}")
        self.commander.validate()
        self.world.validate()
        if self.learned and not self.world.camera:
            raise ValueError(f"policy {self.name!r} needs the head camera: scenario field 'world.camera' must be true")
        ls = self.layout_scale
        if not (_finite(ls) and 0.0 < ls <= MAX_LAYOUT_SCALE):
            raise ValueError(f"scenario field 'layout_scale' must lie in (0, {MAX_LAYOUT_SCALE}] (1 = the evaluation "
                             f"layouts), got {ls!r}")
        return self

    def plant(self) -> MultibodyPlantConfig:
        """The plant this scenario runs: ``world.plant``, or the task's where that is None."""
        return self.world.plant if self.world.plant is not None else plant_config(self.task)

    @property
    def time_step_s(self) -> float:
        return self.plant().time_step

    def resolved(self) -> "Scenario":
        """A copy with the task's plant written in (``world.plant`` None otherwise follows the task, and the
        code): what a record of a run keeps."""
        import copy
        out = copy.deepcopy(self)
        out.world.plant = self.plant()
        return out

    @property
    def name(self) -> str:
        """The commander's policy name (one of ``POLICIES``)."""
        return self.commander.name

    @property
    def learned(self) -> bool:
        return isinstance(self.commander, PolicyConfig)

    # ------------------------------------------------------------------ YAML
    def to_yaml(self) -> str:
        from pydrake.common.yaml import yaml_dump_typed
        return yaml_dump_typed(self)

    @classmethod
    def from_yaml(cls, text: str, source: str = "scenario") -> "Scenario":
        from rwam_drake.io import load_typed_yaml
        if not text.strip():
            raise ValueError(f"{source}: the scenario is empty (expected YAML fields such as 'task: plate_stack')")
        _refuse_old_format(text, source)
        scenario = load_typed_yaml(cls, text, source)
        plant = _written_plant(text)
        if plant is not None and scenario.world.plant is not None:
            # the fields the file leaves out take the task's plant, not Drake's defaults
            import yaml
            try:
                task_plant = plant_config(scenario.task)
            except ValueError as e:
                raise ValueError(f"{source}: scenario field 'task': {e}") from None
            scenario.world.plant = load_typed_yaml(MultibodyPlantConfig, yaml.safe_dump(plant), source, task_plant)
        return scenario

    def save(self, path) -> Path:
        from rwam_drake.io import atomic_write_text
        return atomic_write_text(path, self.to_yaml())

    @classmethod
    def load(cls, path) -> "Scenario":
        p = Path(path)
        if not p.is_file():
            raise FileNotFoundError(f"scenario file missing: {p}")
        return cls.from_yaml(p.read_text(), str(p))
