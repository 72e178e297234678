# mtmb_ros default configuration: physics, controller, scenario, experiments, launcher and comparison.
# test/test_config.py checks that every value here equals the default of its dataclass.
# A user config only lists what it changes (merged section by section); unknown keys are errors.

simulation:
  timestep: 0.002          # s, MuJoCo step (implicitfast integrator)
  control_dt: 0.002        # s, controller period (500 Hz as in the paper); a whole multiple of timestep
  actuation: position      # position: stable position servos fed by the open-loop controller (paper's set-up)
                           # torque: motors fed by a closed-loop controller that reads the robot's state
  kp: 5000.0               # servo stiffness (N m / rad); DART SPD in D-Reflex: 10000 / (dt * 1000) at 2 ms
  kv: 50.0                 # servo damping (N m s / rad), implicit in MuJoCo's implicitfast; SPD: 100 / (dt * 1000)
  joint_damping: 0.0       # passive joint damping (N m s / rad)
  friction: [1.0, 0.005, 0.0001]   # floor and wall: sliding, torsional, rolling
  solref: [0.02, 1.0]      # floor and wall contact softness (time constant s, damping ratio)
  lock_solref: [0.004, 1.0]        # locked-joint equality (stiff: 2 x timestep)
  height_gap: 0.4          # m: head or base height gap between robot and controller model that counts as a fall
  self_contacts: false     # robot bodies collide with each other (false: they pass through, as in DART for
                           # D-Reflex, which never enables DART's self-collision check; robot_meshes still
                           # detects them, with no force)
  # Hard friction: MuJoCo's soft friction lets a loaded contact creep (a saved robot's hands slide down the wall;
  # DART's hard Coulomb friction does not). Elliptic cones with impratio 10, chosen by bench/stability_rerun.py's
  # rule (doc/fidelity.md, "Hard friction"); MuJoCo's defaults: pyramidal, 1.0, no noslip pass.
  noslip_iterations: 0     # MuJoCo's noslip post-solver iterations (> 0: another remedy for the creep)
  cone: elliptic           # friction cones: elliptic or pyramidal (MuJoCo's default)
  impratio: 10.0           # friction-to-normal impedance ratio (> 1: stiffer friction, less creep; elliptic cones)
  friction_from: start     # start: the three settings above throughout (the pre-fault run too); touch: MuJoCo's
                           # own friction until a hand first touches the wall in the episode, then those settings

