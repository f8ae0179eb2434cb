"""The kinematic clearance check, and the plate_stack plan it certifies."""
from rwam_drake.plan_check import penetrations_along_plan


def test_plate_stack_plan_touches_only_the_plates_it_grasps():
    hits = penetrations_along_plan("plate_stack", 0)
    touched = {geom for _, _, _, geom, _ in hits}
    assert touched == {"plate_left", "plate_right"}  # squeezed, so they show up; nothing else is touched
    assert all(body.endswith(("palm_link", "wrist_yaw_link", "_0_link", "_1_link")) for _, _, body, _, _ in hits)
