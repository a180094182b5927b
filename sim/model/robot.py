"""The mobile manipulator of the visibility planner (paper, section 3), on pinocchio.

Built on :class:`~ardoise.sim.model.kinematics.KinematicBody` (``kinematics.py``).

A box platform, ``q = (x, y, θ[, z], q_1..q_6)``, carries a UR5 (example-robot-data's
``ur_description/urdf/ur5_robot.urdf``, with its URDF joint limits) upright on its
top; at ``q_arm = 0`` the arm reaches forward (world +x at θ = 0).

Frames added:

- ``platform``: on the floor under the platform centre, x right, y forward, z up;
- ``camera``: origin at ``tool0`` (the flange centre, 8.23 cm past the wrist-3
  axis), +y along the flange normal (``tool0``'s +z, wrist_3_link's +y): that is
  the optical axis y_s. In wrist_3_link its rotation is ``diag(-1, 1, -1)``, so at
  the neutral posture the camera frame is x right, y forward, z up, like the eye.

The wrist joints (wrist_1, wrist_2, wrist_3) orient the camera, as the head joint
orients the manikin's eyes. ``wrist_2``'s axis is vertical at neutral, pointing down.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ardoise.errors import InvalidParameter
from ardoise.sim.model.kinematics import (  # noqa: F401 - re-exported for callers of the robot module
    FloatArray,
    FrameNotFound,
    KinematicBody,
    Part,
    RobotDataNotFound,
    Sight,
    add_frame,
    box,
    capsule,
    load_urdf,
    planar_base,
    robots_dir,
)

UR5_URDF = "ur_description/urdf/ur5_robot.urdf"
ARM_JOINTS = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint")
# Upper arm vertical, forearm horizontal forward, camera looking forward [rad].
ARM_NEUTRAL = (0.0, -math.pi / 2, math.pi / 2, 0.0, math.pi / 2, 0.0)
CAMERA_IN_WRIST3 = pin.SE3(np.diag([-1.0, 1.0, -1.0]), np.array([0.0, 0.0823, 0.0]))


class MobileManipulator(KinematicBody):
    """A UR5 on a box platform with a camera at the flange.

    ``platform_size_m`` is (length along forward, width, height) [m]; the arm's base
    is on the platform's top at ``mount_xy_m`` (forward, left) from its centre.
    """

    def __init__(
        self,
        platform_size_m: tuple[float, float, float] = (0.6, 0.5, 0.4),
        mount_xy_m: tuple[float, float] = (0.1, 0.0),
        z_limits_m: tuple[float, float] | None = None,
    ) -> None:
        length, width, height = (float(v) for v in platform_size_m)
        if min(length, width, height) <= 0.0:
            raise InvalidParameter(f"platform_size_m must be three positive lengths [m], got {platform_size_m}")
        if abs(mount_xy_m[0]) > length / 2 or abs(mount_xy_m[1]) > width / 2:
            raise InvalidParameter(f"mount_xy_m {mount_xy_m} is off the platform's top ({length} x {width} m)")
        arm = load_urdf(UR5_URDF)
        base, mount = planar_base("base", z_limits_m)
        model = pin.appendModel(base, arm, mount, pin.SE3(np.eye(3), np.array([mount_xy_m[0], mount_xy_m[1], height])))
        n = 3 if z_limits_m is None else 4
        first = model.joints[model.getJointId(ARM_JOINTS[0])].idx_q
        self._arm_index = slice(first, first + 6)
        add_frame(model, "platform", model.frames[mount].name, pin.SE3(pin.utils.rotate("z", -math.pi / 2), np.zeros(3)))
        add_frame(model, "camera", "wrist_3_link", CAMERA_IN_WRIST3)
        self.platform_size_m = (length, width, height)
        neutral = np.zeros(model.nq)
        neutral[self._arm_index] = ARM_NEUTRAL
        super().__init__(model, slice(0, n), "camera", self._skin(arm, (width, length, height)), neutral)

    @staticmethod
    def _skin(arm: pin.Model, platform_xyz: tuple[float, float, float]) -> list[Part]:
        """The platform box and one capsule per arm link, sized from the UR5's link lengths
        and its collision meshes (radii), in each link's URDF axes."""
        upper = arm.jointPlacements[arm.getJointId("elbow_joint")].translation[2]  # 0.425 m
        fore = arm.jointPlacements[arm.getJointId("wrist_1_joint")].translation[2]  # 0.39225 m
        return [
            box("platform", platform_xyz, (0.0, 0.0, platform_xyz[2] / 2)),
            capsule("shoulder_link", (0.0, 0.0, 0.0), (0.0, 0.006, 0.0), 0.065),
            capsule("upper_arm_link", (0.0, 0.0, 0.0), (0.0, 0.0, upper), 0.06),
            capsule("forearm_link", (0.0, 0.0, 0.0), (0.0, 0.0, fore), 0.058),
            capsule("wrist_1_link", (0.0, 0.09, -0.015), (0.0, 0.09, 0.005), 0.043),
            capsule("wrist_2_link", (0.0, -0.015, 0.09), (0.0, 0.005, 0.09), 0.043),
            capsule("wrist_3_link", (0.0, 0.043, 0.0), (0.0, 0.045, 0.0), 0.038),
        ]

    @property
    def base_index(self) -> slice:
        """Slice of ``q`` holding (x [m], y [m], θ [rad][, z [m]]) of the platform."""
        return self._base_index

    trunk_index = base_index  # the same role as the manikin's trunk

    @property
    def arm_index(self) -> slice:
        """Slice of ``q`` holding the six UR5 joints q_1..q_6 [rad]."""
        return self._arm_index

    @property
    def wrist_index(self) -> slice:
        """Slice of ``q`` holding (wrist_1, wrist_2, wrist_3) [rad], which orient the camera."""
        return slice(self._arm_index.start + 3, self._arm_index.stop)

    head_index = wrist_index  # the same role as the manikin's head joint

    @property
    def view_turning(self) -> tuple[int, int]:
        """The coordinates that turn the camera's view: wrist_1 (tilt) and wrist_2 (pan);
        wrist_3 spins about the optical axis."""
        return self._arm_index.start + 3, self._arm_index.start + 4

    def camera(self, q: ArrayLike) -> Sight:
        """The camera centre and its unit optical axis y_s, in the world."""
        return self.sight(q)
