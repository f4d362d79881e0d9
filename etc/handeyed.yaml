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

  # Paper A's eye (Fig. 4) with thesis B's colour salience, on the robot's
  # camera: the orange ball is salient in the red channel.
  - name: eye
    plugin: eye
    kind: vision
    depends_on: [robot]
    params:
      colours: [red]
      threshold: 0.25
      min_area: 20
      # A map learned by `handeye calibrate-saccades` (state_dir/eye.saccades)
      # replaces the innate one; `innate` keeps the innate map always.
      saccade_map: learned

  # Paper A's two networks (Fig. 3), both LWPR with Table II's parameters.
  # Swap a learner by changing `plugin` (and its params), e.g. to issgpr.
  # Models live in daemon.state_dir as <name>.model (or `model:`). Each
  # sample is learned as it comes, beyond the paper (`online: false` only
  # stores it, for `handeye train`). `replay: N` (online) follows each new
  # sample with N updates on earlier online ones, so that what is learned
  # while reaching weighs against a model trained offline over many passes.
  - name: forward
    plugin: lwpr
    kind: learner
    inputs: [x, y, z, pan, tilt]   # the target in gaze space and the head
    outputs: [j1, j2, j3]          # the arm joints
    # Table II, except the normalisation: Table II's 1 is for the paper's
    # units (mm, pulse widths); in SI units init_D 50 would make one field
    # span all of gaze space. Each input is divided by its range over
    # babbled data (tools/run-experiment's), so init_D 50 is a field about
    # 0.14 of each range wide.
    params:
      diag_only: true
      meta: false
      meta_rate: 250
      penalty: 1.0e-6
      init_alpha: 250
      norm_in: [0.30, 0.40, 0.25, 0.46, 0.30]   # x y z (m), pan tilt (rad)
      norm_out: [0.51, 1.18, 2.08]              # j1 j2 j3 (rad)
      init_D: 50
      w_gen: 0.2
      w_prune: 1
      init_lambda: 0.999
      final_lambda: 0.99999
      tau_lambda: 0.9999
      init_S2: 1.0e-10
      add_threshold: 0.5
      kernel: gaussian
      update_D: true
  - name: reverse
    plugin: lwpr
    kind: learner
    # The arm alone: visual space is the eye's frame with the head at home,
    # so the head changes nothing there (paper A also gives it the head;
    # learned from fixations alone, a network given the head only knows it
    # along the head's path at fixation, and mistakes the hand seen from
    # anywhere else).
    inputs: [j1, j2, j3]             # the arm
    outputs: [x, y, z]               # the hand in visual space
    params:
      diag_only: true
      meta: false
      meta_rate: 250
      penalty: 1.0e-6
      init_alpha: 250
      # 0.8 of each joint's range (the forward network's are the whole
      # range): init_D 50 over the whole range gave 31-34 fields and a
      # test error of 11-14 mm p90, where paper A has 50 fields; these give
      # 47-52 and 6-10 mm (the experiment, seeds 1-3).
      norm_in: [0.41, 0.94, 1.66]               # j1 j2 j3 (rad)
      norm_out: [0.30, 0.40, 0.25]              # x y z (m)
      init_D: 50
      w_gen: 0.2
      w_prune: 1
      init_lambda: 0.999
      final_lambda: 0.99999
      tau_lambda: 0.9999
      init_S2: 1.0e-10
      add_threshold: 0.5
      kernel: gaussian
      update_D: true

  # The behaviours: `hold` takes `handeye move` goals (a joint or a few,
  # minimum jerk at a safe speed); then (plugins/behaviour/coordination)
  # paper A's motor babbling, thesis B's reaching with closed-loop
  # correction, the gaze on its own (look, track), thesis B's explore (scan,
  # confirm -> reach) and grasp, and the Stop-to-Fixate reflex. One of them
  # owns the arm at a time. Targets persist between cycles, so no resting
  # behaviour is needed: an idle arm holds its last target.
  - name: hold
    plugin: hold
    kind: behaviour
  - name: babble
    plugin: babble
    kind: behaviour
    params:
      move_s: 1.0
      saccade_s: 0.3
      xi_threshold_m: 0.02    # paper A's 20 (mm of its depth camera's space)
  - name: reach
    plugin: reach
    kind: behaviour
    params:
      move_s: 2.0             # iCub's default reach time
      tolerance_m: 0.005
      # What the closed loop sees of the hand: ball (the salient ball in the
      # gripper) or flow (the eye's hand tracker, with `track_hand: true`
      # on the eye, for a gripper that carries nothing salient).
      hand: ball
      # Each view of the hand while reaching a sample for both networks.
      learn_while_reaching: false
      # A target whose nearest reachable point (the joint limits through the
      # reverse network) is farther than this fails at once, saying where
      # that point is (0: try every target).
      unreachable_m: 0.01
  - name: gaze
    plugin: gaze
    kind: behaviour
    params:
      saccade_s: 0.3
  - name: explore
    plugin: explore
    kind: behaviour
    params:
      sweep_s: 4.0            # one look from one side to the other
      sweeps: 3
  - name: grasp
    plugin: grasp
    kind: behaviour
    params:
      approach: [0.0, 0.0, 0.0]   # rad per joint from where the reach ended
      lift: [0.0, 0.2, 0.0]       # J2 raises the upper arm
  - name: stop_to_fixate
    plugin: stop_to_fixate
    kind: behaviour
    params:
      after_contact: abort    # or resume, wait

# DDS to remote clients (idl/handeye.idl): loopback by cyclonedds.xml beside
# this file. `handeyed --domain N` or HANDEYE_DDS_DOMAIN overrides the domain.
dds:
  enabled: true
  domain: 0
  partition: handeye
  config: cyclonedds.xml       # cyclonedds-lan.xml on a robot's network (README)
  joint_rate_hz: 100
  # The camera topic: the eye's view as JPEG, drawn on the vision thread only
  # while a reader is matched (handeye camera, handeye-view). 0: none.
  image_rate_hz: 5
  image_quality: 80
  # DDS Security: DIR from `handeye-security init DIR` (relative to this
  # file) and the daemon's identity in it (`handeye-security identity DIR
  # handeyed --role daemon`). Off when absent.
  # security: {dir: dds, identity: handeyed}
