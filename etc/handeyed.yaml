# handeyed configuration: the simulation default.
#
# Until the simulated robot lands, the default hardware is mock_hardware:
# the paper's arm (J1-J3) and pan/tilt head with their Table I ranges
# converted to radians about the middle of each range (0.35 deg per unit),
# held still by the hold behaviour.

daemon:
  # Empty: <prefix>/lib/handeye/plugins next to the handeyed binary.
  plugin_path: []
  state_dir: /var/lib/handeye
  transition_timeout_s: 5.0
  stats_period_s: 10.0

executive:
  period_s: 0.001     # 1 kHz base rate
  priority: 80        # SCHED_FIFO when permitted; 0 for SCHED_OTHER
  cpu: 1              # pin the RT thread; -1 for none
  lock_memory: true

components:
  - name: arm
    plugin: mock_hardware
    kind: hardware
    params:
      joints:       [J1, J2, J3]
      # Table I: J1 430-535, J2 430-674, J3 372-808 units.
      min_position: [-0.3207, -0.7453, -1.3317]
      max_position: [ 0.3207,  0.7453,  1.3317]
      max_velocity: [ 1.0,     1.0,     1.0]
  - name: head
    plugin: mock_hardware
    kind: hardware
    params:
      joints:       [pan, tilt]
      # Table I: Pan 453-616, Tilt 651-698 units.
      min_position: [-0.4979, -0.1436]
      max_position: [ 0.4979,  0.1436]
      max_velocity: [ 2.0,     2.0]
  - name: hold
    plugin: hold
    kind: behaviour
    every: 1
