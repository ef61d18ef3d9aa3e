# Channel map of the 2017 Toyota RAV4 CAN bus (comma2k19 example segment), for
#   awd-sim import ../shared/realdata/comma2k19/rav4_2017_seg40.candump.log --channels params/channels/rav4_2017_can.yaml \
#       --dbc ../shared/realdata/comma2k19/dbc/toyota_2017.dbc --out out/rav4.csv
# It reproduces ../shared/realdata/comma2k19/rav4_2017_seg40_canonical.csv (to_canonical.py) to the CAN resolution;
# every assumption of to_canonical.py lives here, not in code. Format: docs/REAL_LOG.md.
version: 1
# Message layouts: toyota_2017.dbc (commaai/opendbc, given with --dbc) has KINEMATICS 0x24, STEER_ANGLE_SENSOR 0x25,
# WHEEL_SPEEDS 0xAA and ENGINE_RPM 0x1C4; GAS_PEDAL 0x2C1 and BRAKE_MODULE 0x224 are not in it, so this file's
# companion DBC holds the layouts to_canonical.py decodes them with (relative to this file).
dbc: [rav4_2017_extra.dbc]
can: {channel: can0}          # the log holds bus 0 (the car's powertrain bus) as interface can0
time_base:
  rate_hz: 50                 # to_canonical.py --rate default
  span: overlap               # to_canonical.py: from the latest first sample to the earliest last sample
  max_gap_s: 0.25             # the longest gap bridged; the longest gap between two frames here is 0.046 s (0x2C1)
  t0: first                   # t = 0 at the first grid point, as in the canonical CSV
signals:
  throttle:
    channel: GAS_PEDAL.GAS_PEDAL        # the driver's pedal only: 0 while the ACC drives the engine (t > 9 s)
    unit: "1"
  brake:
    channel: BRAKE_MODULE.BRAKE_PRESSED # a pressed flag 0/1, no pedal travel on this bus
    unit: "1"
    interpolation: previous             # to_canonical.py holds the previous value
  steer:
    expr: STEER_ANGLE_SENSOR.STEER_ANGLE + STEER_ANGLE_SENSOR.STEER_FRACTION
    unit: deg
    # road-wheel angle = steering-wheel angle / 16.88: openpilot's RAV4 steerRatio (selfdrive/car/toyota/interface.py,
    # whose comment says 14.5 is the end-to-end spec); an assumption, which `awd-sim calibrate` revisits (steer gain)
    scale: 1/16.88
  vx:
    # mean of the four wheel speeds (to_canonical.py; CAN SPEED 0xB4 over-reads by 2.1 %, GNSS/wheel mean = 1.009)
    expr: >-
      mean(WHEEL_SPEEDS.WHEEL_SPEED_FL, WHEEL_SPEEDS.WHEEL_SPEED_FR,
           WHEEL_SPEEDS.WHEEL_SPEED_RL, WHEEL_SPEEDS.WHEEL_SPEED_RR)
    unit: km/h
  ax:
    channel: KINEMATICS.ACCEL_X
    unit: m/s^2
    scale: -1     # ACCEL_X is positive when the car slows (vs d(vx)/dt: r 0.87, meta.json checks)
  ay:
    channel: KINEMATICS.ACCEL_Y
    unit: m/s^2
    scale: -1     # ACCEL_Y is positive to the right (vs vx * yaw_rate: r 0.85); REP-103 wants left
  yaw_rate:
    channel: KINEMATICS.YAW_RATE        # left positive already (vs -gyro_z of the EON IMU: r 0.97, slope 1.04)
    unit: deg/s
  # wheel spin speed [rad/s] = wheel speed [km/h] / rolling radius; 0.35 m is to_canonical.py's ASSUMED radius
  # (225/65 R17 is 0.36 m unloaded)
  wheel_speed_fl: {channel: WHEEL_SPEEDS.WHEEL_SPEED_FL, unit: km/h, scale: 1/(0.35 m)}
  wheel_speed_fr: {channel: WHEEL_SPEEDS.WHEEL_SPEED_FR, unit: km/h, scale: 1/(0.35 m)}
  wheel_speed_rl: {channel: WHEEL_SPEEDS.WHEEL_SPEED_RL, unit: km/h, scale: 1/(0.35 m)}
  wheel_speed_rr: {channel: WHEEL_SPEEDS.WHEEL_SPEED_RR, unit: km/h, scale: 1/(0.35 m)}
  engine_speed:
    channel: ENGINE_RPM.RPM
    unit: rpm
