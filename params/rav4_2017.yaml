# 2017 Toyota RAV4 (XA40), 2.5 L petrol (2AR-FE), 6-speed automatic, front-driven: the car of the comma2k19
# example log (../shared/realdata/comma2k19/). A DOCUMENTED-ASSUMPTION vehicle: geometry, mass, tyre size and
# engine figures are public datasheet values (Toyota 2017 RAV4 specifications, rounded; openpilot's RAV4 car
# params for comparison: wheelbase 2.65 m, mass 3650 lb + 136 kg, steer ratio 16.88); everything a datasheet does
# not give (inertias, CG height, tyre stiffness, maps) is an ASSUMPTION typical of a 1.6 t compact SUV, marked
# so. This is the UNCALIBRATED vehicle; `awd-sim calibrate` (docs/REAL_LOG.md) fits the lateral parameters.
# Steering: the vehicle's steer input is the ROAD-WHEEL angle [rad]; the log's converter already divides the
# steering-wheel angle by 16.88 (openpilot steerRatio; Toyota's end-to-end figure is ~14.5), so no ratio here.
/**:
  ros__parameters:
    vehicle:
      name: rav4_2017
      powertrain_type: ice
      body:
        mass: 1600.0              # kg, datasheet kerb ~1530-1570 kg (FWD/AWD trims) + driver; assumption within that
        yaw_inertia: 2750.0       # kg m^2, ASSUMPTION: m * (0.47 L)^2 * 1.1 (as ice_suv)
        wheelbase: 2.66           # m, datasheet 104.7 in
        cg_to_front_axle: 1.064   # m, ASSUMPTION: 60 % front weight (transverse engine, FWD)
        cg_height: 0.62           # m, ASSUMPTION: compact SUV
        track_front: 1.57         # m, datasheet ~61.4-61.8 in (brief: ~1.6 m)
        track_rear: 1.57          # m, datasheet ~61.8 in
        roll_stiffness_share_front: 0.55  # ASSUMPTION
      wheels:
        radius: 0.35              # m, 225/65 R17: unloaded 0.362 m, x0.97 rolling; also the log converter's value
        inertia: 1.5              # kg m^2, ASSUMPTION: 17 in wheel + tyre + disc (as ice_suv)
        brake_torque_max_front: 2200.0  # N m per wheel, ASSUMPTION
        brake_torque_max_rear: 1200.0   # N m per wheel, ASSUMPTION
      tire:
        peak_friction: 1.0        # ASSUMPTION: dry asphalt (the log: California highway, dry)
        slip_at_peak: 0.12        # ASSUMPTION (as ice_suv)
        shape_factor: 1.6         # ASSUMPTION
        curvature_factor: 0.3     # ASSUMPTION
        cornering_stiffness_front: 120000.0  # N/rad per axle, ASSUMPTION: ~13 x front axle load per rad
        cornering_stiffness_rear: 110000.0   # N/rad per axle, ASSUMPTION: ~17.5 x rear axle load per rad
        low_speed_damping_ratio: 0.7         # ASSUMPTION
      driveline:
        final_drive_ratio: 3.70   # ASSUMPTION matching the log: engine/wheel speed 2.25 in 6th (0.608) -> 3.70
        diff_inertia_front: 0.10  # kg m^2, ASSUMPTION
        diff_inertia_rear: 0.20   # kg m^2, ASSUMPTION (coupling not engaged: front-driven)
      ice:
        engine:
          inertia: 0.20           # kg m^2, ASSUMPTION (as ice_suv; 0.18 fails the co-sim stability check at 10 ms)
          idle_speed: 78.0        # rad/s (745 rpm), ASSUMPTION
          max_speed: 680.0        # rad/s (6500 rpm), ASSUMPTION (redline)
          map_speed: [0.0, 80.0, 150.0, 250.0, 350.0, 450.0, 550.0, 650.0, 700.0]
          map_throttle: [0.0, 0.25, 0.5, 0.75, 1.0]
          # N m: ice_suv's map scaled by 0.971 to the datasheet peak 233 N m (172 lb-ft, 2AR-FE); shape ASSUMED
          map_torque: [-10.0, -12.0, -15.0, -20.0, -25.0, -30.0, -36.0, -42.0, -45.0,
                       21.8, 30.1, 37.7, 41.3, 40.0, 35.9, 28.4, 18.0, 10.9,
                       53.4, 71.9, 89.8, 102.0, 104.4, 101.0, 91.8, 76.7, 65.5,
                       85.0, 113.6, 142.0, 162.6, 168.8, 166.0, 155.2, 135.5, 120.2,
                       116.5, 155.4, 194.2, 223.3, 233.0, 231.1, 218.5, 194.2, 174.8]
        torque_converter:         # ASSUMPTION: as ice_suv
          speed_ratio: [0.0, 0.2, 0.4, 0.6, 0.8, 0.9, 0.95, 1.0]
          capacity_factor: [16.0, 16.2, 16.8, 18.0, 22.0, 28.0, 38.0, 80.0]   # rad/s/sqrt(N m)
          torque_ratio: [2.1, 1.85, 1.6, 1.35, 1.1, 1.0, 1.0, 1.0]
          lockup_speed: 150.0     # rad/s turbine
          lockup_gear: 3
        transmission:
          gear_ratios: [3.30, 1.90, 1.42, 1.00, 0.713, 0.608]   # Aisin U760E 6-speed (public spec)
          gear_inertias: [0.08, 0.07, 0.06, 0.05, 0.05, 0.05]    # ASSUMPTION
          gear_efficiencies: [0.93, 0.94, 0.95, 0.96, 0.97, 0.96]  # ASSUMPTION
          upshift_speed_low_throttle: [4.0, 7.5, 11.0, 15.0, 19.0]  # m/s, ASSUMPTION (as ice_suv)
          upshift_speed_full_throttle: [14.0, 24.0, 37.0, 49.0, 60.0]  # m/s, ASSUMPTION
          downshift_hysteresis: 5.0  # m/s, ASSUMPTION
      coupling:                   # the loader needs one for an ICE vehicle; replayed at 0 Pa: front-driven
        outer_diameter: 0.14      # m, ASSUMPTION (as ice_suv)
        inner_diameter: 0.10      # m
        piston_area: 0.004        # m^2
        n_surfaces: 16
        friction_coefficient: 0.12
        max_pressure: 4000000.0   # Pa
        rear_drive_ratio: 2.9
    effects:
      aero_drag: {enabled: true, drag_coefficient: 0.35, frontal_area: 2.60, air_density: 1.2}  # ASSUMPTION, compact SUV
      rolling_resistance: {enabled: true, coefficient: 0.011}  # ASSUMPTION
      road_grade: {enabled: false}                             # unknown for the log (its ax carries the grade)
      load_transfer: {enabled: true}
      tire_slip: {enabled: true}
      tire_lateral_saturation: {enabled: true, lateral_friction_scale: 1.0}
      tire_relaxation: {enabled: true, relaxation_length_long: 0.25, relaxation_length_lat: 0.5}  # m, ASSUMPTION
      hydraulic_lag: {enabled: true, time_constant: 0.06, dead_time: 0.02}
      clutch_return_spring: {enabled: true, preload_force: 1500.0}
      torque_converter: {enabled: true, capacity_scale: 1.0}
      driveline_compliance: {enabled: false}
      shift_dynamics: {enabled: true, shift_time: 0.4, torque_dip: 0.6}
