"""plate_stack: three plates on plate stands; stack them all on the middle one.

Scene. A table in front of the standing G1; three small plates (r 5.5 cm, 2.5 cm thick, 0.15 kg,
compliant hydroelastic so they rest flat on one another), each on a welded stand that lifts its rim
clear of the table, so two hands can reach its sides: the outer two on narrow stands 8 cm tall, the
middle one (the base of the stack, never lifted) on a wide stand 3 cm tall. Contact grasp: the two palms
squeeze a plate across a diameter, so the plate's centre of mass lies on the line between the contacts
and it does not droop.

Randomization (seeded): each stand's x within +-1.5 cm, the middle one's y within +-1.5 cm and the outer
ones' y offsets within +-0.8 cm; each plate's yaw.
Success: all three plates stacked: centres within 3 cm of the bottom plate in xy, consecutive
heights one plate thickness apart (0.6x-1.6x), each tilted less than 20 degrees.
"""
from __future__ import annotations

import numpy as np

from rwam_drake.tasks.base import SUPPORT_RESOLUTION_M, TABLE_TOP_Z, Task, add_ground_and_table, contact_properties

PLATE_RADIUS = 0.055
PLATE_THICKNESS = 0.025
PLATE_MASS = 0.15
# Tet size of the compliant plates: 4 cm (2 cm before) halves the contact polygons of a plate on its
# stand or on another plate, each a SAP constraint (issue 34, docs/results/physics_res4cm).
PLATE_RESOLUTION_M = 0.04
STAND_RADIUS = {"plate_left": 0.025, "plate_middle": 0.045, "plate_right": 0.025}  # the stack's base is wide
# The middle plate (the base of the stack, never lifted) sits low; the two outer plates sit high, so
# the hand that reaches between two plates passes above the middle one.
STAND_HEIGHT = {"plate_left": 0.08, "plate_middle": 0.03, "plate_right": 0.08}
PLATES = ("plate_left", "plate_middle", "plate_right")
# Palm centres this high above the plate's centre. The palm link is 88 mm tall, flat for |z| < 24 mm in
# its frame and bevelled toward its lower edge. Here most of the rim meets the flat face; higher, the rim
# sits on the bevel, a squeeze pushes the plate down and the palms ride up off the rim at the lift (at
# 36 mm, half the episodes failed with the palms 5 mm too high). At 31 mm the expert succeeds with its hands
# misplaced by up to +-10 mm in x or z (``grasp_tolerance``), which a learned policy needs. Setting down,
# the palms' bottom edges stay ~0.5 cm above the plate below.
GRASP_ABOVE_M = 0.031
# Both palms squeeze one plate, each 4 cm thick with its face at half_width from the plate's centre, so
# at the open width (r + 2 cm) a palm spans 7.5-11.5 cm from the centre. Where the second plate stands
# within ~16 cm of the middle one that span reaches over its rim twice: when the hands open to release
# the first plate on the stack (the palm then knocked the waiting plate off its stand: every such layout
# failed at --layout-scale 2), and when they come down beside the second plate, next to the stack that is
# now as high as its stand. The first release opens only this far beyond the rim, and the second plate is
# approached off-centre, away from the stack (the near palm 8 mm from its rim), then squeezed to its centre.
FIRST_RELEASE_CLEARANCE_M = 0.006
STACK_SIDE_SHIFT_M = 0.012
# The squeeze commands each palm face this far inside the plate's rim; the arms' PD gains turn it into
# the grip force. At 16 mm the expert lost the plate in 1 of 2 episodes with its palms 1 cm further out
# (``grasp_tolerance --axes w``), the error learned policies make (their palm gap 2-3 cm wider than the
# expert's). Deeper, that error still leaves a firm squeeze.
GRASP_SQUEEZE_M = 0.028


def _pose(xyz, R=np.eye(3)) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, xyz
    return T


def plates_stacked(poses: dict[str, np.ndarray], thickness: float = PLATE_THICKNESS) -> bool:
    """True when the plates form one stack (see module docstring)."""
    Ts = sorted((poses[n] for n in PLATES), key=lambda T: T[2, 3])
    base = Ts[0][:3, 3]
    for lower, upper in zip(Ts, Ts[1:]):
        if np.linalg.norm(upper[:2, 3] - base[:2]) > 0.03:
            return False
        gap = upper[2, 3] - lower[2, 3]
        if not (0.6 * thickness <= gap <= 1.6 * thickness):
            return False
    tilt = [np.arccos(np.clip(T[2, 2], -1, 1)) for T in Ts]
    return bool(max(tilt) < np.deg2rad(20.0))


