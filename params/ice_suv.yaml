# Front-based ICE SUV with a 6-speed automatic and an electro-hydraulic rear coupling, like the
# test vehicle of seed 000 (which gives no numbers). Every value below is an ASSUMPTION chosen to be
# typical of a 1.9 t mid-size SUV with a 2.4 L petrol engine (about 140 kW, 240 N*m); sources of the
# typical ranges: Gillespie (1992), Reimpell (2001), manufacturers' data of comparable vehicles.
/**:
  ros__parameters:
    vehicle:
      name: ice_suv
      powertrain_type: ice
      body:
        mass: 1900.0              # kg, kerb + driver + instrumentation
        yaw_inertia: 3400.0       # kg m^2, ~ m * (0.47 L)^2 * 1.1 typical for SUVs
        wheelbase: 2.70           # m
        cg_to_front_axle: 1.134   # m, 58 % front weight (front-based transverse engine)
        cg_height: 0.65           # m, SUV
        track_front: 1.62         # m
        track_rear: 1.62          # m
        roll_stiffness_share_front: 0.55
      wheels:
        radius: 0.36              # m, 235/60 R18 rolling radius
        inertia: 1.5              # kg m^2, wheel + tire + disc
        brake_torque_max_front: 2500.0  # N m per wheel
        brake_torque_max_rear: 1500.0   # N m per wheel
      tire:
        peak_friction: 1.0        # dry asphalt
        slip_at_peak: 0.12
        shape_factor: 1.6
        curvature_factor: 0.3
        cornering_stiffness_front: 140000.0  # N/rad per axle (~7.6 x axle load per rad)
        cornering_stiffness_rear: 130000.0   # N/rad per axle
        low_speed_damping_ratio: 0.7
      driveline:
        final_drive_ratio: 3.2
        diff_inertia_front: 0.10  # kg m^2 at the front carrier
        diff_inertia_rear: 0.20   # kg m^2 at the rear carrier, incl. propshaft reflected
      ice:
        engine:
          inertia: 0.20           # kg m^2, I_e incl. flywheel/flexplate and pump
          idle_speed: 78.0        # rad/s (745 rpm)
          max_speed: 680.0        # rad/s (6500 rpm)
          map_speed: [0.0, 80.0, 150.0, 250.0, 350.0, 450.0, 550.0, 650.0, 700.0]
          map_throttle: [0.0, 0.25, 0.5, 0.75, 1.0]
          idle_gain: 2.0          # N m per rad/s, idle governor below idle_speed (up to full load)
          map_torque: [-10.0, -12.0, -15.0, -20.0, -25.0, -30.0, -36.0, -42.0, -45.0,
                       22.5, 31.0, 38.8, 42.5, 41.2, 37.0, 29.2, 18.5, 11.2,
                       55.0, 74.0, 92.5, 105.0, 107.5, 104.0, 94.5, 79.0, 67.5,
                       87.5, 117.0, 146.2, 167.5, 173.8, 171.0, 159.8, 139.5, 123.8,
                       120.0, 160.0, 200.0, 230.0, 240.0, 238.0, 225.0, 200.0, 180.0]
        torque_converter:
          speed_ratio: [0.0, 0.2, 0.4, 0.6, 0.8, 0.9, 0.95, 1.0]
          capacity_factor: [16.0, 16.2, 16.8, 18.0, 22.0, 28.0, 38.0, 80.0]   # rad/s/sqrt(N m)
          torque_ratio: [2.1, 1.85, 1.6, 1.35, 1.1, 1.0, 1.0, 1.0]
          lockup_speed: 150.0     # rad/s turbine
          lockup_gear: 3
          lockup_ramp_time: 0.2   # s, lock-up capacity ramp 0 -> 2 x max engine torque (friction element)
          coupling_zone: 0.02     # SR width below 1 where the pump torque falls to 0 at SR = 1 (coupling point)
        transmission:
          gear_ratios: [4.65, 2.83, 1.84, 1.39, 1.0, 0.77]
          gear_inertias: [0.08, 0.07, 0.06, 0.05, 0.05, 0.05]
          gear_efficiencies: [0.93, 0.94, 0.95, 0.96, 0.97, 0.96]
          upshift_speed_low_throttle: [4.0, 7.5, 11.0, 15.0, 19.0]
          upshift_speed_full_throttle: [13.0, 22.0, 34.0, 45.0, 60.0]  # m/s; leaves the converter slip room below the rev limit (a 14 m/s 1->2 upshift grazed the engine's full-load limit in a wheelspin launch)
          downshift_hysteresis: 5.0   # m/s, downshift = upshift of the lower gear minus this, unless listed:
          # downshift_speed_low_throttle: [...]   # m/s, into gear i from i+1 at throttle 0 (optional)
          # downshift_speed_full_throttle: [...]  # m/s, into gear i from i+1 at throttle 1 (optional)
          min_time_between_shifts: 1.0  # s, from the end of a shift to the next (anti-hunting)
      coupling:
        outer_diameter: 0.14      # m
        inner_diameter: 0.10      # m
        piston_area: 0.004        # m^2
        n_surfaces: 16
        friction_coefficient: 0.12
        max_pressure: 4000000.0       # Pa (40 bar)
        rear_drive_ratio: 2.9     # pack on the propshaft ahead of the rear differential
    effects:
      aero_drag: {enabled: true, drag_coefficient: 0.36, frontal_area: 2.75, air_density: 1.2}
      rolling_resistance: {enabled: true, coefficient: 0.012}
      road_grade: {enabled: false}
      load_transfer: {enabled: true}
      tire_slip: {enabled: true}
      tire_lateral_saturation: {enabled: true, lateral_friction_scale: 1.0}
      tire_relaxation: {enabled: true, relaxation_length_long: 0.25, relaxation_length_lat: 0.5}
      hydraulic_lag: {enabled: true, time_constant: 0.06, dead_time: 0.02}
      clutch_return_spring: {enabled: true, preload_force: 1500.0}
      torque_converter: {enabled: true, capacity_scale: 1.0}
      driveline_compliance: {enabled: false}
      shift_dynamics: {enabled: true, shift_time: 0.4, torque_dip: 0.6}