controller:
  backend: osqp            # osqp (default) or proxqp
  qp_settings: {}          # passed to the backend (osqp: eps_abs, eps_rel, max_iter, ...; proxqp: eps_abs, max_iter)
  qp_scaling: cold_start   # OSQP's Ruiz equilibration: cold_start (computed at each cold start of the QP and
                           # kept until the next one) or every_step (OSQP's own, redone at every matrix update:
                           # the results published with config/reference-c98cd11.yaml); ProxQP has its own max_iter; doc/benchmarks.md
  qp_iteration_cap: 200    # OSQP: a solve stops after 200 ADMM iterations (the median step takes 10); its
                           # iterate is the step's if nearly feasible (primal residual within 10x OSQP's
                           # tolerance), else the solve goes on to max_iter (4,000) and a cold retry;
                           # 0: no cap (config/reference-c98cd11.yaml). ProxQP ignores it. doc/benchmarks.md
  qp_warm_start: extrapolate  # OSQP: a warm step starts from the line through the last two steps' solutions;
                           # previous: from the last one (OSQP's own warm start, config/reference-c98cd11.yaml)
  com_weight: 1000.0
  com_kp: 30.0
  com_axes: [1.0, 1.0, 0.0]        # CoM task on x and y only
  torso_weight: 0.0        # D-Reflex: 0 (the angular momentum task keeps the trunk instead)
  torso_kp: 30.0
  momentum_weight: 1000.0  # angular momentum about x and y damped toward zero (TSID's momentum task, mask 000110)
  momentum_kp: 30.0
  hand_weight: 1000.0
  hand_kp: 30.0
  hand_orientation_weight: 0.0  # > 0: the hands' orientation rows too (D-Reflex's SE3 hand tasks: 1000; held at
                               # the start pose's while free, at the switch's in contact); 0: position only
  posture_weight: 0.3
  posture_kp: 10.0
  left_arm_posture_scale: 1.0      # x posture weight on the left arm (D-Reflex: 1, every joint alike)
  foot_kp: 30.0
  hand_contact_kp: 30.0
  hand_contact_weight: 10000.0   # a hand on the wall is held there by this cost (not a hard constraint)
  hand_contact: touch      # touch: the hand tracks the target as a task and becomes a contact when it touches;
                           # reflex (D-Reflex): at the reflex time the hand becomes a contact whose reference is the
                           # wall target, with hand_fmin of push, moved to where it touches at the first touch
                           # (measured: it blocks most both-hands tasks here, see doc/fidelity.md)
  hand_contact_type: point # point (one force, its motion a high-weight cost) or rigid (D-Reflex's TSID Contact6d:
                           # the hand's 6-D motion held by equalities, 4 corner forces of a hand_patch square)
  hand_patch: 0.08         # m: side of the rigid hand contact's square patch (D-Reflex: 8 x 8 cm)
  hand_reflex_rpy: null    # hand_contact reflex, rigid or oriented hands: the world orientation [roll, pitch, yaw]
                           # (R = Rx Ry Rz) the right hand's reflex contact holds until the first touch, the left
                           # hand its mirror image (D-Reflex: [-1.57, 0, 0]); null: the orientation at the switch
  mu: 0.3                  # foot friction coefficient in the QP
  foot_fmin: 5.0           # N per foot (split over its 4 corners)
  foot_fmax: 1500.0
  foot_corners: [0.1, -0.11, 0.069, -0.069]   # sole x+, x-, y+, y- (m): 0.21 x 0.138 m
  hand_mu: 0.3
  hand_fmin: 30.0          # N, normal push of a hand in contact
  hand_fmax: 1500.0
  hand_push: 30.0          # N, hand force regularised toward this push
  force_reg: 0.001
  dv_reg: 1.0e-6
  limit_horizon: 0.02      # s, joint limits enforced this far ahead
  relax_on_failure: true   # an infeasible QP is retried with velocity limits only and no torque limits
                           # (the simulated servos still clamp torques); episodes report how often
  torque_limits: null      # QP torque-limit rows: null = in closed loop (torque actuation) only; open loop never
                           # applies the QP's torques (the servos clamp theirs) and D-Reflex's TSID has none

scenario:
  fault_time: 4.0          # s
  max_time: 10.0           # s, f_max
  posture_time: 4.0        # s, pre-fault hand targets reached along a minimum-jerk path (D-Reflex: 4 s)
  hand_offset_low: [-0.1, -0.4, -0.5]    # right-hand target offsets from the start pose (m)
  hand_offset_high: [0.2, 0.4, 0.4]      # (the left hand uses the mirror image in y)
  wall_distance: [0.4, 1.0]              # m
  wall_angle: [-1.0, 1.0]                # rad
  wall_size: [5.0, 0.05, 2.0]            # length, thickness, height (m)
  wall_center_z: 1.1
  command_x: [-0.75, 0.75]               # wall X range of a command (m)
  command_z: [0.25, 1.75]                # wall Z (height) range of a command (m)
  target_offset: 0.07      # m, hand target in front of the wall's mid-plane
  reach_time: 0.0          # s, 0: the contact target is a step (D-Reflex); > 0: minimum-jerk path
  cell_size: 0.2           # m, behaviour cells
  p_damage: 0.5
  p_amputated: 0.25
  p_passive: 0.375
  p_locked: 0.375
  max_draws: 100
  start_posture: inria_start   # half_sitting (SRDF) or inria_start (D-Reflex's start posture); the posture task's
                           # reference and the pre-fault hand offsets start from it
  stop_rules: none         # self-collision rule: robot_meshes (simulated bodies touch), model_spheres (inria_wbc
                           # spheres overlap on the controller's model), arm_spheres (the same, left arm against
                           # right arm only: the paper's two-arm self-collision) or none (doc/control.md, "Stop rules")

