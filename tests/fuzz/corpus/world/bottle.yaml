# The Stop-to-Fixate world (paper A Fig. 12): the table, the orange ball and a glass
# bottle between the arm and the ball. The camera cannot see it; the touch
# sensor can feel it.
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
    position: [0.34, 0.10, 0.02]
    colour: [255, 115, 0]
    visible: true
    solid: true
  - name: bottle
    shape: cylinder
    radius: 0.035
    height: 0.22
    position: [0.27, 0.05, 0.11]
    colour: [230, 240, 240]
    visible: false
    solid: true
