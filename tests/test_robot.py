"""The G1 + Dex3 model: Drake and Pinocchio agree, actuators and gains come from the URDF and table."""
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import DiagramBuilder

from obj_mesh import read_obj
from rwam_drake import g1 as G1
from rwam_drake import robots


@pytest.fixture(scope="module")
def g1():
    builder = DiagramBuilder()
    plant, sg = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.002, discrete_contact_approximation="sap"), builder)
    instance = robots.add_g1(plant, sg)
    plant.Finalize()
    diagram = builder.Build()
    return plant, sg, instance, diagram


def test_the_named_joint_slices_select_the_joints_they_name():
    names = np.array(G1.ROBOT_JOINTS)
    assert all(("hip" in n or "knee" in n or "ankle" in n) for n in names[G1.LEGS])
    assert all(n.startswith("waist") for n in names[G1.WAIST]) and names[G1.WAIST_YAW] == "waist_yaw_joint"
    assert all(n.startswith("left_") and "hand" not in n for n in names[G1.LEFT_ARM])
    assert all(n.startswith("right_") and "hand" not in n for n in names[G1.RIGHT_ARM])
    assert all(n.startswith("left_hand_") for n in names[G1.LEFT_HAND])
    assert all(n.startswith("right_hand_") for n in names[G1.RIGHT_HAND])
    assert list(names[G1.HANDS]) == G1.HAND_JOINTS and len(set(names)) == len(names)


def test_drake_and_pinocchio_forward_kinematics_agree_on_random_configurations(g1):
    plant, _, instance, _ = g1
    ctx = plant.CreateDefaultContext()
    pin = robots.G1Pinocchio()
    lo, hi, _ = robots.joint_limits(plant, instance)
    rng = np.random.default_rng(0)
    frames = ["left_hand_palm_link", "right_hand_index_1_link", "left_ankle_roll_link", "d435_link", "torso_link"]
    for _ in range(10):
        joints = rng.uniform(lo, hi)
        quat = rng.normal(size=4); quat /= np.linalg.norm(quat)
        xyz = rng.uniform(-1, 1, 3)
        for name, value in zip(G1.ROBOT_JOINTS, joints):
            plant.GetJointByName(name, instance).set_angle(ctx, value)
        from pydrake.common.eigen_geometry import Quaternion
        plant.SetFreeBodyPose(ctx, plant.GetBodyByName("pelvis"), RigidTransform(Quaternion(quat), xyz))
        q = pin.configuration(xyz, quat, joints)
        for f in frames:
            X_drake = plant.GetFrameByName(f).CalcPoseInWorld(ctx).GetAsMatrix4()
            np.testing.assert_allclose(pin.frame_pose(q, f), X_drake, atol=1e-9, err_msg=f)


def test_every_joint_has_an_actuator_with_the_urdf_effort_limit_and_table_gains(g1):
    plant, _, instance, _ = g1
    assert plant.num_actuators() == 43
    limits, gains = robots.urdf_limits(), robots.joint_gains()
    for name in G1.ROBOT_JOINTS:
        act = plant.GetJointActuatorByName(name.replace("_joint", "_motor"))
        assert act.joint().name() == name
        assert act.effort_limit() == pytest.approx(limits[name]["effort"])
        assert act.get_controller_gains().p == pytest.approx(gains[name].kp)
        assert act.default_rotor_inertia() == pytest.approx(gains[name].armature)
    # gains table: hips stiffer than wrists, hands soft
    assert gains["left_knee_joint"].kp > gains["left_wrist_pitch_joint"].kp > gains["left_hand_index_0_joint"].kp


def test_meshes_are_converted_to_obj_with_normals_and_robot_self_collision_is_filtered(g1):
    plant, sg, instance, diagram = g1
    urdf = robots.prepared_urdf()
    referenced = {m.split('"')[0] for m in urdf.read_text().split('filename="')[1:]}
    assert len(referenced) >= 45 and all(r.endswith(".obj") and (urdf.parent / r).exists() for r in referenced)
    text = (urdf.parent / sorted(referenced)[0]).read_text()
    assert "\nvn " in text and "\nf " in text and "//" in text
    context = diagram.CreateDefaultContext()
    inspector = sg.get_query_output_port().Eval(sg.GetMyContextFromRoot(context)).inspector()
    geoms = plant.CollectRegisteredGeometries([plant.get_body(i) for i in plant.GetBodyIndices(instance)])
    robot_ids = set(inspector.GetGeometryIds(geoms))
    assert robot_ids, "the robot has collision geometry (feet, hands)"
    pairs = inspector.GetCollisionCandidates()
    assert not [p for p in pairs if p[0] in robot_ids and p[1] in robot_ids]


def test_stl_reader_rejects_a_file_that_is_not_binary_stl(tmp_path):
    bad = tmp_path / "bad.stl"
    bad.write_bytes(b"solid ascii\n" + b"x" * 100)
    with pytest.raises(ValueError, match="bad.stl"):
        robots.read_binary_stl(bad)


def test_visual_meshes_are_decimated_for_the_camera_and_collision_meshes_stay_exact():
    urdf = robots.prepared_urdf()
    root = ET.parse(urdf).getroot()
    src = robots.original_urdf().parent.parent / "meshes"
    n_full = n_visual = 0
    for link in root.iter("link"):
        for col in link.iter("collision"):
            for mesh in col.iter("mesh"):
                name = mesh.get("filename")
                assert not name.endswith("_visual.obj")
                v, _ = read_obj(urdf.parent / name)
                tris, _ = robots.read_binary_stl(src / (Path(name).stem + ".STL"))
                assert np.allclose(v, np.unique(np.round(tris.reshape(-1, 3), 9), axis=0))  # exact geometry
        for vis in link.iter("visual"):
            for mesh in vis.iter("mesh"):
                name = mesh.get("filename")
                assert name.endswith("_visual.obj")
                stl = src / (Path(name).stem.removesuffix("_visual") + ".STL")
                tris, _ = robots.read_binary_stl(stl)
                v, f = read_obj(urdf.parent / name)
                n_full, n_visual = n_full + len(tris), n_visual + len(f)
                # merged vertices are means of vertices in one grid cell: the extent changes by less than a cell
                orig = tris.reshape(-1, 3)
                cell = robots.VISUAL_DECIMATE_CELL_M
                assert np.all(np.abs(v.min(0) - orig.min(0)) < cell) and np.all(np.abs(v.max(0) - orig.max(0)) < cell)
    assert n_visual < 0.4 * n_full


def test_cluster_decimation_merges_a_fine_grid_and_keeps_the_winding():
    n = 20  # a 1 cm square as 2 n^2 triangles, facing +z
    xs = np.linspace(0.0, 0.01, n + 1)
    verts = np.array([[x, y, 0.0] for y in xs for x in xs])
    idx = lambda i, j: j * (n + 1) + i  # noqa: E731
    faces = np.array([f for j in range(n) for i in range(n)
                      for f in ([idx(i, j), idx(i + 1, j), idx(i + 1, j + 1)], [idx(i, j), idx(i + 1, j + 1), idx(i, j + 1)])])
    v, f = robots.cluster_decimate(verts, faces, 0.004)
    assert len(f) < len(faces) / 10 and len(v) < len(verts) / 10
    normals = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    assert np.all(normals[:, 2] > 0)  # no face flipped
