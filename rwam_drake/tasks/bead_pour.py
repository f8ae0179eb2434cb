"""bead_pour: a bottle holding beads and a glass on the table; pour the beads into the glass.

Scene. A table in front of the standing G1; a short, wide-mouthed bottle (a cup: one free body of
boxes, compliant hydroelastic so a two-palm squeeze gives contact patches: a square floor, a vertical
back wall, a front wall leaning out by ``BOTTLE_LIP`` as a pouring lip, and two side walls that close
the lip's sides) standing on a welded stand wider than its floor (so its side walls are at the
palms' height, and it can be set back down on it), holding
``N_BEADS`` beads (each a free sphere, point contact), and a wide square glass (one free body, open
top, ``GLASS_INNER`` inside, ``GLASS_H`` tall) further forward, on the other side of the middle.

Contact grasp: the two palms, level (fingers forward), squeeze the bottle's side walls with the lower,
thumb-free strip of the palm (``GRIP_X``, ``GRIP_Z`` in the palm frame) 1 cm below the rim, so the
Dex3 thumbs (folded up, they stand out of the palm face) pass over the rim instead of pressing on the
wall. The bottle is lifted, carried upright to ``POUR_BACK`` behind the glass's centre and ``POUR_Z``
above the table, and the palms pitch forward about the squeeze axis by
``POUR_TILT`` (80 deg): past 55 deg the lip slopes down to its edge and the beads roll out over it and
drop into the glass (the fingers, now pointing down, dip into the wide glass between its walls,
above its floor). Nothing holds the beads or the bottle but contact forces. The bottle is then
tilted back upright, returned to its stand and released (an episode usually ends as a success before
that: success ends it once it has held for ``settle_s``).

Randomization (seeded): which side the bottle is on, the bottle's and the glass's x, y within +-1 cm,
the beads' mass in [1.5, 2.5] g (one value per episode) and a small jitter of their starting
positions inside the bottle, the instruction wording.
Success: at least 80% of the beads inside the glass (centre inside the inner volume, glass frame).
``object_lost``: only the bottle or the glass leaving the table (spilled beads count against success).
"""
from __future__ import annotations

import numpy as np

from rwam_drake.tasks.base import (SUPPORT_RESOLUTION_M, TABLE_TOP_Z, Task, add_ground_and_table, contact_properties,
                                   off_table, pose_yaw as _pose)

N_BEADS = 20
BEAD_RADIUS = 0.0055
BEAD_MASS_RANGE = (0.0015, 0.0025)
BOTTLE_OUTER = 0.066      # square floor, outer side [m]
BOTTLE_WALL_T = 0.008
BOTTLE_FLOOR_T = 0.01
BOTTLE_H = 0.065          # short and wide-mouthed: the rim lies below the Dex3 thumbs in the grip
BOTTLE_LIP = np.deg2rad(35.0)  # the front wall leans out this far from vertical: a pouring lip
BOTTLE_MASS = 0.05
BOTTLE_MODULUS = 3e5     # compliant hydroelastic [Pa]: the squeezing palms sink in to a patch
BOTTLE_MU = 1.5           # a grippy (rubbery) surface
GRASP_H = BOTTLE_H - 0.010  # the grip point this high above the bottle's bottom (1 cm below the rim)
GRASP_DX = 0.01           # and this far forward of the floor's centre (over the lip-shifted centre of mass)
STAND_H = 0.05
STAND_R = 0.04            # wider than the bottle's floor: it is set back down on it
GLASS_INNER = 0.15        # square, inner side: wide enough that the fingers dip in clear of its walls
GLASS_WALL_T = 0.008
GLASS_FLOOR_T = 0.01
GLASS_H = 0.07
GLASS_MASS = 0.25
SUCCESS_FRACTION = 0.8
GRASP_PITCH = 0.0                 # palms level (fingers forward) while holding the bottle upright
POUR_TILT = np.deg2rad(80.0)      # bottle tilt at the pour: the lip then slopes 25 deg down to its edge
GRIP_X = 0.0435                   # the grip point lies this far along the palm link's x axis (mid palm) and
GRIP_Z = -0.030                   # this far along its z axis: the middle of the palm's thumb-free lower strip
POUR_BACK = 0.06                  # the grip point this far behind the glass's centre while pouring
POUR_X_MIN = 0.305                # but no nearer the body than this: nearer, the arms reach only 73-75 deg
                                  # of the 80 commanded (too little to empty the cup), here 78-79
POUR_Z = 0.18                     # and this high above the table (the fingers, pointing down, dip into the
                                  # glass between its walls, above its floor)
INSTRUCTIONS = ("pour the beads into the glass", "pour the beads from the bottle into the glass",
                "empty the bottle of beads into the glass")
BEADS = tuple(f"bead_{k:02d}" for k in range(N_BEADS))


