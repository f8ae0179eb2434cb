"""The task framework: a task is one module with a scene, a seeded randomization, an instruction,
a time limit, a success predicate, and a scripted expert.

Every episode ends with one of ``END_REASONS``."""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np

END_REASONS = ("success", "timeout", "robot_fell", "object_lost", "sim_error")

TABLE_TOP_Z = 0.73      # table surface height [m]; the G1 (1.3 m tall) stands with its pelvis at ~0.75 m
TABLE_X = (0.25, 0.70)  # front and back edges in the robot's frame [m] (clear of the hanging hands)
TABLE_Y = (-0.45, 0.45)
PELVIS_MIN_Z = 0.55     # below this the robot has fallen
TORSO_MAX_TILT_RAD = np.deg2rad(35.0)


@dataclass
class RobotSummary:
    """What the episode monitor needs to know about the robot."""
    pelvis_xyz: np.ndarray
    torso_tilt_rad: float


@dataclass
class Verdict:
    done: bool
    reason: str | None = None
    success: bool = False
    detail: dict = field(default_factory=dict)


def robot_fell(robot: RobotSummary) -> bool:
    return bool(robot.pelvis_xyz[2] < PELVIS_MIN_Z or robot.torso_tilt_rad > TORSO_MAX_TILT_RAD)


def off_table(xyz: np.ndarray, margin: float = 0.02) -> bool:
    """An object is lost when it is below the table surface or outside its footprint."""
    x, y, z = xyz
    return bool(z < TABLE_TOP_Z - 0.05 or not (TABLE_X[0] - margin <= x <= TABLE_X[1] + margin)
                or not (TABLE_Y[0] - margin <= y <= TABLE_Y[1] + margin))


# Welded supports (stands, cushions) are meshed coarsely: in hydroelastic contact each face of the rigid
# mesh under an object becomes contact-surface faces, one SAP constraint each, and a flat top needs few.
# With 0.1 m a small cylinder is a triangular prism inscribed in it.
SUPPORT_RESOLUTION_M = 0.1


def contact_properties(modulus_pa: float | None = None, mu: float = 1.0, dissipation: float | None = 2.0,
                       hydroelastic: bool = True, resolution_m: float = 0.02):
    """Proximity properties: friction + Hunt-Crossley dissipation, and hydroelastic as compliant
    (``modulus_pa`` given), rigid (default) or none (``hydroelastic=False``: point contact)."""
    from pydrake.geometry import AddCompliantHydroelasticProperties, AddContactMaterial, \
        AddRigidHydroelasticProperties, ProximityProperties
    from pydrake.multibody.plant import CoulombFriction
    p = ProximityProperties()
    if dissipation is None:  # Drake's default dissipation
        AddContactMaterial(friction=CoulombFriction(mu, mu), properties=p)
    else:
        AddContactMaterial(dissipation=dissipation, friction=CoulombFriction(mu, mu), properties=p)
    if modulus_pa is not None:
        AddCompliantHydroelasticProperties(resolution_m, modulus_pa, p)
    elif hydroelastic:
        AddRigidHydroelasticProperties(resolution_m, p)
    return p


def add_ground_and_table(plant) -> None:
    """The floor and the table every task shares (welded; the table top is rigid hydroelastic)."""
    from pydrake.geometry import Box
    from pydrake.math import RigidTransform
    world = plant.world_body()
    X_ground = RigidTransform([0, 0, -0.05])
    plant.RegisterCollisionGeometry(world, X_ground, Box(4, 4, 0.1), "ground", contact_properties(dissipation=None, hydroelastic=False))
    plant.RegisterVisualGeometry(world, X_ground, Box(4, 4, 0.1), "ground", [0.55, 0.55, 0.5, 1])
    size = (TABLE_X[1] - TABLE_X[0], TABLE_Y[1] - TABLE_Y[0], 0.04)
    X_table = RigidTransform([np.mean(TABLE_X), np.mean(TABLE_Y), TABLE_TOP_Z - 0.02])
    plant.RegisterCollisionGeometry(world, X_table, Box(*size), "table_top", contact_properties(mu=0.8, dissipation=1.0))
    plant.RegisterVisualGeometry(world, X_table, Box(*size), "table_top", [0.6, 0.42, 0.25, 1])


def pose_yaw(xyz, yaw: float = 0.0) -> np.ndarray:
    """4x4 pose at ``xyz`` turned by ``yaw`` about world z."""
    c, s = np.cos(yaw), np.sin(yaw)
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    T[:3, 3] = xyz
    return T


