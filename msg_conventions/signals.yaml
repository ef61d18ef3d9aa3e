# awd_sim signal conventions: the single source of truth for canonical signal names,
# units, frames, and their mapping onto ROS 2 topics and message fields.
#
# Axes follow REP-103: x forward, y left, z up. Angles in rad, pressures in Pa, torques in N·m,
# speeds in m/s, rotational speeds in rad/s. Every message's header.stamp is the simulation time.
#
# kind:
#   time     - the time column of the table
#   input    - driver / controller inputs to the vehicle (measured in a test log)
#   output   - vehicle responses (measured in a test log, compared by the workbench)
#   exchange - co-simulation signals between nodes (not part of the time-series table, unless marked
#              `table: true`: a model output the recorder has and the table carries, never compared with a log)
#
# field syntax: "<message field path>" or "<array field>[<joint name>]" for sensor_msgs/JointState,
# or "yaw(orientation)" for the yaw angle of a geometry_msgs quaternion.
version: 1
frames:
  base_link: vehicle body frame at the centre of gravity (x forward, y left, z up)
  odom: ground-fixed frame, origin and heading at the start of the run
qos:
  lockstep: {reliability: reliable, durability: volatile, history: keep_all}
  clock: {reliability: reliable, durability: volatile, history: keep_last, depth: 1}
topics:
  /clock: {type: rosgraph_msgs/msg/Clock, qos: clock, publisher: chassis}
  /driver/command: {type: sensor_msgs/msg/JointState, qos: lockstep, publisher: driver, frame: base_link}
  /awd/pressure_cmd: {type: sensor_msgs/msg/FluidPressure, qos: lockstep, publisher: awd_controller, frame: base_link}
  /awd/pressure: {type: sensor_msgs/msg/FluidPressure, qos: lockstep, publisher: awd_module, frame: base_link}
  /awd/capacity: {type: sensor_msgs/msg/JointState, qos: lockstep, publisher: awd_module, frame: base_link}
  /awd/coupling: {type: sensor_msgs/msg/JointState, qos: lockstep, publisher: chassis, frame: base_link}
  /powertrain/state: {type: sensor_msgs/msg/JointState, qos: lockstep, publisher: powertrain, frame: base_link}
  /powertrain/axle_torque: {type: sensor_msgs/msg/JointState, qos: lockstep, publisher: powertrain, frame: base_link}
  /vehicle/twist: {type: geometry_msgs/msg/TwistStamped, qos: lockstep, publisher: chassis, frame: base_link}
  /vehicle/accel: {type: geometry_msgs/msg/AccelStamped, qos: lockstep, publisher: chassis, frame: base_link}
  /vehicle/pose: {type: geometry_msgs/msg/PoseStamped, qos: lockstep, publisher: chassis, frame: odom}
  /vehicle/wheels: {type: sensor_msgs/msg/JointState, qos: lockstep, publisher: chassis, frame: base_link}
  /vehicle/axle_torque: {type: sensor_msgs/msg/JointState, qos: lockstep, publisher: chassis, frame: base_link}
