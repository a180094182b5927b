# CMU motion capture database, cgspeed BVH conversion (e.g. 131_01.bvh).
# The skeleton is Y-up in CMU units; this maps it to a Z-up manikin in metres.
# Joint names are those of the file: the hands are `lhand` / `rhand` (below
# LeftWrist / RightWrist) and the feet are `LeftAnkle` / `RightAnkle`.
kind: joints
scale: 0.056444          # CMU units to metres: (1 / 0.45) in × 0.0254 m/in
offset: [0, 0, 0]        # [m]
axes: [x, -z, y]         # Y-up into Z-up (a rotation: det = +1)
control_points:
  pelvis: {joint: Hips}
  head: {joint: Head}
  left_hand: {joint: lhand}
  right_hand: {joint: rhand}
  left_foot: {joint: LeftAnkle}
  right_foot: {joint: RightAnkle}
