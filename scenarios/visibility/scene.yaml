# Visual check of an element in the bay above an aircraft trap (paper, section 3.3, Figure 9).
# The belly skin is 1.95 m above the floor with a 0.5 m x 0.5 m trap open in it; the element
# (a valve) is in the bay above; a hydraulic pipe runs across the bay between the trap and the
# element, so the element cannot be seen from where the manikin comes (-x): it must find a
# place and a head posture, within the ergonomic limits, from which the eye sees it.
name: visibility
leader: manikin
bodies:
  - {name: skin_front, shape: {type: box, size: [1.5, 2.0, 0.04]}, position: [-1.0, 0.0, 1.97]}
  - {name: skin_back,  shape: {type: box, size: [1.5, 2.0, 0.04]}, position: [1.0, 0.0, 1.97]}
  - {name: skin_left,  shape: {type: box, size: [0.5, 0.75, 0.04]}, position: [0.0, 0.625, 1.97]}
  - {name: skin_right, shape: {type: box, size: [0.5, 0.75, 0.04]}, position: [0.0, -0.625, 1.97]}
  - {name: bay_ceiling, shape: {type: box, size: [2.0, 2.0, 0.04]}, position: [0.0, 0.0, 2.42]}
  - {name: valve, shape: {type: box, size: [0.08, 0.08, 0.12]}, position: [0.12, 0.0, 2.34]}
  - name: pipe
    shape: {type: cylinder, radius: 0.035, length: 1.2}
    position: [0.0, 0.0, 2.14]
    rpy: [90, 0, 0]
  - name: manikin
    shape: {type: articulated, model: manikin}
    position: [-1.6, -0.4, 0.0]
    rpy: [0, 0, 10]
    static: false
target:
  position: [0.12, 0.0, 2.28]    # the valve's lower face
  goal: sight
  tolerance_rad: 0.05             # the vision axis within 3 degrees of the element
start_jitter:
  position_m: [0.2, 0.3, 0.0]
  yaw_deg: 20