signals:
  t: {kind: time, unit: s, description: "simulation time since the start of the run", topic: /clock, field: clock}
  throttle: {kind: input, unit: "1", range: [0.0, 1.0], description: "accelerator pedal position, 0 released to 1 floored", topic: /driver/command, field: "position[throttle_pedal]"}
  brake: {kind: input, unit: "1", range: [0.0, 1.0], description: "brake pedal position, 0 released to 1 full braking torque", topic: /driver/command, field: "position[brake_pedal]"}
  steer: {kind: input, unit: rad, range: [-0.7, 0.7], description: "mean front road-wheel steering angle, positive to the left (REP-103)", topic: /driver/command, field: "position[steering]"}
  awd_pressure_cmd: {kind: input, unit: Pa, range: [0.0, 1.0e+7], description: "commanded AWD coupling piston pressure", topic: /awd/pressure_cmd, field: fluid_pressure}
  vx: {kind: output, unit: m/s, range: [-5.0, 80.0], description: "longitudinal velocity of the CG in base_link", topic: /vehicle/twist, field: twist.linear.x}
  vy: {kind: output, unit: m/s, range: [-20.0, 20.0], description: "lateral velocity of the CG in base_link", topic: /vehicle/twist, field: twist.linear.y}
  ax: {kind: output, unit: m/s^2, range: [-15.0, 15.0], description: "longitudinal acceleration of the CG in base_link (accelerometer, no gravity)", topic: /vehicle/accel, field: accel.linear.x}
  ay: {kind: output, unit: m/s^2, range: [-15.0, 15.0], description: "lateral acceleration of the CG in base_link (accelerometer, no gravity)", topic: /vehicle/accel, field: accel.linear.y}
  yaw_rate: {kind: output, unit: rad/s, range: [-2.0, 2.0], description: "yaw rate about z, positive counter-clockwise (to the left)", topic: /vehicle/twist, field: twist.angular.z}
  x: {kind: output, unit: m, range: [-1.0e+5, 1.0e+5], description: "CG position along odom x", topic: /vehicle/pose, field: pose.position.x}
  y: {kind: output, unit: m, range: [-1.0e+5, 1.0e+5], description: "CG position along odom y", topic: /vehicle/pose, field: pose.position.y}
  yaw: {kind: output, unit: rad, range: [-1.0e+3, 1.0e+3], description: "heading of base_link in odom (unwrapped)", topic: /vehicle/pose, field: "yaw(pose.orientation)"}
  wheel_speed_fl: {kind: output, unit: rad/s, range: [-50.0, 300.0], description: "front-left wheel spin speed", topic: /vehicle/wheels, field: "velocity[wheel_fl]"}
  wheel_speed_fr: {kind: output, unit: rad/s, range: [-50.0, 300.0], description: "front-right wheel spin speed", topic: /vehicle/wheels, field: "velocity[wheel_fr]"}
  wheel_speed_rl: {kind: output, unit: rad/s, range: [-50.0, 300.0], description: "rear-left wheel spin speed", topic: /vehicle/wheels, field: "velocity[wheel_rl]"}
  wheel_speed_rr: {kind: output, unit: rad/s, range: [-50.0, 300.0], description: "rear-right wheel spin speed", topic: /vehicle/wheels, field: "velocity[wheel_rr]"}
  wheel_slip_fl: {kind: output, unit: "1", range: [-1.0, 1.0], description: "front-left longitudinal slip ratio (omega*r - v)/max(|omega*r|,|v|), carried in JointState.position", topic: /vehicle/wheels, field: "position[wheel_fl]"}
  wheel_slip_fr: {kind: output, unit: "1", range: [-1.0, 1.0], description: "front-right longitudinal slip ratio, carried in JointState.position", topic: /vehicle/wheels, field: "position[wheel_fr]"}
  wheel_slip_rl: {kind: output, unit: "1", range: [-1.0, 1.0], description: "rear-left longitudinal slip ratio, carried in JointState.position", topic: /vehicle/wheels, field: "position[wheel_rl]"}
  wheel_slip_rr: {kind: output, unit: "1", range: [-1.0, 1.0], description: "rear-right longitudinal slip ratio, carried in JointState.position", topic: /vehicle/wheels, field: "position[wheel_rr]"}
  engine_speed: {kind: output, unit: rad/s, range: [0.0, 900.0], description: "engine crankshaft speed (0 for an EV)", topic: /powertrain/state, field: "velocity[engine]"}
  gear: {kind: output, unit: "1", range: [0.0, 10.0], description: "engaged gear number (1 = first; 0 for an EV single-speed), carried in JointState.position", topic: /powertrain/state, field: "position[gearbox]"}
  motor_speed_front: {kind: output, unit: rad/s, range: [-500.0, 2000.0], description: "front e-motor rotor speed (0 for an ICE)", topic: /powertrain/state, field: "velocity[motor_front]"}
  motor_speed_rear: {kind: output, unit: rad/s, range: [-500.0, 2000.0], description: "rear e-motor rotor speed (0 for an ICE)", topic: /powertrain/state, field: "velocity[motor_rear]"}
  awd_pressure: {kind: output, unit: Pa, range: [-2.0e+5, 1.0e+7], description: "actual AWD coupling piston pressure", topic: /awd/pressure, field: fluid_pressure}
  awd_torque: {kind: output, unit: N*m, range: [-1.0e+4, 1.0e+4], description: "torque transmitted by the AWD clutch pack (at the pack, on the propshaft) from the front to the rear driveline, positive driving the rear", topic: /awd/coupling, field: "effort[awd_coupling]"}
  drive_torque_front: {kind: output, unit: N*m, range: [-1.0e+4, 1.0e+4], description: "drive torque delivered to the front axle differential carrier", topic: /vehicle/axle_torque, field: "effort[axle_front]"}
  drive_torque_rear: {kind: output, unit: N*m, range: [-1.0e+4, 1.0e+4], description: "drive torque delivered to the rear axle differential carrier", topic: /vehicle/axle_torque, field: "effort[axle_rear]"}
  # --- co-simulation exchange signals (node to node, not in the table) ---
  awd_capacity: {kind: exchange, table: true, unit: N*m, description: "clutch-pack torque capacity (seed 000 eq 16) times rear_drive_ratio, i.e. at the rear carrier", topic: /awd/capacity, field: "effort[awd_coupling]"}
  awd_slip_speed: {kind: exchange, unit: rad/s, description: "slip speed across the clutch pack (front side minus rear side, at the rear carrier)", topic: /awd/coupling, field: "velocity[awd_coupling]"}
  powertrain_torque_front: {kind: exchange, unit: N*m, description: "powertrain torque at the front differential carrier before the coupling", topic: /powertrain/axle_torque, field: "effort[axle_front]"}
  powertrain_torque_rear: {kind: exchange, unit: N*m, description: "powertrain torque at the rear differential carrier (EV rear motor; 0 for the front-based ICE)", topic: /powertrain/axle_torque, field: "effort[axle_rear]"}
  driveline_inertia_front: {kind: exchange, unit: kg*m^2, description: "powertrain rotating inertia reflected to the front carrier (seed 000 eq 5 terms N^2*(I_e+I_t)+I_d), carried in JointState.position", topic: /powertrain/axle_torque, field: "position[axle_front]"}
  driveline_inertia_rear: {kind: exchange, unit: kg*m^2, description: "powertrain rotating inertia reflected to the rear carrier, carried in JointState.position", topic: /powertrain/axle_torque, field: "position[axle_rear]"}
  driveline_damping_front: {kind: exchange, unit: N*m*s/rad, description: "slope dT/d(omega) of powertrain_torque_front with the front carrier speed (<= 0; interface Jacobian the chassis applies implicitly within the step), carried in JointState.velocity", topic: /powertrain/axle_torque, field: "velocity[axle_front]"}
  driveline_damping_rear: {kind: exchange, unit: N*m*s/rad, description: "slope dT/d(omega) of powertrain_torque_rear with the rear carrier speed (<= 0), carried in JointState.velocity", topic: /powertrain/axle_torque, field: "velocity[axle_rear]"}
