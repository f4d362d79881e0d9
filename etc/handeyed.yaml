# handeyed configuration: the simulation default.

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
  time_scale: 1.0     # executive time against wall time (simulation: >1 faster, 0 free-running)

components:
  # The paper's platform, simulated (paper A Figs. 1-2, Table I): arm J1-J3,
  # pan/tilt head, touch sensor, gripper and the stereo camera, in
  # worlds/default.yaml (relative to this file). See plugins/hardware/sim.
  - name: robot
    plugin: sim
    kind: hardware
    params:
      world: worlds/default.yaml
      seed: 1
      ball_in_gripper: true
  - name: hold
    plugin: hold
    kind: behaviour
    every: 1
