# Vicon.c3d (ezc3d sample): the box ("boite") held by subject Daphnee.
# Positions are already Z-up in millimetres; read_c3d converts them to metres.
kind: markers
scale: 1.0
offset: [0, 0, 0]        # [m]
axes: [x, y, z]
control_points:
  box: {markers: ["boite:gauche_ext", "boite:droite_ext", "boite:avant_gauche", "boite:arriere_droit"]}
  right_wrist: {markers: ["Daphnee:STYLr", "Daphnee:STYLu"]}