# A layout may spread the objects wider than the evaluation layouts (``expert_eval --layout-scale``, a
# diagnostic of the experts; wider training layouts did not help, docs/history.md); beyond 3x objects
# leave the reach.
MAX_LAYOUT_SCALE = 3.0


class Task(ABC):
    """One manipulation task. Subclasses set ``name``, ``instruction`` (or ``instructions``, one
    wording of which the seeded layout picks as ``layout["instruction"]``), ``time_limit_s``."""

    name: str
    instruction: str
    instructions: tuple[str, ...] = ()
    time_limit_s: float
    # success must hold this long (at the 10 Hz monitor) before an episode ends early as a success
    settle_s: float = 1.0
    # The scene's plant (``scenario.plant_config``): SAP at this step and near-rigid threshold. 10 ms, at 0.1
    # rather than Drake's 1.0: at 10 ms the default regularizes the palms' contacts so softly that a squeezed
    # plate held off its centre turned in the grip (docs/results/physics_step_probe).
    plant_time_step_s: float = 0.01
    sap_near_rigid_threshold: float = 0.1

    def __init__(self, seed: int, layout_scale: float = 1.0):
        if isinstance(layout_scale, bool) or not isinstance(layout_scale, (int, float)) \
                or not 0.0 < layout_scale <= MAX_LAYOUT_SCALE:
            raise ValueError(f"layout_scale must lie in (0, {MAX_LAYOUT_SCALE}], got {layout_scale!r}")
        self.seed = int(seed)
        self.layout_scale = float(layout_scale)
        self.rng = np.random.default_rng(self.seed)
        self.layout = self.sample_layout(self.rng)
        if self.instructions:
            self.instruction = self.instructions[self.layout["instruction"]]

    @abstractmethod
    def sample_layout(self, rng: np.random.Generator) -> dict:
        """Seeded randomization of the scene (object poses, sizes): plain numbers only. Position
        jitter is drawn with ``self.jitter`` so that ``layout_scale`` widens it."""

    def jitter(self, rng: np.random.Generator, half_width_m: float, size=None):
        """A uniform position offset in +-``half_width_m`` x ``layout_scale``. The draw is the same
        for every scale (only its product changes), so scale 1 gives today's layouts bit for bit and
        a wider scale moves each seed's objects further along the same directions."""
        return rng.uniform(-half_width_m, half_width_m, size) * self.layout_scale

    @abstractmethod
    def add_to_plant(self, plant) -> None:
        """Add the table and objects to the plant (before Finalize)."""

    def set_initial_state(self, plant, plant_context) -> None:
        """Place the free objects at their sampled initial poses."""
        from pydrake.math import RigidTransform
        for name, T in self.initial_object_poses().items():
            plant.SetFreeBodyPose(plant_context, plant.GetBodyByName(name), RigidTransform(T))

    @abstractmethod
    def initial_object_poses(self) -> dict[str, np.ndarray]:
        """4x4 world poses the free objects start at (from the seeded layout)."""

    @abstractmethod
    def object_poses(self, plant, plant_context) -> dict[str, np.ndarray]:
        """4x4 world poses of the task's free objects, by name."""

    @abstractmethod
    def is_success(self, poses: dict[str, np.ndarray]) -> bool:
        """The success predicate on object poses."""

    @abstractmethod
    def make_expert_plan(self, poses: dict[str, np.ndarray]):
        """The scripted expert's plan (see rwam_drake.systems.expert) from the initial poses."""

    def progress(self, poses: dict[str, np.ndarray]) -> dict:
        """How far a rollout got, from the object poses (JSON-ready): what a failure table reports beside
        the end reason. Tasks override it; the default knows nothing."""
        return {}

    def lost_objects(self, poses: dict[str, np.ndarray]) -> list[str]:
        return [n for n, T in poses.items() if off_table(T[:3, 3])]

    def judge(self, t: float, robot: RobotSummary, poses: dict[str, np.ndarray], success_since: float | None) -> Verdict:
        """The episode's state at time t. ``success_since``: when success began to hold, or None."""
        if robot_fell(robot):
            return Verdict(True, "robot_fell")
        lost = self.lost_objects(poses)
        if lost:
            return Verdict(True, "object_lost", detail={"lost": lost})
        ok = self.is_success(poses)
        if ok and success_since is not None and t - success_since >= self.settle_s:
            return Verdict(True, "success", True)
        if t >= self.time_limit_s - 1e-9:
            return Verdict(True, "success" if ok else "timeout", ok)
        return Verdict(False, success=ok)
