simulation:
  timestep: 0.002
  control_dt: 0.002
  actuation: position
  kp: 5000.0
  kv: 50.0
  joint_damping: 0.0
  friction:
  - 1.0
  - 0.005
  - 0.0001
  solref:
  - 0.02
  - 1.0
  lock_solref:
  - 0.004
  - 1.0
  height_gap: 0.4
  self_contacts: false
  noslip_iterations: 0
  cone: elliptic
  impratio: 10.0
  friction_from: start
controller:
  backend: osqp
  qp_settings: {}
  qp_scaling: cold_start
  qp_iteration_cap: 200
  qp_warm_start: extrapolate
  com_weight: 1000.0
  com_kp: 30.0
  com_axes:
  - 1.0
  - 1.0
  - 0.0
  torso_weight: 0.0
  torso_kp: 30.0
  momentum_weight: 1000.0
  momentum_kp: 30.0
  hand_weight: 1000.0
  hand_kp: 30.0
  hand_orientation_weight: 0.0
  posture_weight: 0.3
  posture_kp: 10.0
  left_arm_posture_scale: 1.0
  foot_kp: 30.0
  hand_contact_kp: 30.0
  hand_contact_weight: 10000.0
  hand_contact: touch
  hand_contact_type: point
  hand_patch: 0.08
  hand_reflex_rpy: null
  mu: 0.3
  foot_fmin: 5.0
  foot_fmax: 1500.0
  foot_corners:
  - 0.1
  - -0.11
  - 0.069
  - -0.069
  hand_mu: 0.3
  hand_fmin: 30.0
  hand_fmax: 1500.0
  hand_push: 30.0
  force_reg: 0.001
  dv_reg: 1.0e-06
  limit_horizon: 0.02
  relax_on_failure: true
  torque_limits: null
scenario:
  fault_time: 4.0
  max_time: 10.0
  posture_time: 4.0
  hand_offset_low:
  - -0.1
  - -0.4
  - -0.5
  hand_offset_high:
  - 0.2
  - 0.4
  - 0.4
  wall_distance:
  - 0.4
  - 1.0
  wall_angle:
  - -1.0
  - 1.0
  wall_size:
  - 5.0
  - 0.05
  - 2.0
  wall_center_z: 1.1
  command_x:
  - -0.75
  - 0.75
  command_z:
  - 0.25
  - 1.75
  target_offset: 0.07
  reach_time: 0.0
  cell_size: 0.2
  p_damage: 0.5
  p_amputated: 0.25
  p_passive: 0.375
  p_locked: 0.375
  max_draws: 100
  start_posture: inria_start
  stop_rules: none
experiment:
  algorithm: mtmb
  budget: 80
  situations: 3
  situation_seed: 0
  seed: 0
  hands:
  - right
  - both
  family: analytic
  results_root: results
  checkpoint_every: 10
  curve_points: 100
  worker_retries: 2
  episode_timeout: 300.0
  reuse_episodes: false
algorithms:
  mtmb:
    init_elites: 0
  random: {}
  grid:
    mode: balanced
    counts: {}
  taskwise:
    init_elites: 1
variation:
  operator: sbx
  sbx_eta: 10.0
  sbx_rate: 1.0
  mutation_eta: 20.0
  mutation_rate: 0.25
  sigma_iso: 0.01
  sigma_line: 0.2
analytic:
  center:
  - 0.62
  - 0.55
  center_spread: 0.12
  left_shift:
  - -0.25
  - 0.0
  radius:
  - 0.1
  - 0.25
  p_hopeless: 0.3
  offset_std: 0.05
  reach_margin:
  - 0.05
  - 0.2
  no_contact_time: 4.5
launch:
  workers: 1
  timeout: 30.0
  nodes: null
  restarts: 5
  restart_delay: 1.0
  discovery_window: 3.0
compare:
  algorithms:
  - mtmb
  - random
  - grid
  - taskwise
  replications: 3
  stability_time: 15.0
  stability_sample: 0
  runs: {}
  rule_sets: []