def bottle_parts() -> dict[str, tuple[tuple[float, float, float], tuple[float, float, float], float]]:
    """The bottle's boxes, {name: ((dx, dy, dz), centre xyz, pitch about y)} in the bottle frame (origin at
    the floor's bottom centre): a square floor, a vertical back wall, a front wall leaning out by
    ``BOTTLE_LIP`` (the pouring lip, its inner face starting at the floor's inner front edge) and two side
    walls that run from the back wall to the lip's top edge (they close the lip's sides)."""
    t, outer, h = BOTTLE_WALL_T, BOTTLE_OUTER, BOTTLE_H
    inner = outer - 2 * t
    wall_h = h - BOTTLE_FLOOR_T
    a = BOTTLE_LIP
    # lip: its inner face runs from (inner/2, floor top) to (inner/2 + wall_h tan a, rim)
    mid = np.array([inner / 2 + wall_h * np.tan(a) / 2, BOTTLE_FLOOR_T + wall_h / 2]) + t / 2 * np.array([np.cos(a), -np.sin(a)])
    lip_len = wall_h / np.cos(a)
    front = inner / 2 + wall_h * np.tan(a) + t * np.cos(a)   # the lip's outer top edge
    side_len = front + outer / 2
    zc = BOTTLE_FLOOR_T + wall_h / 2
    return {"floor": ((outer, outer, BOTTLE_FLOOR_T), (0.0, 0.0, BOTTLE_FLOOR_T / 2), 0.0),
            "wall_back": ((t, inner, wall_h), (-(inner + t) / 2, 0.0, zc), 0.0),
            "lip": ((t, inner, lip_len), (mid[0], 0.0, mid[1]), a),
            "wall_left": ((side_len, t, h), (front - side_len / 2, (inner + t) / 2, h / 2), 0.0),
            "wall_right": ((side_len, t, h), (front - side_len / 2, -(inner + t) / 2, h / 2), 0.0)}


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


