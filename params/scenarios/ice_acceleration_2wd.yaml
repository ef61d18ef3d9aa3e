/**:
  ros__parameters:
    scenario:
      name: ice_acceleration_2wd
      kind: acceleration
      duration: 15.0
      awd_mode: 2wd
      throttle: 1.0
      step_time: 0.5
      cosim_step: 0.01
      internal_step: 0.001  # the 2WD full-throttle launch spins the front wheels: 1 ms keeps every signal <= 1 % NRMSE vs 10x finer (bench/bench_convergence.py)
