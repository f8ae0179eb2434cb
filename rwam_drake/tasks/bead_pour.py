"""bead_pour: a bottle holding beads and a glass on the table; pour the beads into the glass.

Scene. A table in front of the standing G1; a square bottle (one free body: a floor and four walls
around a hollow, open at the top, compliant hydroelastic so a two-palm squeeze gives contact patches)
standing on a welded stand (so its sides are at the palms' height), holding ``N_BEADS`` beads (each a
free sphere, point contact), and a square glass (one free body, open top) further forward. Contact
grasp: the two palms squeeze the bottle's side walls with the palms pitched back (fingers up) by
``GRASP_PITCH``; the bottle is carried behind the glass and the palms pitch forward about the squeeze
axis by ``POUR_TILT`` in total, so the bottle's mouth points down over the glass and the beads roll
out; the bottle is tilted back upright, returned to its stand and released.

Randomization (seeded): which side the bottle is on, the bottle's and the glass's x, y within +-1 cm,
the beads' mass in [1.5, 2.5] g (one value per episode) and a small jitter of their starting
positions inside the bottle, the instruction wording.
Success: at least 80% of the beads inside the glass (centre inside the inner volume, glass frame).
``object_lost``: only the bottle or the glass leaving the table (spilled beads count against success).
"""
from __future__ import annotations

import numpy as np

from rwam_drake.tasks.base import TABLE_TOP_Z, Task, add_ground_and_table, contact_properties, off_table

N_BEADS = 20
BEAD_RADIUS = 0.0055
BEAD_MASS_RANGE = (0.0015, 0.0025)
BOTTLE_OUTER = 0.066      # square cross-section, outer side [m]
BOTTLE_WALL_T = 0.008
BOTTLE_FLOOR_T = 0.01
BOTTLE_H = 0.15
BOTTLE_MASS = 0.10
GRASP_H = 0.11            # the grip point (between the hands) this high above the bottle's bottom
STAND_H = 0.05
STAND_R = 0.025
GLASS_INNER = 0.10        # square, inner side
GLASS_WALL_T = 0.008
GLASS_FLOOR_T = 0.01
GLASS_H = 0.045
GLASS_MASS = 0.25
SUCCESS_FRACTION = 0.8
GRASP_PITCH = np.deg2rad(-30.0)   # palms pitched back (fingers up) while holding the bottle upright
POUR_TILT = np.deg2rad(110.0)     # bottle tilt at the pour (past horizontal: the beads roll out)
GRIP_X = 0.09                     # the grip point lies this far along the palm link's x axis (on the straight
GRIP_Z = -0.02                    # fingers' root, clear of the folded-away thumb) and this far along its z axis
INSTRUCTIONS = ("pour the beads into the glass", "pour the beads from the bottle into the glass",
                "empty the bottle of beads into the glass")
BEADS = tuple(f"bead_{k:02d}" for k in range(N_BEADS))


def _pose(xyz, yaw=0.0) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    T[:3, 3] = xyz
    return T


