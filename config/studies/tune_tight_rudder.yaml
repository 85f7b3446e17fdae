# Tune the LOS-MPC weights and lookahead under the paper's tight rudder (10 deg, 10 deg/s)
# for a cross current of 0 to 0.04 m/s (up to a tenth of the 0.4 m/s speed) and two noise seeds.
# Objective: mean cross-track RMS plus a price on rudder work; the overshoot may not exceed
# 0.3 m and the rudder may sit at its limit for at most 20 s in any condition.
# Run:  ship-los-mpc tune config/studies/tune_tight_rudder.yaml --out runs/tune
name: tune_tight_rudder
base: ../paper_fixed_los_tight.yaml
set:
  vessel_simulator.noise_position_std: 0.02
  vessel_simulator.noise_heading_std: 0.005
parameters:
  mpc_controller.q[0]: {low: 0.1, high: 10.0, log: true}
  mpc_controller.q[1]: {low: 0.1, high: 10.0, log: true}
  mpc_controller.r: {low: 0.01, high: 10.0, log: true}
  los_guidance.lookahead: {low: 1.6, high: 9.6}
conditions:
  grid:
    vessel_simulator.current_speed: [0.0, 0.02, 0.04]
    vessel_simulator.current_direction: [1.5707963267948966]
  seeds: 2
objective:
  minimize: {cross_track_rms_m: 1.0, rudder_total_variation_rad: 0.1}
  aggregate: mean
constraints:
  overshoot_max_m: {max: 0.3}
  rudder_saturated_s: {max: 20.0}
require_complete: true
trials: 40
parallel: 4
seed: 0