class BeadPour(Task):
    name = "bead_pour"
    time_limit_s = 32.0
    instructions = INSTRUCTIONS
    # 5 ms at Drake's threshold, the physics its expert was built at: at 10 ms its glass jumped off the table
    # (at 1e6 Pa), and with a softer glass the expert through the codec dropped the bottle in 2 of 5 episodes
    # while each bottle that held it made the scripted expert fail 3 of 20 (docs/results/physics_step_probe)
    plant_time_step_s = 0.005
    sap_near_rigid_threshold = 1.0

    def sample_layout(self, rng):
        side = 1.0 if rng.uniform() < 0.5 else -1.0   # +1: bottle on the left (y > 0)
        bottle = (0.28 + self.jitter(rng, 0.01), side * 0.12 + self.jitter(rng, 0.01))
        glass = (0.36 + self.jitter(rng, 0.01), -side * 0.03 + self.jitter(rng, 0.01))
        jitter = rng.uniform(-0.0004, 0.0004, size=(N_BEADS, 2))  # beads start 1 mm apart: never overlapping
        return {"bottle_xy": bottle, "glass_xy": glass, "bead_mass": float(rng.uniform(*BEAD_MASS_RANGE)),
                "bead_jitter": jitter.tolist(), "instruction": int(rng.integers(len(INSTRUCTIONS)))}

    # ------------------------------------------------------------------ scene
    def add_to_plant(self, plant) -> None:
        from pydrake.geometry import AddContactMaterial, Box, Cylinder, ProximityProperties, Sphere
        from pydrake.math import RigidTransform, RotationMatrix
        from pydrake.multibody.plant import CoulombFriction
        from pydrake.multibody.tree import SpatialInertia

        def props(modulus=None, mu=1.0, dissipation=2.0, rigid=True):
            return contact_properties(modulus, mu, dissipation, hydroelastic=rigid or modulus is not None)

        add_ground_and_table(plant)
        world = plant.world_body()
        bx, by = self.layout["bottle_xy"]
        X_stand = RigidTransform([bx, by, TABLE_TOP_Z + STAND_H / 2])
        plant.RegisterCollisionGeometry(world, X_stand, Cylinder(STAND_R, STAND_H), "bottle_stand",
                                       contact_properties(mu=1.0, dissipation=2.0, resolution_m=SUPPORT_RESOLUTION_M))
        plant.RegisterVisualGeometry(world, X_stand, Cylinder(STAND_R, STAND_H), "bottle_stand", [0.2, 0.2, 0.25, 1])

        objects = plant.AddModelInstance("bead_pour_objects")

        def add_box(body, name, dims, xyz, pitch, modulus, color, mu=1.0):
            X = RigidTransform(RotationMatrix.MakeYRotation(pitch), list(xyz))
            plant.RegisterCollisionGeometry(body, X, Box(*dims), name, props(modulus, mu=mu))
            plant.RegisterVisualGeometry(body, X, Box(*dims), name, color)

        def composite_inertia(mass, parts):
            """Uniform-density inertia of the boxes (about the body origin)."""
            vols = {k: float(np.prod(d)) for k, (d, _, _) in parts.items()}
            M = SpatialInertia.Zero()
            for k, (dims, xyz, pitch) in parts.items():
                Mk = SpatialInertia.SolidBoxWithMass(mass * vols[k] / sum(vols.values()), *dims)
                M += Mk.ReExpress(RotationMatrix.MakeYRotation(pitch)).Shift(-np.asarray(xyz, float))
            return M

        # the bottle: a short wide-mouthed cup with a pouring lip at its front
        parts = bottle_parts()
        bottle = plant.AddRigidBody("bottle", objects, composite_inertia(BOTTLE_MASS, parts))
        for part, (dims, xyz, pitch) in parts.items():
            add_box(bottle, f"bottle_{part}", dims, xyz, pitch, BOTTLE_MODULUS, [0.3, 0.6, 0.35, 0.9], BOTTLE_MU)
        # the glass: a square open-top container, frame at the floor's bottom centre
        gi, gt, gh, gf = GLASS_INNER, GLASS_WALL_T, GLASS_H, GLASS_FLOOR_T
        go, wall_h, off = gi + 2 * gt, gh - gf, (gi + gt) / 2
        zc = gf + wall_h / 2
        gparts = {"floor": ((go, go, gf), (0, 0, gf / 2), 0.0),
                  "wall_front": ((gt, go, wall_h), (off, 0, zc), 0.0),
                  "wall_back": ((gt, go, wall_h), (-off, 0, zc), 0.0),
                  "wall_left": ((gi, gt, wall_h), (0, off, zc), 0.0),
                  "wall_right": ((gi, gt, wall_h), (0, -off, zc), 0.0)}
        glass = plant.AddRigidBody("glass", objects, composite_inertia(GLASS_MASS, gparts))
        for part, (dims, xyz, pitch) in gparts.items():
            add_box(glass, f"glass_{part}", dims, xyz, pitch, 1e6, [0.75, 0.85, 0.95, 0.8])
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

    def progress(self, poses) -> dict:
        """``beads_in_glass`` (of N_BEADS) and the bottle's tilt from upright [deg] (about 90: it fell over)."""
        tilt = np.degrees(np.arccos(np.clip(poses["bottle"][2, 2], -1.0, 1.0)))
        return {"beads_in_glass": int(beads_in_glass(poses)), "bottle_tilt_deg": round(float(tilt), 1)}

    def lost_objects(self, poses) -> list[str]:
        """Spilled beads are a failure of the pour, not a lost object: only the bottle or glass counts."""
        return [n for n in ("bottle", "glass") if off_table(poses[n][:3, 3])]

    # ------------------------------------------------------------------ expert
    def make_expert_plan(self, poses):
        from rwam_drake.planner import Waypoint, grip_hands, pitched_squeeze_palms, squeeze_palms

        hw = BOTTLE_OUTER / 2
        b, g = poses["bottle"][:3, 3], poses["glass"][:3, 3]
        grasp = b + [GRASP_DX, 0.0, GRASP_H]
        hands = grip_hands()
        W = lambda duration, palms, **kw: Waypoint(duration, palms, hands=hands, **kw)  # noqa: E731
        P = lambda c, w, a=0.0: pitched_squeeze_palms(c, w, GRASP_PITCH + a, GRIP_X, GRIP_Z)  # noqa: E731
        lifted = squeeze_palms([0.02, 0.0, TABLE_TOP_Z + 0.12], hw + 0.10)
        open_w, grip_w = hw + 0.025, hw - 0.018
        # the hands come over the bottle from above and behind it, wide open
        pre = P(grasp + [-0.06, 0.0, 0.12], hw + 0.05)
        above = P(grasp + [0.0, 0.0, 0.07], open_w)
        lift = grasp + [0.0, 0.0, 0.06]
        # pour from behind the glass's centre, high enough that the fingers (pointing down when tilted)
        # stay above its rim; the beads leave over the lip into the glass's middle
        pour = np.array([max(g[0] - POUR_BACK, POUR_X_MIN), g[1], TABLE_TOP_Z + POUR_Z])
        return [
            Waypoint(1.0, None), W(2.0, lifted, joint_space=True), W(2.0, pre, joint_space=True),
            W(1.5, above),                                              # above the bottle
            W(1.5, P(grasp, open_w), contact=True),  # down beside its side walls
            W(1.0, P(grasp, grip_w), contact=True),  # squeeze
            W(0.5, P(grasp, grip_w), contact=True),
            W(1.0, P(lift, grip_w), contact=True),  # lift off the stand
            W(2.5, P(pour, grip_w), contact=True),  # carry behind the glass, upright
            W(1.5, P(pour, grip_w, np.deg2rad(50.0)), contact=True),  # tilt: the lip comes level
            W(2.5, P(pour, grip_w, POUR_TILT), contact=True),  # tilt on: the beads roll out
            W(1.5, P(pour, grip_w, POUR_TILT), contact=True),  # let the last ones run out
            W(1.2, P(pour, grip_w, np.deg2rad(40.0)), contact=True),  # upright again, through a mid tilt
            W(1.5, P(pour, grip_w), contact=True),  # (so the palms stay on the walls)
            W(3.0, P(lift, grip_w), contact=True),  # back over the stand
            W(1.5, P(grasp, grip_w), contact=True),  # set it down
            W(1.0, P(grasp, open_w), contact=True),  # release
            W(1.0, above),                                              # withdraw up
            W(1.0, pre), W(1.2, lifted, joint_space=True), Waypoint(1.8, None, joint_space=True),
        ]
