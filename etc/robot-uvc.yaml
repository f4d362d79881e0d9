# handeyed configuration: paper A's platform on a Lynxmotion SSC-32 with a
# stereo pair of UVC cameras on its pan/tilt head. The arm is as in
# robot-ssc32.yaml; the cameras are a component of their own (uvc_stereo),
# which needs the calibration file of `handeye-calibrate stereo` and `head`
# (docs/cameras.md says how to make it).
#
# Check without the devices: handeyed --check-config etc/robot-uvc.yaml
# (it reads the calibration file, so it says so while there is none).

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
    plugin: ssc32
    kind: hardware
    params:
      # A stable name (udev: /dev/serial/by-id/usb-FTDI_..., or the rule in
      # docs/servo-controllers.md, which makes /dev/handeye-arm).
      device: /dev/handeye-arm
      baud: 115200          # the board's jumpers; 9600 carries at most ~14 Hz for 5 servos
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
      touch: {input: A}     # the microswitch at the hand, to ground with the pull-up

  # A stereo pair of UVC cameras on the head (docs/cameras.md): rectified
  # with the file handeye-calibrate writes, which also holds the pair's
  # mount on the head (handeye-calibrate head).
  - name: eyes
    plugin: uvc_stereo
    kind: hardware
    params:
      layout: pair              # or side_by_side: one device, both images in one frame (device: ...)
      left: /dev/v4l/by-id/usb-handeye-left-video-index0
      right: /dev/v4l/by-id/usb-handeye-right-video-index0
      width: 1024
      height: 768
      fps: 20
      format: MJPG              # or YUYV (uncompressed: mind the USB bandwidth of two cameras)
      calibration: /etc/handeye/stereo.yaml
      max_skew_ms: 10           # a pair further apart is dropped (and counted)
      stall_s: 1.0              # no frame for this long: the camera is failed, the eye blind
      reconnect_s: 2.0
      depth: none               # bm or sgbm: a 3-D image per frame (handeye-bench camera says the cost)

  - name: hold
    plugin: hold
    kind: behaviour

  # The eye sees through the pair; the head's angles at each frame come
  # from the servo controller's readings (the host matches them by time).
  - name: eye
    plugin: eye
    kind: vision
    depends_on: [eyes]
