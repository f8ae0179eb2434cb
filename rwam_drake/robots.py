"""The Unitree G1 (29 body DOF) with two Dex3 hands, loaded into Drake and Pinocchio.

The description comes from the example-robot-data wheel. Drake renders only .obj/.gltf/.vtk meshes,
so the STL meshes are converted to OBJ (with vertex normals) by this module into a cache, and a
processed URDF is written beside them: the same kinematics and inertias, collision geometry kept only
where the tasks need it (feet, forearms and hands), and mesh paths pointing at the cache.

Joint names, their order and the standing pose are the G1 interface's (``rwam_drake.g1``).
"""
from __future__ import annotations

import csv
import fnmatch
import hashlib
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import lru_cache
from importlib import metadata
from pathlib import Path

import numpy as np

from rwam_drake.g1 import PELVIS_HEIGHT_M, ROBOT_JOINTS
from rwam_drake.io import REPO_ROOT, atomic_write_text, cache_root

GAINS_CSV = REPO_ROOT / "robots" / "g1_gains.csv"
URDF_NAME = "g1_29dof_with_hand_rev_1_0.urdf"

# Links that keep their collision geometry (everything else on the robot is visual only).
COLLISION_LINKS = (
    {f"{s}_ankle_roll_link" for s in ("left", "right")}
    | {f"{s}_{l}_link" for s in ("left", "right") for l in ("wrist_roll", "wrist_pitch", "wrist_yaw")}
    | {f"{s}_hand_{l}_link" for s in ("left", "right")
       for l in ("palm", "thumb_0", "thumb_1", "thumb_2", "middle_0", "middle_1", "index_0", "index_1")}
)


def description_dir() -> Path:
    """The installed example-robot-data share folder (the one ``package://example-robot-data`` names)."""
    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError as e:
        raise RuntimeError("example-robot-data is not installed: run `bash scripts/setup.sh`") from e
    share = Path(dist.locate_file("cmeel.prefix/share/example-robot-data"))
    if not (share / "robots/g1_description/urdf" / URDF_NAME).exists():
        raise RuntimeError(f"G1 description not found under {share} (example-robot-data >= 4.1 ships it)")
    return share


def original_urdf() -> Path:
    return description_dir() / "robots/g1_description/urdf" / URDF_NAME


def cache_dir() -> Path:
    return cache_root() / "g1"


# ----------------------------------------------------------------------------- mesh conversion
# The URDF's visual meshes have 461k triangles; the software renderer's cost grows with them. Merging
# vertices on a 4 mm grid leaves 96k and halves the head camera's render time (22 -> 11 ms per frame);
# a 320x224 view of the table (~2.5 mm per pixel) is unchanged to 43 dB PSNR.
VISUAL_DECIMATE_CELL_M = 0.004
def read_binary_stl(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Triangles (T, 3, 3) and unit face normals (T, 3) of a binary STL file."""
    raw = Path(path).read_bytes()
    n = int(np.frombuffer(raw, np.uint32, 1, 80)[0])
    if len(raw) != 84 + 50 * n:
        raise ValueError(f"{path}: not a binary STL ({len(raw)} bytes for {n} triangles)")
    rec = np.frombuffer(raw, np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]), n, 84)
    tris = rec["v"].astype(np.float64)
    normals = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    normals = np.where(length > 0, normals / np.maximum(length, 1e-300), np.array([0.0, 0.0, 1.0]))
    return tris, normals


def cluster_decimate(verts: np.ndarray, faces: np.ndarray, cell_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertex-clustering decimation: vertices in one ``cell_m`` grid cell merge into their mean, faces that
    collapse are dropped, duplicates kept once (winding preserved). Returns (vertices, faces)."""
    _, cluster = np.unique(np.floor(verts / cell_m).astype(np.int64), axis=0, return_inverse=True)
    cluster = cluster.ravel()
    merged = np.zeros((cluster.max() + 1, 3))
    np.add.at(merged, cluster, verts)
    merged /= np.bincount(cluster)[:, None]
    f = cluster[faces]
    f = f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])]
    _, first = np.unique(np.sort(f, axis=1), axis=0, return_index=True)
    return merged, f[np.sort(first)]


