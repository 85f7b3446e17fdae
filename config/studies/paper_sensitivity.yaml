# Sensitivity of the paper's two studies to the lookahead, the horizon and the controller.
# Oh and Sun (2010) fix Delta = 3 L = 4.8 m and N = 10; this sweeps Delta from 1 L to 6 L and
# N from 5 to 40 for LOS-MPC, non-LOS MPC and variable-LOS MPC, on both rudder settings:
# study 1 (30 deg, no rate limit) and study 2 (10 deg, 10 deg/s). 2 x 5 x 4 x 3 = 120 runs.
# Run:  ship-los-mpc sweep --study config/studies/paper_sensitivity.yaml --out runs/sensitivity
name: paper_sensitivity
base: [../paper_fixed_los.yaml, ../paper_fixed_los_tight.yaml]
grid:
  los_guidance.lookahead: [1.6, 3.2, 4.8, 6.4, 9.6]
  mpc_controller.horizon: [5, 10, 20, 40]
  mpc_controller.mode: [los, non_los, variable_los]
metrics: [cross_track_rms_m, overshoot_max_m, rudder_total_variation_rad, rudder_saturated_s,
          arrival_time_s]
group_by: [base, mpc_controller.mode, los_guidance.lookahead]   # aggregates over the horizons
figures:
  - {metric: overshoot_max_m, x: los_guidance.lookahead, by: mpc_controller.mode}
  - {metric: cross_track_rms_m, x: los_guidance.lookahead, by: mpc_controller.mode}
  - {metric: rudder_total_variation_rad, x: mpc_controller.horizon, by: mpc_controller.mode}
  - {kind: distribution, metric: overshoot_max_m, by: [base, mpc_controller.mode]}
