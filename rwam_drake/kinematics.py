"""Task-space kinematics on Pinocchio (Drake-free): the whole-body IK the experts plan with.

``WholeBodyIK`` is damped least squares for palm poses over the waist yaw and both arms, with the
pelvis and legs held (feet fixed), a posture term in the null space and the joint limits respected.
"""
from __future__ import annotations

import numpy as np

from rwam_drake import g1, robots


class WholeBodyIK:
    """Damped-least-squares IK on Pinocchio for palm poses; pelvis and legs held (feet fixed),
    waist + arms free, posture held in the null space; joint limits respected."""

    # Waist yaw and both arms move; waist roll and pitch stay put (leaning the torso shifts the CoM).
    FREE_JOINTS = np.r_[g1.WAIST_YAW, np.arange(g1.NUM_JOINTS)[g1.ARMS]]

    def __init__(self, pin: robots.G1Pinocchio, damping: float = 0.03, posture_gain: float = 0.05,
                 free: np.ndarray | None = None):
        self.pin, self.damping, self.posture_gain = pin, damping, posture_gain
        self.free = self.FREE_JOINTS if free is None else np.asarray(free)
        lim = robots.urdf_limits()
        self.lower = np.array([lim[n]["lower"] for n in g1.ROBOT_JOINTS])
        self.upper = np.array([lim[n]["upper"] for n in g1.ROBOT_JOINTS])
        self.frame_ids = {f: pin.model.getFrameId(f) for f in g1.PALMS}
        self.posture = g1.default_joint_positions()

    def solve(self, pelvis_xyz, pelvis_quat_wxyz, joints: np.ndarray, targets: dict[str, np.ndarray],
              iters: int = 30, tol: float = 1e-4, rot_weight: float = 0.5, free_axis: np.ndarray | None = None,
              free_axis_weight: float = 0.15):
        """joints: 43 seed positions. targets: {palm frame: 4x4 world pose}. ``free_axis`` (world, unit):
        rotation about it is held only softly (``free_axis_weight``; a squeeze fixes the palm normal). Returns
        (joints, max error over position [m] and constrained rotation [rad])."""
        P = np.eye(3) if free_axis is None else np.eye(3) - (1.0 - free_axis_weight) * np.outer(free_axis, free_axis)
        pin, model, data = self.pin.pin, self.pin.model, self.pin.data
        qj = np.array(joints, dtype=float)
        cols = self.pin.v_index[self.free]
        err_norm = np.inf
        for _ in range(iters):
            q = self.pin.configuration(pelvis_xyz, pelvis_quat_wxyz, qj)
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
            errs, jacs = [], []
            for frame, T in targets.items():
                fid = self.frame_ids[frame]
                M = data.oMf[fid]
                e_pos = T[:3, 3] - M.translation
                e_rot = pin.log3(T[:3, :3] @ M.rotation.T)
                J = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:, cols]
                errs.append(np.r_[e_pos, rot_weight * (P @ e_rot)])
                jacs.append(np.r_[J[:3], rot_weight * (P @ J[3:])])
            e, J = np.concatenate(errs), np.vstack(jacs)
            err_norm = float(np.max(np.abs(e)))
            if err_norm < tol:
                break
            JJt = J @ J.T + self.damping**2 * np.eye(len(e))
            dq = J.T @ np.linalg.solve(JJt, e)
            null = np.eye(len(cols)) - J.T @ np.linalg.solve(JJt, J)
            dq += null @ (self.posture_gain * (self.posture[self.free] - qj[self.free]))
            qj[self.free] = np.clip(qj[self.free] + dq, self.lower[self.free], self.upper[self.free])
        return qj, err_norm


def blend_rotation(Ra: np.ndarray, Rb: np.ndarray, s: float) -> np.ndarray:
    """Geodesic interpolation Ra -> Rb (s in [0, 1])."""
    import pinocchio as pin
    return Ra @ pin.exp3(s * pin.log3(Ra.T @ Rb))