def stl_to_obj(stl: Path, obj: Path, decimate_cell_m: float | None = None) -> None:
    """Write an OBJ with shared vertices and per-face normals (VTK needs normals), atomically;
    optionally decimated (``cluster_decimate``)."""
    tris, _ = read_binary_stl(stl)
    verts, inv = np.unique(np.round(tris.reshape(-1, 3), 9), axis=0, return_inverse=True)
    faces = inv.reshape(-1, 3)
    if decimate_cell_m:
        verts, faces = cluster_decimate(verts, faces, decimate_cell_m)
    normals = np.cross(verts[faces[:, 1]] - verts[faces[:, 0]], verts[faces[:, 2]] - verts[faces[:, 0]])
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    normals = np.where(length > 0, normals / np.maximum(length, 1e-300), np.array([0.0, 0.0, 1.0]))
    lines = [f"# converted from {stl.name} by rwam_drake.robots"]
    lines += [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in verts]
    lines += [f"vn {x:.6g} {y:.6g} {z:.6g}" for x, y, z in normals]
    lines += [f"f {a + 1}//{k + 1} {b + 1}//{k + 1} {c + 1}//{k + 1}" for k, (a, b, c) in enumerate(faces)]
    atomic_write_text(obj, "\n".join(lines) + "\n")


def _make_rigid_hydroelastic_convex(collision: ET.Element, mu: float = 1.0) -> None:
    """Hand links touch objects through their convex hulls as rigid hydroelastic geometry: against a
    compliant object this gives a contact patch (which resists the object turning in a squeeze)
    instead of a single point."""
    for mesh in collision.iter("mesh"):
        ET.SubElement(mesh, "drake:declare_convex")
    props = ET.SubElement(collision, "drake:proximity_properties")
    ET.SubElement(props, "drake:rigid_hydroelastic")
    ET.SubElement(props, "drake:mu_dynamic", value=str(mu))
    ET.SubElement(props, "drake:mu_static", value=str(mu))


@lru_cache(maxsize=1)
def prepared_urdf() -> Path:
    """Path of the processed URDF (OBJ meshes, trimmed collisions), building the cache if needed."""
    src = original_urdf()
    key = hashlib.sha256(src.read_bytes() + Path(__file__).read_bytes()).hexdigest()[:12]
    out_dir = cache_dir() / key
    out = out_dir / "g1_with_dex3.urdf"
    if out.exists():
        return out
    mesh_src = src.parent.parent / "meshes"
    tree = ET.parse(src)
    tree.getroot().set("xmlns:drake", "http://drake.mit.edu")
    for link in tree.getroot().iter("link"):
        name = link.get("name")
        for col in list(link.findall("collision")):
            if name not in COLLISION_LINKS:
                link.remove(col)
            elif "_hand_" in name:
                _make_rigid_hydroelastic_convex(col)
        for kind in ("visual", "collision"):
            for element in link.findall(kind):
                for mesh in element.iter("mesh"):
                    stl = mesh_src / Path(mesh.get("filename")).name
                    # Visual meshes are decimated for the camera; collision meshes stay exact.
                    name = stl.stem + ("_visual.obj" if kind == "visual" else ".obj")
                    obj = out_dir / "meshes" / name
                    if not obj.exists():
                        stl_to_obj(stl, obj, VISUAL_DECIMATE_CELL_M if kind == "visual" else None)
                    mesh.set("filename", f"meshes/{name}")
    atomic_write_text(out, ET.tostring(tree.getroot(), encoding="unicode"))
    return out


