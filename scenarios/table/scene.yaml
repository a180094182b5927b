# Reaching and leaning on a table (paper, section 4.4, Figure 18). A work table, its top 0.90 m
# above the floor, stands in front of the physical manikin; the actor's right wrist (a real Vicon
# recording) reaches down onto it, pushes on it, and comes back. The hand must never enter it.
name: table
leader: manikin
bodies:
  - {name: floor, shape: {type: box, size: [4.0, 4.0, 0.1]}, position: [0.0, 0.0, -0.05]}
  - {name: table, shape: {type: box, size: [0.7, 1.0, 0.05]}, position: [0.65, -0.1, 0.875]}
  - name: manikin
    shape: {type: articulated, model: humanoid}
    position: [0.0, 0.0, 0.0]
    static: false
target: {position: [0.55, -0.35, 0.945], tolerance_m: 0.05, tolerance_rad: .inf, frame: right_hand}
