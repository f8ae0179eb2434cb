"""doll_place: a plush dog and an open box on the table; put the doll in the box.

Scene. A table in front of the standing G1; a plush dog (one free body: a body ellipsoid and a head
ellipsoid welded to it, compliant hydroelastic with a low modulus, light) lying on a low welded cushion stand (so the palms reach its sides) beside an
open box (one free body: a floor and four walls, compliant hydroelastic so it rests flat on the table;
the walls are low so the hands pass over them). Contact grasp: the two palms, level with the doll's
centre, squeeze its body across its width (palms facing each other, fingers straight, thumbs swung up
and curled back: ``grip_hands``; the thumb roots take most of the squeeze), carry it over the box wall,
lower it until the hands are just above the walls and open: the doll drops ~5 cm onto the box floor.

Randomization (seeded): which side the doll is on (left/right of the box), the doll's x, y within
+-1 cm and yaw within +-15 deg, its mass in [0.08, 0.14] kg, the box's x, y within +-1 cm and yaw
within +-5 deg, the instruction wording.
Success: the doll rests inside the box: its centre, in the box frame, lies inside the inner footprint
shrunk by 2 cm and below the top of the walls, above the floor (a doll draped over a wall fails).
"""
from __future__ import annotations

import numpy as np

from rwam_drake.tasks.base import SUPPORT_RESOLUTION_M, TABLE_TOP_Z, Task, add_ground_and_table, contact_properties, pose_yaw as _pose

DOLL_BODY_AXES = (0.060, 0.040, 0.032)   # semi-axes of the body ellipsoid (x along the dog) [m]
DOLL_HEAD_AXES = (0.030, 0.030, 0.028)
DOLL_HEAD_OFFSET = (0.065, 0.0, 0.030)   # head centre in the doll frame
DOLL_MASS_RANGE = (0.08, 0.14)           # kg
DOLL_MODULUS = 3e5                       # Pa: plush
# Tet size of the compliant doll and box meshes. At 1 cm the box floor on the table and a squeeze gave
# ~480 contact polygons, each a SAP constraint: the episode ran at 0.47x real time; at 4 cm, 0.78x
# (issue 34, docs/results/physics_res4cm).
COMPLIANT_RESOLUTION_M = 0.04

BOX_INNER = (0.17, 0.21)                 # inner x, y size [m]
BOX_WALL_H = 0.06                        # wall height above the table [m]
BOX_WALL_T = 0.012
CUSHION_H, CUSHION_R = 0.05, 0.03      # the doll sits on a welded cushion stand (palms reach its sides)
BOX_FLOOR_T = 0.01
BOX_MASS = 2.5                           # a sturdy wooden box: heavy enough that the hands cannot lift or flip it
# Palm centres level with the doll's centre: higher (as for a plate) the folded thumbs pressed on its
# back and the palms missed its flanks, and it slipped out during the carry.
GRASP_ABOVE_M = 0.0
GRASP_SQUEEZE_M = 0.02                   # palms close this far inside the doll's half-width
INSTRUCTIONS = ("put the doll in the box", "place the toy dog inside the box", "put the plush dog into the box")


def doll_in_box(doll: np.ndarray, box: np.ndarray, margin: float = 0.02) -> bool:
    """True when the doll's centre lies inside the box's inner volume (footprint shrunk by ``margin``,
    between the floor top and the wall top), in the box's own frame."""
    p = box[:3, :3].T @ (doll[:3, 3] - box[:3, 3])   # box frame: origin at the floor's bottom centre
    hx, hy = BOX_INNER[0] / 2 - margin, BOX_INNER[1] / 2 - margin
    return bool(abs(p[0]) <= hx and abs(p[1]) <= hy and BOX_FLOOR_T <= p[2] <= BOX_WALL_H - 0.005
                and box[2, 2] > np.cos(np.deg2rad(20)))


