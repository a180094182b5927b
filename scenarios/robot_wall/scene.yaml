# Scenario (b): a mobile manipulator (a UR5 on a platform, a camera at its flange) drives to a
# wall and brings the camera to a point on it, 5 cm off the wall's face, in the slot between a
# shelf above and a pipe run along the wall below: its arm must keep clear of both.
# `ardoise run robot_wall --seed N` (N != 0) draws the start within `start_jitter`.
name: robot_wall
leader: robot
bodies:
  - {name: wall, shape: {type: box, size: [0.1, 4.0, 2.5]}, position: [3.0, 0.0, 1.25]}
  - {name: shelf, shape: {type: box, size: [0.4, 1.2, 0.03]}, position: [2.75, 0.0, 1.15]}
  - name: pipe
    shape: {type: cylinder, radius: 0.04, length: 3.0}
    position: [2.82, 0.0, 0.78]
    rpy: [90, 0, 0]
  - name: robot
    shape: {type: articulated, model: mobile_manipulator}
    position: [0.0, 0.0, 0.0]
    static: false
target:
  position: [2.9, 0.1, 0.98]     # 5 cm in front of the wall's face (x = 2.95)
  frame: camera                  # the camera frame's origin (the flange centre) must reach it
  tolerance_m: 0.005
  tolerance_rad: .inf            # any orientation of the camera
start_jitter:
  position_m: [0.3, 0.5, 0.0]
  yaw_deg: 20
