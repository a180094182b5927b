# Scenario (b) of section 4.4: reaching and leaning on a table (Figure 18), `ardoise run table`.
#
#   device mocap (Vicon.c3d, vicon_reach.yaml) ──device/mocap/frame──▶ sim: latched as input/mocap/frame
#   sim (physics: 42-DOF manikin, 1 kHz steps) ──world/joints, world/physics, world/feasibility──▶ recorder
#
# The hand's target goes below the table top: the contact holds the hand on it (no penetration),
# and the feasibility check says, with the error and the tick, that the hand cannot follow there.
run: table
mode: lockstep
tick_hz: 100
max_ticks: 580
stop_on_goal: false
scene: scene.yaml
devices:
  - {name: mocap, kind: c3d, file: ../../../shared/data/mocap/Vicon.c3d, mapping: vicon_reach.yaml}
physics:
  body: manikin
  order: 1
  scheme: euler
  dt_s: 0.001
  B_a: {base: 100.0, joints: 1.0}
  device: mocap
  retarget: relative
  scale: 0.5
  posture: {right_shoulder_Z: 17.2, right_elbow_Z: 72.8}
  control_points:
    - {frame: right_hand, point: right_wrist, K: [400, 40], B_c: [20, 2], orientation: hold}
    - {frame: pelvis, point: pelvis, K: [1000, 100], B_c: [100, 10], orientation: hold}
    - {frame: left_hand, K: [100, 10], B_c: [10, 1]}
    - {frame: left_foot, K: [1000, 100], B_c: [100, 10]}
    - {frame: right_foot, K: [1000, 100], B_c: [100, 10]}
  contacts: {obstacles: [table, floor], activation_m: 0.02}
  feasibility: {tolerance_m: 0.05, horizon_s: 0.5}
record: {enabled: true}
