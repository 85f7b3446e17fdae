# Two objectives instead of a weighted sum: cross-track RMS against rudder total variation,
# for the paper's first study (30 deg rudder) in calm water and a 0.02 m/s cross current.
# best.yaml is the Pareto member closest to the front's utopia point; trials.csv holds the
# whole front. Run:  ship-los-mpc tune config/studies/tune_pareto.yaml --out runs/pareto
name: tune_pareto
base: ../paper_fixed_los.yaml
parameters:
  mpc_controller.r: {low: 0.01, high: 10.0, log: true}
  mpc_controller.horizon: {low: 5, high: 30}
  los_guidance.lookahead: {low: 1.6, high: 9.6}
conditions:
  grid:
    vessel_simulator.current_speed: [0.0, 0.02]
    vessel_simulator.current_direction: [1.5707963267948966]
objective:
  pareto: [cross_track_rms_m, rudder_total_variation_rad]
constraints:
  overshoot_max_m: {max: 0.5}
trials: 30
parallel: 4
