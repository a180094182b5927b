"""Robot IK agent (paper, section 3.2): the arm's joints q_1..q_n reach for the target.

Differential inverse kinematics on pinocchio: a damped least-squares step of the
end-effector (camera frame) position error through the arm's Jacobian, with the
joint limits as a barrier (a joint near its limit is not pushed further), plus
a small pull toward the neutral posture in the null space so the arm keeps its
aspect as far as possible. The base stays to the attraction and repulsion
agents. The request is in units of Δ_or (the master clips it to one Δ_or step).
"""

from __future__ import annotations

import numpy as np

from ardoise.agents.base import Contribution, Snapshot
from ardoise.agents.geometry import joint_request, joints_of
from ardoise.bus import keys
from ardoise.errors import InvalidParameter
from ardoise.sim.models import build


class RobotIK:
    reads = (keys.SCENE, keys.JOINTS, keys.CONTROL)

    def __init__(
        self,
        body: str = "robot",
        model: str = "mobile_manipulator",
        frame: str = "camera",
        damping: float = 1e-2,
        posture_gain: float = 0.05,
        limit_margin_rad: float = 0.05,
    ) -> None:
        if damping <= 0 or posture_gain < 0 or limit_margin_rad < 0:
            raise InvalidParameter(f"damping must be > 0, posture_gain and limit_margin_rad >= 0, got {damping}, {posture_gain}, {limit_margin_rad}")
        self.body, self.frame, self.damping, self.posture_gain, self.margin = body, frame, damping, posture_gain, limit_margin_rad
        self.model = build(model)
        self.arm = self.model.arm_index
        self.names = self.model.names[self.arm]
        self.neutral = self.model.neutral()[self.arm]
        self.writes = (keys.JOINT_MOTION(body),)

    def error(self, q: np.ndarray, target: np.ndarray) -> np.ndarray:
        """Target minus the frame's position [m]."""
        return target - self.model.frame_pose(q, self.frame).position

    def step(self, snapshot: Snapshot) -> Contribution:
        q = joints_of(snapshot, self.body)
        if q is None:
            return Contribution()
        target = np.asarray(snapshot[keys.SCENE].target.pose.position, float)
        e = self.error(q, target)
        j = self.model.frame_jacobian(q, self.frame)[:3, self.arm]
        jjt = j @ j.T + self.damping * np.eye(3)
        dq = j.T @ np.linalg.solve(jjt, e)
        null = np.eye(len(dq)) - j.T @ np.linalg.solve(jjt, j)  # damped null-space projector
        dq += null @ (self.posture_gain * (self.neutral - q[self.arm]))
        qa = q[self.arm]
        lower, upper = self.model.lower[self.arm] + self.margin, self.model.upper[self.arm] - self.margin
        dq[(qa >= upper) & (dq > 0)] = 0.0  # the barrier: never push a joint past its limit
        dq[(qa <= lower) & (dq < 0)] = 0.0
        return joint_request(self.body, self.names, dq, snapshot.delta_or)