@lru_cache(maxsize=1)
def urdf_limits() -> dict[str, dict[str, float]]:
    """The URDF's <limit> of each joint: lower, upper [rad], effort [N m], velocity [rad/s]."""
    out = {}
    for joint in ET.parse(original_urdf()).getroot().iter("joint"):
        lim = joint.find("limit")
        if lim is not None and joint.get("type") == "revolute":
            out[joint.get("name")] = {k: float(lim.get(k)) for k in ("lower", "upper", "effort", "velocity")}
    missing = set(ROBOT_JOINTS) - set(out)
    if missing:
        raise ValueError(f"{original_urdf()}: no <limit> for joints {sorted(missing)}")
    return out


# ----------------------------------------------------------------------------- gains
@dataclass(frozen=True)
class JointGains:
    kp: float
    kd: float
    armature: float


@lru_cache(maxsize=1)
def joint_gains() -> dict[str, JointGains]:
    """PD gains and armature per joint, from robots/g1_gains.csv (first matching pattern wins)."""
    rows = [r for r in csv.reader(l for l in GAINS_CSV.read_text().splitlines() if not l.startswith("#"))]
    header, rows = rows[0], rows[1:]
    if header != ["pattern", "kp", "kd", "armature"]:
        raise ValueError(f"{GAINS_CSV}: header {header}, expected pattern,kp,kd,armature")
    gains = {}
    for joint in ROBOT_JOINTS:
        for pattern, kp, kd, arm in rows:
            if fnmatch.fnmatchcase(joint, pattern):
                gains[joint] = JointGains(float(kp), float(kd), float(arm))
                break
        else:
            raise ValueError(f"{GAINS_CSV}: no row matches joint {joint!r}")
    return gains


# ----------------------------------------------------------------------------- Drake
def add_g1(plant, scene_graph=None, weld_pelvis: bool = False, pelvis_height: float = PELVIS_HEIGHT_M):
    """Parse the G1 into ``plant`` (before Finalize): 43 actuators in ROBOT_JOINTS order with URDF
    effort limits, SAP PD gains and reflected rotor inertia; robot self-collision filtered in
    ``scene_graph`` (the one the plant is registered with).
    Returns the model instance. ``weld_pelvis`` is for debugging arms only, never the default."""
    from pydrake.geometry import CollisionFilterDeclaration
    from pydrake.math import RigidTransform
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.tree import PdControllerGains

    parser = Parser(plant, "g1")
    (instance,) = parser.AddModels(str(prepared_urdf()))
    if weld_pelvis:
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("pelvis", instance),
                         RigidTransform([0.0, 0.0, pelvis_height]))
    gains = joint_gains()
    for name in ROBOT_JOINTS:
        joint = plant.GetJointByName(name, instance)
        act = plant.AddJointActuator(name.replace("_joint", "_motor"), joint,
                                     effort_limit=urdf_limits()[name]["effort"])
        g = gains[name]
        if g.armature > 0:
            act.set_default_rotor_inertia(g.armature)
            act.set_default_gear_ratio(1.0)
        act.set_controller_gains(PdControllerGains(p=g.kp, d=g.kd))
    bodies = [plant.get_body(i) for i in plant.GetBodyIndices(instance)]
    if scene_graph is None:
        raise ValueError("add_g1: pass the plant's scene_graph so robot self-collision can be filtered")
    geoms = plant.CollectRegisteredGeometries(bodies)
    scene_graph.collision_filter_manager().Apply(CollisionFilterDeclaration().ExcludeWithin(geoms))
    return instance


