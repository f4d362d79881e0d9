# The detour world: the table, and the obstacles the experiment's detour
# trials draw from (`handeye experiment --only detour`). Each trial takes one
# of the invisible solids, scales its size by 0.7-1.3 and puts it on the
# hand's straight path to a reachable target: the post standing on the table
# when it is tall enough to reach the path, the rest hanging where the path
# is. The camera does not see them; the touch sensor and the joints feel
# them. The arm's reach (Table I's limits) is small: they are too.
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
  - name: post
    shape: cylinder
    radius: 0.015
    height: 0.20
    position: [0.25, 0.0, 0.10]
    visible: false
    solid: true
  - name: block
    shape: box
    size: [0.04, 0.04, 0.04]
    position: [0.25, 0.0, 0.2]
    visible: false
    solid: true
  - name: ball
    shape: sphere
    radius: 0.02
    position: [0.25, 0.0, 0.2]
    visible: false
    solid: true
