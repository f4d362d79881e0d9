# The default world (paper A Fig. 1): the table in front of the arm's board
# and the orange target ball on it. Root frame: x forward from the board,
# y left, z up, origin on the table top under J1. Colours are RGB 0-255.
background: [205, 205, 210]
light_direction: [0.3, 0.2, -1.0]
ambient: 0.35
objects:
  - name: table
    shape: box
    size: [1.0, 1.0, 0.04]
    position: [0.30, 0.0, -0.02]
    colour: [120, 150, 110]
    visible: true
    solid: true
  - name: target_ball
    shape: sphere
    radius: 0.02
    position: [0.32, 0.05, 0.02]
    colour: [255, 115, 0]
    visible: true
    solid: true