def joint_limits(plant, instance) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lower, upper position limits and velocity limits (43 each, ROBOT_JOINTS order)."""
    lo, hi, vel = [], [], []
    for name in ROBOT_JOINTS:
        j = plant.GetJointByName(name, instance)
        lo.append(j.position_lower_limits()[0]); hi.append(j.position_upper_limits()[0])
        vel.append(j.velocity_upper_limits()[0])
    return np.array(lo), np.array(hi), np.array(vel)


# ----------------------------------------------------------------------------- Pinocchio
class G1Pinocchio:
    """The same URDF in Pinocchio with a free-flyer root: kinematics, CoM, gravity, Jacobians.

    Pinocchio's configuration is [pelvis xyz, quaternion xyzw, joints in URDF order]; ``q_index``
    maps ROBOT_JOINTS to it so callers never depend on Pinocchio's internal order."""

    def __init__(self):
        import pinocchio as pin

        self.pin = pin
        self.model = pin.buildModelFromUrdf(str(original_urdf()), pin.JointModelFreeFlyer())
        self.data = self.model.createData()
        self.q_index = np.array([self.model.idx_qs[self.model.getJointId(n)] for n in ROBOT_JOINTS])
        self.v_index = np.array([self.model.idx_vs[self.model.getJointId(n)] for n in ROBOT_JOINTS])

    def configuration(self, pelvis_xyz, pelvis_quat_wxyz, joints43) -> np.ndarray:
        q = np.zeros(self.model.nq)
        q[:3] = pelvis_xyz
        w, x, y, z = pelvis_quat_wxyz
        q[3:7] = [x, y, z, w]
        q[self.q_index] = joints43
        return q

    def frame_pose(self, q: np.ndarray, frame: str) -> np.ndarray:
        """4x4 world pose of a frame (forward kinematics)."""
        pin = self.pin
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.model.getFrameId(frame)].homogeneous.copy()

    def com(self, q: np.ndarray) -> np.ndarray:
        return self.pin.centerOfMass(self.model, self.data, q).copy()

    def gravity_torques(self, q: np.ndarray) -> np.ndarray:
        """Joint torques that hold the 43 joints against gravity at q (ROBOT_JOINTS order)."""
        g = self.pin.computeGeneralizedGravity(self.model, self.data, q)
        return g[self.v_index].copy()


@dataclass(frozen=True)
class G1StateLayout:
    """Where things are in the G1 model instance's state vector [q (50); v (49)] in Drake.

    Drake orders a floating base as [quaternion wxyz, xyz] in q and [angular, linear] in v."""

    nq: int
    nv: int
    joint_q: np.ndarray  # 43 indices into q, ROBOT_JOINTS order
    joint_v: np.ndarray  # 43 indices into v
    base_q: np.ndarray  # 7 indices (wxyz, xyz); empty when the pelvis is welded
    base_v: np.ndarray  # 6 indices (angular, linear)

    @staticmethod
    def from_plant(plant, instance) -> "G1StateLayout":
        nq, nv = plant.num_positions(instance), plant.num_velocities(instance)
        q_global = plant.GetPositionsFromArray(instance, np.arange(plant.num_positions(), dtype=float))
        v_global = plant.GetVelocitiesFromArray(instance, np.arange(plant.num_velocities(), dtype=float))
        q_local = {int(g): i for i, g in enumerate(q_global)}
        v_local = {int(g): i for i, g in enumerate(v_global)}
        jq = np.array([q_local[plant.GetJointByName(n, instance).position_start()] for n in ROBOT_JOINTS])
        jv = np.array([v_local[plant.GetJointByName(n, instance).velocity_start()] for n in ROBOT_JOINTS])
        pelvis = plant.GetBodyByName("pelvis", instance)
        if pelvis.is_floating_base_body():
            bq = np.arange(pelvis.floating_positions_start(), pelvis.floating_positions_start() + 7)
            bv = np.arange(pelvis.floating_velocities_start_in_v(), pelvis.floating_velocities_start_in_v() + 6)
            bq = np.array([q_local[int(i)] for i in bq]); bv = np.array([v_local[int(i)] for i in bv])
        else:
            bq, bv = np.zeros(0, int), np.zeros(0, int)
        return G1StateLayout(nq, nv, jq, jv, bq, bv)

    def split(self, x: np.ndarray):
        """(pelvis xyz, pelvis quat wxyz, joint q 43, joint v 43, base v 6) from an instance state."""
        q, v = x[: self.nq], x[self.nq:]
        if len(self.base_q):
            quat, xyz, bv = q[self.base_q[:4]], q[self.base_q[4:]], v[self.base_v]
        else:
            quat, xyz, bv = np.array([1.0, 0, 0, 0]), np.zeros(3), np.zeros(6)
        return xyz, quat, q[self.joint_q], v[self.joint_v], bv
