# An oxygen bottle (Ø 0.2 m, 0.6 m long) passed through a 0.4 m x 0.4 m trap
# in a panel (x = 0) to its mounting place behind it.
# `ardoise run trap --seed N` (N != 0) draws the bottle's start within
# `start_jitter`; it stays in front of the panel (centre x in [-0.9, -0.7]).
name: trap
leader: bottle
bodies:
  - {name: panel_left,   shape: {type: box, size: [0.05, 0.8, 2.0]}, position: [0.0, -0.6, 1.0]}
  - {name: panel_right,  shape: {type: box, size: [0.05, 0.8, 2.0]}, position: [0.0, 0.6, 1.0]}
  - {name: panel_bottom, shape: {type: box, size: [0.05, 0.4, 0.8]}, position: [0.0, 0.0, 0.4]}
  - {name: panel_top,    shape: {type: box, size: [0.05, 0.4, 0.8]}, position: [0.0, 0.0, 1.6]}
  - name: bottle
    shape: {type: cylinder, radius: 0.1, length: 0.6}
    position: [-0.8, 0.45, 1.35]
    rpy: [0, 75, 15]
    static: false
target:
  position: [0.8, 0.0, 1.0]
  rpy: [0, 90, 0]
  tolerance_m: 0.02
  tolerance_rad: 0.1
start_jitter:
  position_m: [0.1, 0.15, 0.15]
  yaw_deg: 10
