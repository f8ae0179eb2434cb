"""The kinematic clearance check, and the plate_stack plan it certifies."""
from obj_mesh import read_obj
from rwam_drake.tools.plan_check import penetrations_along_plan


def test_plate_stack_plan_touches_only_the_plates_it_grasps():
    hits = penetrations_along_plan("plate_stack", 0)
    touched = {geom for _, _, _, geom, _ in hits}
    assert touched == {"plate_left", "plate_right"}  # squeezed, so they show up; nothing else is touched
    assert all(body.endswith(("palm_link", "wrist_yaw_link", "_0_link", "_1_link")) for _, _, body, _, _ in hits)


def _palm_vertices_world(frame, T):
    from rwam_drake import robots
    v, _ = read_obj(robots.prepared_urdf().parent / "meshes" / f"{frame}.obj")
    return v @ T[:3, :3].T + T[:3, 3]


def test_plate_grip_presses_the_palms_flat_face_on_the_rim_and_sets_down_clear_of_the_plate_below():
    """The palm face bevels near its lower edge. Gripped on the bevel, the squeeze pushes the plate down
    and a few millimetres of palm error let it ride up off the rim. The grip height
    puts the near-flat face on the rim's upper half; at the set-down (5 mm above rest) the palms' lowest
    points stay above the plate below."""
    import numpy as np

    from rwam_drake.planner import squeeze_palms
    from rwam_drake.tasks.plate_stack import GRASP_ABOVE_M, PLATE_RADIUS, PLATE_THICKNESS

    h = PLATE_THICKNESS
    for frame, T in squeeze_palms([0.0, 0.0, 0.0], PLATE_RADIUS - 0.016, above_m=GRASP_ABOVE_M).items():
        w = _palm_vertices_world(frame, T)
        inward = np.abs(w[:, 1])  # distance of each vertex from the squeeze's mid-plane
        bands = [inward[(w[:, 2] >= z) & (w[:, 2] < z + 0.002)].min() for z in np.arange(0.0, h / 2, 0.002)]
        assert max(bands) - min(bands) < 0.0025, f"{frame}: face over the rim's upper half varies {max(bands) - min(bands):.4f} m"
        lower_plate_top = -h / 2 - 0.005
        assert w[:, 2].min() > lower_plate_top + 0.003
