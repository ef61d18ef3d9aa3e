# CommonRoad vehicle parameter set 2 (BMW 320i, commonroad-vehicle-models 3.0.2) translated into the
# datasheet schema of params/ice_suv.yaml by truthsim/commonroad.py (translate(): the derivation of each
# field).  Lateral fields from the CommonRoad set; cornering stiffness per axle = dFy/dalpha at alpha = 0
# of its PAC2002 fit at the static axle load (-p_ky1 Fz, p_ky1 = -21.92); powertrain fields: ice_suv's.
# Generated: python -m truthsim.commonroad --write-vehicle
/**:
  ros__parameters:
    vehicle:
      name: commonroad_bmw320i
      powertrain_type: ice
      body: {mass: 1093.295233, yaw_inertia: 1791.59953, wheelbase: 2.578913, cg_to_front_axle: 1.156196, cg_height: 0.574869,
        track_front: 1.38684, track_rear: 1.36398, roll_stiffness_share_front: 0.515192}
      wheels: {radius: 0.344, inertia: 1.7, brake_torque_max_front: 2500.0, brake_torque_max_rear: 1500.0}
      tire: {peak_friction: 1.0489, slip_at_peak: 0.155019, shape_factor: 1.3507, curvature_factor: -0.007472, cornering_stiffness_front: 128279.025253,
        cornering_stiffness_rear: 106817.921347, low_speed_damping_ratio: 0.7}
      driveline: {final_drive_ratio: 3.2, diff_inertia_front: 0.1, diff_inertia_rear: 0.2}
      ice:
        engine:
          inertia: 0.2
          idle_speed: 78.0
          max_speed: 680.0
          map_speed: [0.0, 80.0, 150.0, 250.0, 350.0, 450.0, 550.0, 650.0, 700.0]
          map_throttle: [0.0, 0.25, 0.5, 0.75, 1.0]
          idle_gain: 2.0
          map_torque: [-10.0, -12.0, -15.0, -20.0, -25.0, -30.0, -36.0, -42.0, -45.0, 22.5, 31.0, 38.8, 42.5, 41.2,
            37.0, 29.2, 18.5, 11.2, 55.0, 74.0, 92.5, 105.0, 107.5, 104.0, 94.5, 79.0, 67.5, 87.5, 117.0, 146.2,
            167.5, 173.8, 171.0, 159.8, 139.5, 123.8, 120.0, 160.0, 200.0, 230.0, 240.0, 238.0, 225.0, 200.0, 180.0]
        torque_converter:
          speed_ratio: [0.0, 0.2, 0.4, 0.6, 0.8, 0.9, 0.95, 1.0]
          capacity_factor: [16.0, 16.2, 16.8, 18.0, 22.0, 28.0, 38.0, 80.0]
          torque_ratio: [2.1, 1.85, 1.6, 1.35, 1.1, 1.0, 1.0, 1.0]
          lockup_speed: 150.0
          lockup_gear: 3
          lockup_ramp_time: 0.2
          coupling_zone: 0.02
        transmission:
          gear_ratios: [4.65, 2.83, 1.84, 1.39, 1.0, 0.77]
          gear_inertias: [0.08, 0.07, 0.06, 0.05, 0.05, 0.05]
          gear_efficiencies: [0.93, 0.94, 0.95, 0.96, 0.97, 0.96]
          upshift_speed_low_throttle: [4.0, 7.5, 11.0, 15.0, 19.0]
          upshift_speed_full_throttle: [13.0, 22.0, 34.0, 45.0, 60.0]
          downshift_hysteresis: 5.0
          min_time_between_shifts: 1.0
      coupling: {outer_diameter: 0.14, inner_diameter: 0.1, piston_area: 0.004, n_surfaces: 16, friction_coefficient: 0.12,
        max_pressure: 4000000.0, rear_drive_ratio: 2.9}
    effects:
      aero_drag: {enabled: false}
      rolling_resistance: {enabled: false}
      road_grade: {enabled: false}
      load_transfer: {enabled: true}
      tire_slip: {enabled: true}
      tire_lateral_saturation: {enabled: true, lateral_friction_scale: 1.0}
      tire_relaxation: {enabled: false}
      hydraulic_lag: {enabled: true, time_constant: 0.06, dead_time: 0.02}
      clutch_return_spring: {enabled: true, preload_force: 1500.0}
      torque_converter: {enabled: true, capacity_scale: 1.0}
      driveline_compliance: {enabled: false}
      shift_dynamics: {enabled: true, shift_time: 0.4, torque_dip: 0.6}
