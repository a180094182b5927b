# Drilling a hole in a wall (paper, section 4.4, Figures 14-16). The wall's face is at x = 0.90 m;
# the hole is to be drilled straight along +x at the height and side of the drill's start. The
# physical manikin holds the drill in its right hand and a hand light in its left.
name: drilling
leader: manikin
bodies:
  - {name: floor, shape: {type: box, size: [4.0, 4.0, 0.1]}, position: [0.0, 0.0, -0.05]}
  - {name: wall, shape: {type: box, size: [0.1, 2.0, 2.4]}, position: [0.95, 0.0, 1.2]}
  - name: manikin
    shape: {type: articulated, model: humanoid}
    position: [0.0, 0.0, 0.0]
    static: false
target: {position: [0.607, -0.21, 1.116], rpy: [0, 90, 0], tolerance_m: 0.02, tolerance_rad: .inf, frame: drill}
# The passive virtual guides (sim/physics/guides.py), switchable at run time; the drill and the lamp are
# the tools of the launch file's physics section.
guides:
  - {name: drill_axis, kind: prismatic, frame: drill, axis: [1, 0, 0], tool_axis: [0, 0, 1], stiffness: [2000, 200], damping: [200, 20]}
  - {name: lamp_spot, kind: orientation, frame: lamp, spot: [0.90, -0.21, 1.116], lamp_axis: [0, 0, 1], stiffness: 200, damping: 20}
