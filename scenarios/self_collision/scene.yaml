# Double and self-collision (paper, section 4.4, Figure 17): nothing but the floor; the actor's
# hands cross through each other and are pulled into the chest, which the manikin cannot do.
name: self_collision
leader: manikin
bodies:
  - {name: floor, shape: {type: box, size: [4.0, 4.0, 0.1]}, position: [0.0, 0.0, -0.05]}
  - name: manikin
    shape: {type: articulated, model: humanoid}
    position: [0.0, 0.0, 0.0]
    static: false
target: {position: [0.45, 0.0, 1.15], tolerance_m: 0.05, tolerance_rad: .inf, frame: right_hand}