def _Ry(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def beads_in_glass(poses: dict[str, np.ndarray]) -> int:
    """How many beads' centres lie inside the glass's inner volume (glass frame, origin at the floor's
    bottom centre)."""
    G = poses["glass"]
    half = GLASS_INNER / 2
    n = 0
    for name in BEADS:
        p = G[:3, :3].T @ (poses[name][:3, 3] - G[:3, 3])
        n += bool(abs(p[0]) <= half and abs(p[1]) <= half and GLASS_FLOOR_T <= p[2] <= GLASS_H)
    return n


def grip_hands() -> np.ndarray:
    """14 hand targets: index and middle fingers straight (pushed against their joint limits by a
    squeeze, so they act rigid), thumb swung to the upper half of the palm and curled back, so the
    palm's front and the finger roots form a flat, thumb-free gripping face."""
    left = np.array([-1.047, 1.047, 1.745, 0.0, 0.0, 0.0, 0.0])
    right = np.array([-1.047, -1.047, -1.745, 0.0, 0.0, 0.0, 0.0])
    return np.r_[left, right]


def pitched_squeeze_palms(center, half_width: float, pitch: float, grip_x: float = GRIP_X,
                          grip_z: float = GRIP_Z) -> dict[str, np.ndarray]:
    """Palm-link poses for a two-hand squeeze across world y (palms facing each other, the G1's natural
    wrist orientation as in ``expert.squeeze_palms``) with the grip point ``center`` at (grip_x, *,
    grip_z) in each palm frame, the whole grip rotated by ``pitch`` about the squeeze axis through
    ``center``: positive pitch tips the fingers down (and what is held tilts forward)."""
    from rwam_drake.systems.expert import PALM_HALF_THICKNESS, R_SQUEEZE
    from rwam_drake.systems.whole_body import PALMS
    c, R = np.asarray(center, float), _Ry(pitch)
    out = {}
    for frame, side in zip(PALMS, (+1.0, -1.0)):
        T = np.eye(4)
        T[:3, :3] = R @ R_SQUEEZE
        T[:3, 3] = c + R @ (R_SQUEEZE @ [-grip_x, 0.0, -grip_z]) \
            + [0.0, side * (half_width + PALM_HALF_THICKNESS), 0.0]
        out[frame] = T
    return out


class BeadPour(Task):
    name = "bead_pour"
    time_limit_s = 32.0

    def __init__(self, seed: int):
        super().__init__(seed)
        self.instruction = INSTRUCTIONS[self.layout["instruction"]]

    def sample_layout(self, rng):
        side = 1.0 if rng.uniform() < 0.5 else -1.0   # +1: bottle on the left (y > 0)
        bottle = (0.28 + rng.uniform(-0.01, 0.01), side * 0.12 + rng.uniform(-0.01, 0.01))
        glass = (0.41 + rng.uniform(-0.01, 0.01), -side * 0.02 + rng.uniform(-0.01, 0.01))
        jitter = rng.uniform(-0.0004, 0.0004, size=(N_BEADS, 2))  # beads start 1 mm apart: never overlapping
        return {"bottle_xy": bottle, "glass_xy": glass, "bead_mass": float(rng.uniform(*BEAD_MASS_RANGE)),
                "bead_jitter": jitter.tolist(), "instruction": int(rng.integers(len(INSTRUCTIONS)))}

    # ------------------------------------------------------------------ scene
    def add_to_plant(self, plant) -> None:
        from pydrake.geometry import AddContactMaterial, Box, Cylinder, ProximityProperties, Sphere
        from pydrake.math import RigidTransform
        from pydrake.multibody.plant import CoulombFriction
        from pydrake.multibody.tree import SpatialInertia

        def props(modulus=None, mu=1.0, dissipation=2.0, rigid=True):
            return contact_properties(modulus, mu, dissipation, hydroelastic=rigid or modulus is not None)

        add_ground_and_table(plant)
        world = plant.world_body()
        bx, by = self.layout["bottle_xy"]
        X_stand = RigidTransform([bx, by, TABLE_TOP_Z + STAND_H / 2])
        plant.RegisterCollisionGeometry(world, X_stand, Cylinder(STAND_R, STAND_H), "bottle_stand", props())
        plant.RegisterVisualGeometry(world, X_stand, Cylinder(STAND_R, STAND_H), "bottle_stand", [0.2, 0.2, 0.25, 1])

        objects = plant.AddModelInstance("bead_pour_objects")

        def open_box(name, mass, inner, wall_t, floor_t, height, modulus, color):
            """A square open-top container: frame at the floor's bottom centre."""
            outer = inner + 2 * wall_t
            body = plant.AddRigidBody(name, objects, SpatialInertia.SolidBoxWithMass(
                mass, outer, outer, height).Shift([0.0, 0.0, -height / 2]))
            wall_h = height - floor_t
            zc = floor_t + wall_h / 2
            off = (inner + wall_t) / 2
            parts = {"floor": ((outer, outer, floor_t), (0, 0, floor_t / 2)),
                     "wall_front": ((wall_t, outer, wall_h), (off, 0, zc)),
                     "wall_back": ((wall_t, outer, wall_h), (-off, 0, zc)),
                     "wall_left": ((inner, wall_t, wall_h), (0, off, zc)),
                     "wall_right": ((inner, wall_t, wall_h), (0, -off, zc))}
            for part, (dims, xyz) in parts.items():
                plant.RegisterCollisionGeometry(body, RigidTransform(list(xyz)), Box(*dims), f"{name}_{part}",
                                                props(modulus, mu=1.0))
                plant.RegisterVisualGeometry(body, RigidTransform(list(xyz)), Box(*dims), f"{name}_{part}", color)
            return body

        open_box("bottle", BOTTLE_MASS, BOTTLE_OUTER - 2 * BOTTLE_WALL_T, BOTTLE_WALL_T, BOTTLE_FLOOR_T, BOTTLE_H,
                 1e6, [0.3, 0.6, 0.35, 0.9])
        open_box("glass", GLASS_MASS, GLASS_INNER, GLASS_WALL_T, GLASS_FLOOR_T, GLASS_H, 1e6, [0.75, 0.85, 0.95, 0.8])
        m = self.layout["bead_mass"]
        bead_props = ProximityProperties()   # point contact: no hydroelastic properties
        AddContactMaterial(dissipation=5.0, point_stiffness=400.0, friction=CoulombFriction(0.6, 0.6),
                           properties=bead_props)
        for k, name in enumerate(BEADS):
            bead = plant.AddRigidBody(name, objects, SpatialInertia.SolidSphereWithMass(m, BEAD_RADIUS))
            plant.RegisterCollisionGeometry(bead, RigidTransform(), Sphere(BEAD_RADIUS), name, bead_props)
            plant.RegisterVisualGeometry(bead, RigidTransform(), Sphere(BEAD_RADIUS), name,
                                         [0.9, 0.2 + 0.6 * (k % 2), 0.2, 1])

    def _bead_start(self) -> list[np.ndarray]:
        """Bead centres in the bottle frame: 4x4 layers, 1 mm apart, jittered."""
        pitch = 2 * BEAD_RADIUS + 0.001
        out = []
        for k in range(N_BEADS):
            layer, cell = divmod(k, 16)
            i, j = divmod(cell, 4)
            jx, jy = self.layout["bead_jitter"][k]
            out.append(np.array([(i - 1.5) * pitch + jx, (j - 1.5) * pitch + jy,
                                 BOTTLE_FLOOR_T + BEAD_RADIUS + 0.001 + layer * (pitch + 0.001)]))
        return out

    def initial_object_poses(self) -> dict[str, np.ndarray]:
        bx, by = self.layout["bottle_xy"]
        gx, gy = self.layout["glass_xy"]
        bottle = _pose([bx, by, TABLE_TOP_Z + STAND_H + 0.0005])
        out = {"bottle": bottle, "glass": _pose([gx, gy, TABLE_TOP_Z + 0.0005])}
        for name, p in zip(BEADS, self._bead_start()):
            out[name] = _pose(bottle[:3, 3] + p)
        return out

    def object_poses(self, plant, plant_context) -> dict[str, np.ndarray]:
        return {n: plant.EvalBodyPoseInWorld(plant_context, plant.GetBodyByName(n)).GetAsMatrix4()
                for n in ("bottle", "glass") + BEADS}

    def is_success(self, poses) -> bool:
        return beads_in_glass(poses) >= int(np.ceil(SUCCESS_FRACTION * N_BEADS))

    def lost_objects(self, poses) -> list[str]:
        """Spilled beads are a failure of the pour, not a lost object: only the bottle or glass counts."""
        return [n for n in ("bottle", "glass") if off_table(poses[n][:3, 3])]

    # ------------------------------------------------------------------ expert
    def make_expert_plan(self, poses):
        from rwam_drake.systems.expert import Waypoint, squeeze_palms

        hw = BOTTLE_OUTER / 2
        b, g = poses["bottle"][:3, 3], poses["glass"][:3, 3]
        grasp = b + [0.0, 0.0, GRASP_H]
        hands = grip_hands()
        W = lambda duration, palms, **kw: Waypoint(duration, palms, hands=hands, **kw)  # noqa: E731
        P = lambda c, w, a=0.0: pitched_squeeze_palms(c, w, GRASP_PITCH + a)  # noqa: E731
        lifted = squeeze_palms([0.02, 0.0, TABLE_TOP_Z + 0.12], hw + 0.10)
        ready = squeeze_palms([0.22, 0.0, TABLE_TOP_Z + 0.25], hw + 0.05)  # above the bottle's top
        open_w, grip_w = hw + 0.022, hw - 0.010
        lift = grasp + [0.0, 0.0, 0.05]
        # pour from behind the glass: tilted, the mouth comes over the glass's near half and the
        # fingers (pointing down) stay behind its near wall, above the rim
        pour = np.array([g[0] - 0.068, g[1], TABLE_TOP_Z + 0.14])
        behind = pour + [-0.02, 0.0, 0.0]
        return [
            Waypoint(1.0, None), W(2.0, lifted, joint_space=True), W(1.5, ready),
            W(1.5, P(grasp + [0, 0, 0.08], open_w), joint_space=True),  # above the bottle, palms pitched
            W(1.5, P(grasp, open_w)),                                   # down beside its walls
            W(1.0, P(grasp, grip_w)),                                   # squeeze
            W(0.5, P(grasp, grip_w)),
            W(1.0, P(lift, grip_w)),                                    # lift off the stand
            W(2.0, P(behind, grip_w)),                                  # carry behind the glass
            W(1.5, P(pour, grip_w, np.deg2rad(50.0))),                  # tilt: start
            W(2.0, P(pour, grip_w, POUR_TILT)),                         # tilt: mouth down over the glass
            W(2.0, P(pour, grip_w, POUR_TILT)),                         # let the beads run out
            W(2.0, P(behind, grip_w)),                                  # upright again
            W(2.0, P(lift, grip_w)),                                    # back over the stand
            W(1.0, P(grasp + [0, 0, 0.003], grip_w)),                   # set it down
            W(0.8, P(grasp, open_w)),                                   # release
            W(1.0, P(grasp + [0, 0, 0.08], open_w)),                    # withdraw up
            W(1.5, ready), W(1.5, lifted), Waypoint(2.0, None, joint_space=True),
        ]