class DollPlace(Task):
    name = "doll_place"
    time_limit_s = 25.0
    instructions = INSTRUCTIONS

    def sample_layout(self, rng):
        side = 1.0 if rng.uniform() < 0.5 else -1.0   # +1: doll on the left (y > 0), box on the right
        doll = (0.30 + self.jitter(rng, 0.01), side * 0.14 + self.jitter(rng, 0.01))
        box = (0.33 + self.jitter(rng, 0.01), -side * 0.11 + self.jitter(rng, 0.01))
        return {"doll_xy": doll, "doll_yaw": float(rng.uniform(-0.26, 0.26)),
                "doll_mass": float(rng.uniform(*DOLL_MASS_RANGE)),
                "box_xy": box, "box_yaw": float(rng.uniform(-0.09, 0.09)),
                "instruction": int(rng.integers(len(INSTRUCTIONS)))}

    # ------------------------------------------------------------------ scene
    def add_to_plant(self, plant) -> None:
        from pydrake.geometry import Box, Cylinder, Ellipsoid
        from pydrake.math import RigidTransform
        from pydrake.multibody.tree import SpatialInertia, UnitInertia

        def props(modulus=None, mu=1.0, dissipation=2.0):
            return contact_properties(modulus, mu, dissipation, resolution_m=0.02 if modulus is None else COMPLIANT_RESOLUTION_M)

        add_ground_and_table(plant)
        world = plant.world_body()

        X_c = RigidTransform([*self.layout["doll_xy"], TABLE_TOP_Z + CUSHION_H / 2])
        plant.RegisterCollisionGeometry(world, X_c, Cylinder(CUSHION_R, CUSHION_H), "doll_cushion",
                                       contact_properties(mu=1.0, resolution_m=SUPPORT_RESOLUTION_M))
        plant.RegisterVisualGeometry(world, X_c, Cylinder(CUSHION_R, CUSHION_H), "doll_cushion", [0.6, 0.2, 0.3, 1])

        objects = plant.AddModelInstance("doll_place_objects")
        # the doll: inertia of the body ellipsoid, scaled to the sampled mass
        m = self.layout["doll_mass"]
        doll = plant.AddRigidBody("doll", objects, SpatialInertia(m, np.zeros(3), UnitInertia.SolidEllipsoid(*DOLL_BODY_AXES)))
        brown = [0.72, 0.52, 0.32, 1]
        plant.RegisterCollisionGeometry(doll, RigidTransform(), Ellipsoid(*DOLL_BODY_AXES), "doll_body", props(DOLL_MODULUS))
        plant.RegisterVisualGeometry(doll, RigidTransform(), Ellipsoid(*DOLL_BODY_AXES), "doll_body", brown)
        X_head = RigidTransform(list(DOLL_HEAD_OFFSET))
        plant.RegisterCollisionGeometry(doll, X_head, Ellipsoid(*DOLL_HEAD_AXES), "doll_head", props(DOLL_MODULUS))
        plant.RegisterVisualGeometry(doll, X_head, Ellipsoid(*DOLL_HEAD_AXES), "doll_head", brown)
        for k, y in enumerate((0.022, -0.022)):  # ears (visual only)
            plant.RegisterVisualGeometry(doll, RigidTransform([0.06, y, 0.055]), Ellipsoid(0.012, 0.008, 0.018),
                                         f"doll_ear{k}", [0.45, 0.3, 0.2, 1])

        # the box: frame at the floor's bottom centre
        ix, iy = BOX_INNER
        ox, oy = ix + 2 * BOX_WALL_T, iy + 2 * BOX_WALL_T
        box = plant.AddRigidBody("box", objects, SpatialInertia.SolidBoxWithMass(
            BOX_MASS, ox, oy, BOX_WALL_H).Shift([0.0, 0.0, -0.02]))  # about the frame origin, com 2 cm up
        wall_h = BOX_WALL_H - BOX_FLOOR_T
        parts = {"floor": ((ox, oy, BOX_FLOOR_T), (0, 0, BOX_FLOOR_T / 2)),
                 "wall_front": ((BOX_WALL_T, oy, wall_h), ((ix + BOX_WALL_T) / 2, 0, BOX_FLOOR_T + wall_h / 2)),
                 "wall_back": ((BOX_WALL_T, oy, wall_h), (-(ix + BOX_WALL_T) / 2, 0, BOX_FLOOR_T + wall_h / 2)),
                 "wall_left": ((ix, BOX_WALL_T, wall_h), (0, (iy + BOX_WALL_T) / 2, BOX_FLOOR_T + wall_h / 2)),
                 "wall_right": ((ix, BOX_WALL_T, wall_h), (0, -(iy + BOX_WALL_T) / 2, BOX_FLOOR_T + wall_h / 2))}
        for part, (dims, xyz) in parts.items():
            plant.RegisterCollisionGeometry(box, RigidTransform(list(xyz)), Box(*dims), f"box_{part}", props(1e6, mu=0.9))
            plant.RegisterVisualGeometry(box, RigidTransform(list(xyz)), Box(*dims), f"box_{part}", [0.85, 0.75, 0.5, 1])

    def initial_object_poses(self) -> dict[str, np.ndarray]:
        dx, dy = self.layout["doll_xy"]
        bx, by = self.layout["box_xy"]
        return {"doll": _pose([dx, dy, TABLE_TOP_Z + CUSHION_H + DOLL_BODY_AXES[2] + 0.001], self.layout["doll_yaw"]),
                "box": _pose([bx, by, TABLE_TOP_Z + 0.0005], self.layout["box_yaw"])}

    def object_poses(self, plant, plant_context) -> dict[str, np.ndarray]:
        return {n: plant.EvalBodyPoseInWorld(plant_context, plant.GetBodyByName(n)).GetAsMatrix4() for n in ("doll", "box")}

    def is_success(self, poses) -> bool:
        return doll_in_box(poses["doll"], poses["box"])

    def progress(self, poses) -> dict:
        """``doll_in_box``, and the doll's distance to the box centre in the table plane [m]."""
        gap = float(np.linalg.norm(poses["doll"][:2, 3] - poses["box"][:2, 3]))
        return {"doll_in_box": bool(self.is_success(poses)), "doll_to_box_m": round(gap, 3)}

    # ------------------------------------------------------------------ expert
    def make_expert_plan(self, poses):
        from rwam_drake.planner import Waypoint, grip_hands
        from rwam_drake.planner import squeeze_palms as _sq

        hw = DOLL_BODY_AXES[1]
        d = poses["doll"][:3, 3]
        b = poses["box"]
        hands = grip_hands()
        W = lambda duration, palms, **kw: Waypoint(duration, palms, hands=hands, **kw)  # noqa: E731
        squeeze_palms = lambda c, w: _sq(c, w, above_m=GRASP_ABOVE_M)  # noqa: E731
        lifted = _sq([0.02, 0.0, TABLE_TOP_Z + 0.12], hw + 0.10)
        ready = _sq([0.22, 0.0, TABLE_TOP_Z + 0.20], hw + 0.08)
        open_w, grip_w = hw + 0.025, hw - GRASP_SQUEEZE_M
        carry_z = TABLE_TOP_Z + BOX_WALL_H + DOLL_BODY_AXES[2] + 0.04
        target = b[:3, 3] + b[:3, :3] @ [0.02, 0.0, 0.0]  # a little forward: the wrists clear the back wall
        # Released with the palms (and the straight fingers, which reach past the front wall) just above
        # the walls: the doll drops ~5 cm onto the floor, and the fingers and wrists stay clear of the
        # front and back walls.
        place_z = b[2, 3] + BOX_WALL_H + 0.03
        tx, ty = target[0], target[1]
        return [
            Waypoint(1.0, None), W(2.0, lifted, joint_space=True), W(1.5, ready),
            W(2.0, squeeze_palms(d + [0, 0, 0.07], open_w)),          # above the doll, hands open
            W(1.5, squeeze_palms(d, open_w), contact=True),  # down beside it
            W(1.0, squeeze_palms(d, grip_w), contact=True),  # squeeze
            W(0.5, squeeze_palms(d, grip_w), contact=True),
            W(1.2, squeeze_palms([d[0], d[1], carry_z], grip_w), contact=True),  # lift
            W(2.0, squeeze_palms([tx, ty, carry_z], grip_w), contact=True),  # carry over the box
            W(1.2, squeeze_palms([tx, ty, place_z], grip_w), contact=True),  # lower onto the floor
            W(0.8, squeeze_palms([tx, ty, place_z], open_w), contact=True),  # release
            W(1.0, squeeze_palms([tx, ty, carry_z + 0.05], open_w)),  # withdraw up
            W(1.5, ready), W(1.5, lifted), Waypoint(2.0, None, joint_space=True),
        ]
