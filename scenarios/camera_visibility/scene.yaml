# Scenario (d): the visual check of scenario (c) (scenarios/visibility) with the robot's camera:
# can the mobile manipulator see the valve in the bay above the aircraft trap? The bay's geometry
# is (c)'s, lowered by 0.75 m (belly skin 1.20 m above the floor instead of 1.95 m): the camera
# is at 0.82 m at the arm's neutral posture (the manikin's eye at about 1.6 m), so the bay keeps
# the same relation to the viewpoint as in (c) (0.3-0.4 m from the viewpoint up to the skin)
# without stretching the arm up through the trap. The pipe between the trap and the valve hides
# it from most of the -x side, where the robot comes from.
# `ardoise run camera_visibility --seed N` (N != 0) draws the start within `start_jitter`.
name: camera_visibility
leader: robot
bodies:
  - {name: skin_front, shape: {type: box, size: [1.5, 2.0, 0.04]}, position: [-1.0, 0.0, 1.22]}
  - {name: skin_back,  shape: {type: box, size: [1.5, 2.0, 0.04]}, position: [1.0, 0.0, 1.22]}
  - {name: skin_left,  shape: {type: box, size: [0.5, 0.75, 0.04]}, position: [0.0, 0.625, 1.22]}
  - {name: skin_right, shape: {type: box, size: [0.5, 0.75, 0.04]}, position: [0.0, -0.625, 1.22]}
  - {name: bay_ceiling, shape: {type: box, size: [2.0, 2.0, 0.04]}, position: [0.0, 0.0, 1.67]}
  - {name: valve, shape: {type: box, size: [0.08, 0.08, 0.12]}, position: [0.12, 0.0, 1.59]}
  - name: pipe
    shape: {type: cylinder, radius: 0.035, length: 1.2}
    position: [0.0, 0.0, 1.39]
    rpy: [90, 0, 0]
  - name: robot
    shape: {type: articulated, model: mobile_manipulator}
    position: [-1.6, -0.4, 0.0]
    rpy: [0, 0, 10]
    static: false
target:
  position: [0.12, 0.0, 1.53]    # the valve's lower face
  goal: sight
  tolerance_rad: 0.05            # the optical axis within 3 degrees of the element
start_jitter:
  position_m: [0.2, 0.3, 0.0]
  yaw_deg: 20
