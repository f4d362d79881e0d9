# handeyed configuration: paper A's platform on a Pololu Maestro (Mini
# Maestro 12 or larger): arm J1-J3 and the pan/tilt head on channels 0-4, the
# gripper on 5, the touch sensor on channel 6 configured as an input (Maestro
# Control Center: Channel Settings, mode Input). Limits are Table I's, in its pulse-width
# units (~0.35 deg each); us_per_unit and zero_pw are this arm's, found with
# `handeye move` (docs/servo-controllers.md says how). Until the stereo
# camera has its driver, the robot holds its joints and takes `move`-style
# goals from the behaviours configured below.
#
# Check without the device: handeyed --check-config etc/robot-maestro.yaml

daemon:
  plugin_path: []
  state_dir: /var/lib/handeye
  transition_timeout_s: 5.0
  stats_period_s: 10.0

executive:
  period_s: 0.001
  priority: 80
  cpu: 1
  lock_memory: true
  time_scale: 1.0

components:
  - name: robot
    plugin: maestro
    kind: hardware
    params:
      # A stable name (udev: /dev/serial/by-id/usb-FTDI_..., or the rule in
      # docs/servo-controllers.md, which makes /dev/handeye-arm).
      device: /dev/handeye-arm
      # The command port (the first of its two): USB, so the baud is nominal.
      protocol: compact     # or pololu (device_number: 12), for a daisy chain
      crc: false            # true when "Serial mode: CRC" is set on the device
      multi_target: true    # Mini Maestro: one 0x9F packet for channels 0-4
      rate_hz: 50           # the device thread: one group move and one position query a cycle
      on_fault: hold        # hold: the servos keep their last target; off: pulses off
      reconnect_s: 2.0      # after an unplug, retry by itself (doubling to 16 s); 0: SIGHUP only
      joints:
        - {name: J1,   channel: 0, role: arm,       min_pw: 430, max_pw: 535, zero_pw: 482.5,
           us_per_unit: 2.5, rad_per_unit: 0.0061087, speed_limit: 1.0}
        - {name: J2,   channel: 1, role: arm,       min_pw: 430, max_pw: 674, zero_pw: 458.6,
           us_per_unit: 2.5, rad_per_unit: 0.0061087, speed_limit: 1.0}
        - {name: J3,   channel: 2, role: arm,       min_pw: 372, max_pw: 808, zero_pw: 808,
           us_per_unit: 2.5, rad_per_unit: 0.0061087, speed_limit: 1.0}
        - {name: pan,  channel: 3, role: head_pan,  min_pw: 453, max_pw: 616, zero_pw: 534.5,
           us_per_unit: 2.5, rad_per_unit: 0.0061087, speed_limit: 1.5}
        - {name: tilt, channel: 4, role: head_tilt, min_pw: 651, max_pw: 698, zero_pw: 540,
           us_per_unit: 2.5, rad_per_unit: 0.0061087, speed_limit: 1.5}
      gripper: {channel: 5, open_pw: 500, closed_pw: 700, us_per_unit: 2.5}
      touch: {input: 6, threshold: 512, invert: true}  # microswitch to ground, pulled up: reads low when touched

  # Holds every joint where it was when activated: the safe resting
  # behaviour, and what a goal returns the arm to.
  - name: hold
    plugin: hold
    kind: behaviour
