# Pass/fail thresholds of the validation workbench (awd_sim.workbench.residual.compare). Metric definitions and the
# noise-floor estimate: awd_sim/workbench/residual/metrics.py.
#   required          output signals without which a comparison fails ("no data" -> overall FAIL, exit 1)
# How a signal is judged:
#   * noise floor sigma_n measurable in the log (white noise found on the signal, see metrics.noise_floor) and
#     noise_k not null: PASS iff RMSE(sim - meas) <= noise_k * sigma_n ("within noise"); the checks below are
#     reported but do not decide: the log cannot tell a model from the truth inside its own noise, and an error
#     above it is a real difference. A signal whose measured std < excitation_k * sigma_n is "not excited":
#     r, fit and ISO are not judged on it (they only measure noise).
#   * otherwise (a noise-free or integer signal, or noise_k: null): PASS iff every non-null check below holds.
#   noise_k           pass band in multiples of the noise floor (3: white noise plus a bias of up to ~2.8 sigma)
#   excitation_k      "excited" means std(measured) >= excitation_k * sigma_n
#   r_min             Pearson r >= r_min                         (seed 000: correlation > 99 % for vx, ay, yaw_rate)
#   nrmse_max         RMSE / range(measured) <= nrmse_max
#   fit_percent_min   MATLAB compare fit [%] >= fit_percent_min
#   iso_min           ISO/TS 18571 total >= iso_min               (0.58 = lower bound of "fair", 0.80 of "good")
#   max_abs_error_max max |sim - meas| <= value                   (signal unit)
#   bias_abs_max      |mean(sim - meas)| <= value                 (signal unit)
#   flat_abs_tol      if the measured signal is constant, the normalised checks are undefined; the signal
#                     then passes iff max |sim - meas| <= flat_abs_tol (signal unit)
#   corridor_frac     half-width of the residual tolerance corridor used to find failing time windows,
#                     as a fraction of max |measured|
version: 1
required: [vx]
default:
  noise_k: 3.0
  excitation_k: 3.0
  r_min: null
  nrmse_max: 0.10
  fit_percent_min: null
  iso_min: 0.58
  max_abs_error_max: null
  bias_abs_max: null
  flat_abs_tol: 1.0e-6
  corridor_frac: 0.10
signals:
  vx: {r_min: 0.99, nrmse_max: 0.05, fit_percent_min: 75.0, iso_min: 0.80}
  ax: {r_min: 0.99, nrmse_max: 0.05, fit_percent_min: 75.0, iso_min: 0.80}
  ay: {r_min: 0.99, nrmse_max: 0.05, fit_percent_min: 75.0, iso_min: 0.80}
  yaw_rate: {r_min: 0.99, nrmse_max: 0.05, fit_percent_min: 75.0, iso_min: 0.80}
# failing-window detection (awd_sim.workbench.reporting.where.failing_windows)
windows:
  merge_gap_s: 0.2     # windows closer than this [s] are merged
  min_duration_s: 0.1  # shorter excursions [s] are dropped
  whole_log_fraction: 0.5  # a residual outside its corridor over more than this fraction of the log, and
                           # within its median +- the half-width over the rest, fails everywhere by that offset:
                           # its windows are where it leaves median +- half-width
# ISO/TS 18571:2014 parameters (defaults of the standard; dtw_max_samples, prefilter_hz: see iso18571.py).
# prefilter_hz: both signals are low-pass filtered identically (zero phase) before rating, as the standard
# requires filtered signals; vehicle-dynamics content is below ~5 Hz. null = rate unfiltered.
iso18571:
  a0: 0.05
  b0: 0.5
  kz: 2.0
  eps_p: 0.2
  k_p: 1.0
  eps_mag: 0.5
  k_m: 1.0
  eps_slope: 2.0
  k_s: 1.0
  w_corridor: 0.4
  w_phase: 0.2
  w_magnitude: 0.2
  w_slope: 0.2
  dtw_max_samples: 1000
  prefilter_hz: 10.0
