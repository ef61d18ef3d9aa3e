/**:
  ros__parameters:
    scenario:
      name: vf8_0_100_100_0
      kind: acceleration
      duration: 15.0
      awd_mode: 2wd
      throttle: 1.0
      step_time: 1.0
      torque_split_front: 1.0
      throttle_ramp_time: 0.2
      cosim_step: 0.0025  # <= 1 % NRMSE vs a 10x finer step on every excited signal (bench/bench_convergence.py)
