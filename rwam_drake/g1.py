"""The G1 interface in one place: joints, action layout, camera, rates, standing pose.

Everything that a policy, a dataset or a controller must agree on about the simulated Unitree G1 with
two Dex3 hands is defined here once; the rest of the package imports it. Drake-free, torch-free.

Joint order everywhere (the 43-d robot state and the actuator order): ``BODY_JOINTS`` (29, URDF
order: left leg, right leg, waist, left arm, right arm) followed by ``HAND_JOINTS`` (7 left, 7 right).

Action (78) = [64-d SONIC-style motion latent (2 tokens x 32) | 7 left-hand | 7 right-hand targets].
"""
from __future__ import annotations

import numpy as np

_LEG = ["hip_pitch", "hip_roll", "hip_yaw", "knee", "ankle_pitch", "ankle_roll"]
_ARM = ["shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow", "wrist_roll", "wrist_pitch", "wrist_yaw"]
_HAND = ["thumb_0", "thumb_1", "thumb_2", "middle_0", "middle_1", "index_0", "index_1"]

BODY_JOINTS = (
    [f"left_{j}_joint" for j in _LEG]
    + [f"right_{j}_joint" for j in _LEG]
    + ["waist_yaw_joint", "waist_roll_joint", "waist_pitch_joint"]
    + [f"left_{j}_joint" for j in _ARM]
    + [f"right_{j}_joint" for j in _ARM]
)
HAND_JOINTS = [f"left_hand_{j}_joint" for j in _HAND] + [f"right_hand_{j}_joint" for j in _HAND]
ROBOT_JOINTS = BODY_JOINTS + HAND_JOINTS
NUM_BODY, NUM_HAND, NUM_JOINTS = len(BODY_JOINTS), len(HAND_JOINTS), len(ROBOT_JOINTS)  # 29, 14, 43
STATE_DIM = NUM_JOINTS  # the policy's robot state: the 43 joint positions
# With the decoder's command (``policy_state``): the 43 joints and how far the 29 body targets lead them.
COMMAND_STATE_DIM = STATE_DIM + NUM_BODY  # 72
STATE_DIMS = (STATE_DIM, COMMAND_STATE_DIM)


def policy_state(joints, body_command=None) -> np.ndarray:
    """The state a policy is conditioned on, (..., 43) or (..., 72): the 43 joint positions and, given
    the decoder's 29 body targets, their lead over the measured body joints (command - q_body).

    Why the lead: the motion latent is relative to the decoder's current command, and in contact the
    command runs ahead of the joints by how hard the hands press, which the joints alone do not show
    (a deviation from the paper's 43-d state, chosen per model: ``train --command-state``)."""
    q = np.asarray(joints, np.float32)
    if body_command is None:
        return q
    c = np.asarray(body_command, np.float32)
    return np.concatenate([q, c - q[..., BODY]], axis=-1)

# Named slices of the 43 joints (ROBOT_JOINTS order).
LEGS = slice(0, 12)
WAIST = slice(12, 15)
WAIST_YAW = 12
LEFT_ARM = slice(15, 22)
RIGHT_ARM = slice(22, 29)
ARMS = slice(15, 29)
BODY = slice(0, NUM_BODY)
HANDS = slice(NUM_BODY, NUM_JOINTS)
LEFT_HAND = slice(29, 36)
RIGHT_HAND = slice(36, 43)

# Action layout.
LATENT_TOKENS, LATENT_DIM = 2, 32
LATENT_SIZE = LATENT_TOKENS * LATENT_DIM  # 64
ACTION_SIZE = LATENT_SIZE + NUM_HAND      # 78
ACTION_LATENT = slice(0, LATENT_SIZE)
ACTION_HANDS = slice(LATENT_SIZE, ACTION_SIZE)
# What a policy's action head predicts (``WamConfig.action_space``): the 78-d action itself ("latent", the
# paper's), or the decoder's 29 body targets [rad] 0.1 s ahead plus the 14 hand commands ("joint_targets",
# 43-d), which the policy runtime encodes into the 78-d action with the codec every 0.1 s (as the expert does).
ACTION_SPACES = ("latent", "joint_targets")
TARGET_ACTION_SIZE = NUM_BODY + NUM_HAND  # 43
TARGET_BODY = slice(0, NUM_BODY)
TARGET_HANDS = slice(NUM_BODY, TARGET_ACTION_SIZE)


def action_size(action_space: str) -> int:
    """The action head's width for ``action_space`` (78 or 43)."""
    if action_space not in ACTION_SPACES:
        raise ValueError(f"action_space must be one of {ACTION_SPACES}, got {action_space!r}")
    return ACTION_SIZE if action_space == "latent" else TARGET_ACTION_SIZE

# Head camera (RGB).
IMAGE_WIDTH, IMAGE_HEIGHT = 320, 224

# Rates. Each divides the next, and every task's plant step (10 ms; bead_pour 5 ms) divides all of them.
CONTROL_PERIOD_S = 0.1   # policy / expert decisions, camera, episode monitor (10 Hz)
DECODER_PERIOD_S = 0.02  # motion-latent decoder (50 Hz); also the latency-aware policy's tick
LAYER_PERIOD_S = 0.01    # whole-body layer (100 Hz)
DECODER_TICKS_PER_ACTION = round(CONTROL_PERIOD_S / DECODER_PERIOD_S)  # 5

# Standing pose (public G1 defaults) and the pelvis height it gives with the feet flat on the ground.
DEFAULT_POSE = {
    "left_hip_pitch_joint": -0.312, "right_hip_pitch_joint": -0.312,
    "left_knee_joint": 0.669, "right_knee_joint": 0.669,
    "left_ankle_pitch_joint": -0.363, "right_ankle_pitch_joint": -0.363,
    "left_shoulder_pitch_joint": 0.2, "right_shoulder_pitch_joint": 0.2,
    "left_shoulder_roll_joint": 0.2, "right_shoulder_roll_joint": -0.2,
    "left_elbow_joint": 0.6, "right_elbow_joint": 0.6,
}
PELVIS_HEIGHT_M = 0.757
NOMINAL_PELVIS_XYZ = np.array([0.0, 0.0, PELVIS_HEIGHT_M])
NOMINAL_PELVIS_QUAT_WXYZ = np.array([1.0, 0.0, 0.0, 0.0])

PALMS = ("left_hand_palm_link", "right_hand_palm_link")
FEET = ("left_ankle_roll_link", "right_ankle_roll_link")


def default_joint_positions() -> np.ndarray:
    """The 43-d standing pose in ROBOT_JOINTS order."""
    return np.array([DEFAULT_POSE.get(n, 0.0) for n in ROBOT_JOINTS])


def joint_index(name: str) -> int:
    """Index of a joint in ROBOT_JOINTS (the error lists nothing long: it names the joint)."""
    try:
        return ROBOT_JOINTS.index(name)
    except ValueError:
        raise KeyError(f"{name!r} is not one of the G1's 43 actuated joints") from None
