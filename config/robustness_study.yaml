# Robustness study of issue 10: how LOS-MPC, its remedies and PID+LOS hold up in current,
# waves, sensor noise and prediction-model error.
#
# Run:   ship-los-mpc robustness config/robustness_study.yaml --out runs/robustness
#        (add --figures docs/figures to refresh the README's figures; --jobs N workers)
#
# Design: the full factorial (5 controllers x 7 currents x 3 sea states x 3 noise levels x
# 13 model errors x seeds) is about 4000 runs. This file answers the question with blocks:
# the currents x controllers grid in calm water without noise (deterministic: one run
# each), and one factor at a time around the nominal condition (the 0.05 m/s current
# across the route, 1/8 of the vessel's speed), plus one block with everything at once.
# Seeded blocks (waves, noise) run every seed; a seed sets both noise_seed and wave_seed.
# The last block repeats the noisy conditions with the state estimator (a Kalman filter
# between odom and guidance/controller) switched on.
#
# Sea states are Froude-scaled (1:50) from full-scale JONSWAP sea states (gamma 3.3) for the
# 80 m offshore supply vessel: SS3 slight (Hs 1.0 m, Tp 7.0 s), SS4 moderate (Hs 2.0 m,
# Tp 8.5 s), SS5 rough (Hs 3.5 m, Tp 10.0 s); model Hs = Hs/50, Tp = Tp/sqrt(50). The waves
# travel towards east (beam sea from port on the north-going legs), with the current.
# Noise levels (model scale; full scale x 50 for position): low = motion-capture class
# (5 mm, 0.1 deg), medium = RTK-GNSS class (2 cm, 0.5 deg), high = plain GNSS class (5 cm,
# 1 deg), with velocity and yaw-rate noise to match.
base: config/paper_fixed_los.yaml
seeds: [1, 2, 3]
nominal:
  vessel_simulator.current_speed: 0.05
  vessel_simulator.current_direction: 1.5707963267948966
controllers:
  LOS-MPC: {}
  LOS-MPC offset-free: {mpc_controller.offset_free: true}
  ILOS+MPC: {los_guidance.los_law: ilos}
  ALOS+MPC: {los_guidance.los_law: alos}
  PID+LOS: {mpc_controller.mode: pid}
blocks:
  current:
    seeded: false
    levels:
      calm: {vessel_simulator.current_speed: 0.0}
      0.05 m/s at 0 deg: {vessel_simulator.current_speed: 0.05, vessel_simulator.current_direction: 0.0}
      0.05 m/s at 45 deg: {vessel_simulator.current_speed: 0.05, vessel_simulator.current_direction: 0.7853981633974483}
      0.05 m/s at 90 deg: {vessel_simulator.current_speed: 0.05, vessel_simulator.current_direction: 1.5707963267948966}
      0.1 m/s at 0 deg: {vessel_simulator.current_speed: 0.1, vessel_simulator.current_direction: 0.0}
      0.1 m/s at 45 deg: {vessel_simulator.current_speed: 0.1, vessel_simulator.current_direction: 0.7853981633974483}
      0.1 m/s at 90 deg: {vessel_simulator.current_speed: 0.1, vessel_simulator.current_direction: 1.5707963267948966}
  sea state:
    seeded: true
    levels:
      SS3 (Hs 1.0 m, Tp 7 s): {vessel_simulator.wave_height: 0.02, vessel_simulator.wave_peak_period: 0.98995}
      SS4 (Hs 2.0 m, Tp 8.5 s): {vessel_simulator.wave_height: 0.04, vessel_simulator.wave_peak_period: 1.20208}
      SS5 (Hs 3.5 m, Tp 10 s): {vessel_simulator.wave_height: 0.07, vessel_simulator.wave_peak_period: 1.41421}
  noise:
    seeded: true
    levels:
      low: {vessel_simulator.noise_position_std: 0.005, vessel_simulator.noise_heading_std: 0.001745, vessel_simulator.noise_velocity_std: 0.002, vessel_simulator.noise_yaw_rate_std: 0.001745}
      medium: {vessel_simulator.noise_position_std: 0.02, vessel_simulator.noise_heading_std: 0.008727, vessel_simulator.noise_velocity_std: 0.01, vessel_simulator.noise_yaw_rate_std: 0.008727}
      high: {vessel_simulator.noise_position_std: 0.05, vessel_simulator.noise_heading_std: 0.017453, vessel_simulator.noise_velocity_std: 0.02, vessel_simulator.noise_yaw_rate_std: 0.017453}
  model error:
    seeded: false
    controllers: [LOS-MPC, LOS-MPC offset-free, ILOS+MPC, ALOS+MPC]
    levels:
      added mass -40 %: {mpc_controller.prediction_added_mass_scale: 0.6}
      added mass -20 %: {mpc_controller.prediction_added_mass_scale: 0.8}
      added mass +20 %: {mpc_controller.prediction_added_mass_scale: 1.2}
      added mass +40 %: {mpc_controller.prediction_added_mass_scale: 1.4}
      damping -40 %: {mpc_controller.prediction_damping_scale: 0.6}
      damping -20 %: {mpc_controller.prediction_damping_scale: 0.8}
      damping +20 %: {mpc_controller.prediction_damping_scale: 1.2}
      damping +40 %: {mpc_controller.prediction_damping_scale: 1.4}
      rudder -40 %: {mpc_controller.prediction_rudder_scale: 0.6}
      rudder -20 %: {mpc_controller.prediction_rudder_scale: 0.8}
      rudder +20 %: {mpc_controller.prediction_rudder_scale: 1.2}
      rudder +40 %: {mpc_controller.prediction_rudder_scale: 1.4}
  combined:
    seeded: true
    levels:
      SS4, medium noise, rudder +20 %, turning current: {vessel_simulator.wave_height: 0.04, vessel_simulator.wave_peak_period: 1.20208, vessel_simulator.noise_position_std: 0.02, vessel_simulator.noise_heading_std: 0.008727, vessel_simulator.noise_velocity_std: 0.01, vessel_simulator.noise_yaw_rate_std: 0.008727, mpc_controller.prediction_rudder_scale: 1.2, vessel_simulator.current_direction_variation: 0.3, vessel_simulator.current_period: 300.0}
  estimator:
    seeded: true
    levels:
      SS4 + estimator: {vessel_simulator.wave_height: 0.04, vessel_simulator.wave_peak_period: 1.20208, state_estimator.enabled: true}
      medium noise + estimator: {vessel_simulator.noise_position_std: 0.02, vessel_simulator.noise_heading_std: 0.008727, vessel_simulator.noise_velocity_std: 0.01, vessel_simulator.noise_yaw_rate_std: 0.008727, state_estimator.enabled: true}
      combined + estimator: {vessel_simulator.wave_height: 0.04, vessel_simulator.wave_peak_period: 1.20208, vessel_simulator.noise_position_std: 0.02, vessel_simulator.noise_heading_std: 0.008727, vessel_simulator.noise_velocity_std: 0.01, vessel_simulator.noise_yaw_rate_std: 0.008727, mpc_controller.prediction_rudder_scale: 1.2, vessel_simulator.current_direction_variation: 0.3, vessel_simulator.current_period: 300.0, state_estimator.enabled: true}