class PlateStack(Task):
    name = "plate_stack"
    instruction = "stack the three plates on the middle plate"
    time_limit_s = 40.0

    def sample_layout(self, rng):
        mx, my = 0.30 + self.jitter(rng, 0.015), self.jitter(rng, 0.015)
        left = (0.30 + self.jitter(rng, 0.015), my + 0.17 + self.jitter(rng, 0.008))
        right = (0.30 + self.jitter(rng, 0.015), my - 0.17 + self.jitter(rng, 0.008))
        yaw = rng.uniform(-np.pi, np.pi, size=3)
        return {"stands": {"plate_left": left, "plate_middle": (mx, my), "plate_right": right},
                "yaw": dict(zip(PLATES, yaw.tolist()))}

    # ------------------------------------------------------------------ scene
    def add_to_plant(self, plant) -> None:
        from pydrake.geometry import Cylinder
        from pydrake.math import RigidTransform
        from pydrake.multibody.tree import SpatialInertia

        add_ground_and_table(plant)
        world = plant.world_body()
        rigid = lambda: contact_properties(mu=0.8, dissipation=1.0, resolution_m=SUPPORT_RESOLUTION_M)  # noqa: E731
        for name, (x, y) in self.layout["stands"].items():
            height, radius = STAND_HEIGHT[name], STAND_RADIUS[name]
            X = RigidTransform([x, y, TABLE_TOP_Z + height / 2])
            plant.RegisterCollisionGeometry(world, X, Cylinder(radius, height), f"stand_{name}", rigid())
            plant.RegisterVisualGeometry(world, X, Cylinder(radius, height), f"stand_{name}", [0.2, 0.2, 0.25, 1])
        colors = {"plate_left": [0.9, 0.3, 0.25, 1], "plate_middle": [0.95, 0.95, 0.9, 1], "plate_right": [0.25, 0.45, 0.9, 1]}
        objects = plant.AddModelInstance("plates")
        for name in PLATES:
            inertia = SpatialInertia.SolidCylinderWithMass(PLATE_MASS, PLATE_RADIUS, PLATE_THICKNESS, [0, 0, 1])
            body = plant.AddRigidBody(name, objects, inertia)
            p = contact_properties(modulus_pa=2e6, mu=1.0, dissipation=2.0, resolution_m=PLATE_RESOLUTION_M)
            shape = Cylinder(PLATE_RADIUS, PLATE_THICKNESS)
            plant.RegisterCollisionGeometry(body, RigidTransform(), shape, name, p)
            plant.RegisterVisualGeometry(body, RigidTransform(), shape, name, colors[name])

    def initial_object_poses(self) -> dict[str, np.ndarray]:
        out = {}
        for name, (x, y) in self.layout["stands"].items():
            z = TABLE_TOP_Z + STAND_HEIGHT[name] + PLATE_THICKNESS / 2
            c, s = np.cos(self.layout["yaw"][name]), np.sin(self.layout["yaw"][name])
            out[name] = _pose([x, y, z], np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]))
        return out

    def object_poses(self, plant, plant_context) -> dict[str, np.ndarray]:
        return {n: plant.EvalBodyPoseInWorld(plant_context, plant.GetBodyByName(n)).GetAsMatrix4() for n in PLATES}

    def is_success(self, poses) -> bool:
        return plates_stacked(poses)

    def progress(self, poses) -> dict:
        """``plates_on_middle``: outer plates resting on the middle one (within 3 cm of its axis, above it)."""
        base = poses["plate_middle"][:3, 3]
        on = [n for n in ("plate_left", "plate_right")
              if np.linalg.norm(poses[n][:2, 3] - base[:2]) <= 0.03 and poses[n][2, 3] - base[2] >= 0.6 * PLATE_THICKNESS]
        return {"plates_on_middle": len(on)}

    # ------------------------------------------------------------------ expert
    def make_expert_plan(self, poses):
        from rwam_drake.planner import Waypoint, paddle_hands
        from rwam_drake.planner import squeeze_palms as _squeeze

        squeeze_palms = lambda c, w: _squeeze(c, w, above_m=GRASP_ABOVE_M)  # noqa: E731

        r, h = PLATE_RADIUS, PLATE_THICKNESS
        base = poses["plate_middle"][:3, 3]
        hands = paddle_hands()
        W = lambda duration, palms, **kw: Waypoint(duration, palms, hands=hands, **kw)  # noqa: E731
        # Hands rise in front of the chest, behind the table's front edge, before reaching forward.
        lifted = squeeze_palms([0.02, 0.0, TABLE_TOP_Z + 0.12], r + 0.10)
        ready = squeeze_palms([0.22, 0.0, TABLE_TOP_Z + 0.20], r + 0.08)
        plan = [Waypoint(1.0, None), W(2.0, lifted, joint_space=True), W(1.5, ready)]
        open_w, grip_w = r + 0.02, r - GRASP_SQUEEZE_M
        for level, name in enumerate(("plate_left", "plate_right"), start=1):
            p = poses[name][:3, 3]
            place_z = base[2] + level * h + 0.005
            carry_z = max(p[2] + 0.015, base[2] + (level + 0.5) * h + 0.035)
            above = [base[0], base[1], carry_z]
            away = np.sign(p[1] - base[1]) * STACK_SIDE_SHIFT_M if level >= 2 else 0.0
            approach = p + [0.0, away, 0.0]
            release_w = r + FIRST_RELEASE_CLEARANCE_M if level == 1 else open_w
            plan += [
                W(2.0, squeeze_palms(approach + [0, 0, 0.07], open_w)),   # above the plate, hands open
                W(1.5, squeeze_palms(approach, open_w), contact=True),  # down beside its rim
                W(1.0, squeeze_palms(p, grip_w), contact=True),  # squeeze
                W(0.5, squeeze_palms(p, grip_w), contact=True),
                W(1.0, squeeze_palms([p[0], p[1], carry_z], grip_w), contact=True),  # lift off the stand
                W(2.5, squeeze_palms(above, grip_w), contact=True),  # carry over the stack
                W(1.5, squeeze_palms([base[0], base[1], place_z], grip_w), contact=True),  # lower onto it
                W(0.5, squeeze_palms([base[0], base[1], place_z], grip_w), contact=True),
                W(1.0, squeeze_palms([base[0], base[1], place_z], release_w), contact=True),  # release
                W(1.0, squeeze_palms([base[0], base[1], place_z + 0.08], release_w)),  # withdraw up
            ]
        plan += [W(1.5, ready), W(1.5, lifted), Waypoint(2.0, None, joint_space=True)]  # back to standing
        return plan