experiment:
  algorithm: mtmb          # mtmb, random, grid or taskwise (doc/architecture.md, "Algorithms")
  budget: 250              # evaluations (episodes); the paper: 25000
  situations: 2            # sampled situations; each gives a right-hand and a both-hands task (paper: 100);
                           # at most 10000 (budget: at most 1000000)
  situation_seed: 0        # the situations are drawn from this seed (fixed across algorithms and replications)
  seed: 0                  # the algorithm's seed (one replication)
  hands: [right, both]     # the task of each situation per hand set
  family: talos            # talos (episodes on the workers) or analytic (the cheap test family, in-process)
  results_root: results    # a new experiment gets results_root/<algorithm>-s<seed>-<time>; it must lie inside
                           # the optimizer's results root (its parameter results_root, default this value)
  checkpoint_every: 25     # evaluations between archive/summary snapshots (the log itself is always current)
  curve_points: 100        # points of the progress curve kept in summary.json
  worker_retries: 2        # an episode lost with its worker (worker_timeout) is re-run this many times
  episode_timeout: 300.0   # s of wall time after which an episode's worker is considered lost
  reuse_episodes: false    # true: an episode that a sibling experiment (same parent folder, config and situations)
                           # already ran is taken from its log, not run again (episodes are deterministic); grid
                           # search's replications then cost nothing (they differ only in the order of tasks)

algorithms:
  mtmb:
    init_elites: 0         # random commands until the archives hold this many elites; 0: the number of tasks
  random: {}
  grid:
    mode: balanced         # balanced: the largest regular grid with <= budget/tasks points per task;
                           # paper: the literal 5 x 5 (right hand) and (5 x 2) x (5 x 2) (both hands) grids
    counts: {}             # explicit per-dimension counts, e.g. {right: [5, 5], both: [5, 2, 5, 2]}
  taskwise:
    init_elites: 1         # random commands on a task until its archive holds this many elites

variation:
  operator: sbx            # sbx (SBX crossover + polynomial mutation) or iso_dd
  sbx_eta: 10.0
  sbx_rate: 1.0
  mutation_eta: 20.0
  mutation_rate: 0.25
  sigma_iso: 0.01
  sigma_line: 0.2

analytic:                  # the analytic family (tests and quick comparisons only; see mtmb_ros/qd/analytic.py)
  center: [0.62, 0.55]
  center_spread: 0.12
  left_shift: [-0.25, 0.0]
  radius: [0.1, 0.25]
  p_hopeless: 0.3
  offset_std: 0.05
  reach_margin: [0.05, 0.2]
  no_contact_time: 4.5

launch:                    # mtmb up (mtmb_ros/cli/launch_plan.py)
  workers: 1               # worker namespaces /worker_<i> (--workers)
  timeout: 30.0            # s to wait for each node on the graph (--timeout)
  nodes: null              # null: every registered node; or a list of entries (see launch_plan.py)
  restarts: 5              # a node that dies is restarted at most this many times in a row, then given up
  restart_delay: 1.0       # s before the first restart, doubled at each one (at most 30 s)
  discovery_window: 3.0    # s to look for the plan's nodes already on the domain (then nothing is started)

compare:                   # bench/reproduce.py
  algorithms: [mtmb, random, grid, taskwise]
  replications: 3
  stability_time: 15.0     # s: every solution is re-run with this timeout
  stability_sample: 0      # re-run a seeded uniform sample of this many distinct solutions (0: all of them)
  runs: {}                 # bench/comparison.py: label -> replications instead of `replications`
  rule_sets: []            # bench/comparison.py: the stop-rule sets compared ([]: scenario.stop_rules)
