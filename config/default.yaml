# mtmb_ros default configuration: physics, controller and scenario.
# A user config only lists what it changes (merged section by section); unknown keys are errors.

simulation:
  timestep: 0.002          # s, MuJoCo step (implicitfast integrator)
  control_dt: 0.002        # s, controller period (500 Hz as in the paper); a whole multiple of timestep
  actuation: position      # position: stable position servos fed by the open-loop controller (paper's set-up)
                           # torque: motors fed by a closed-loop controller that reads the robot's state
  kp: 5000.0               # servo stiffness (N m / rad); DART SPD in D-Reflex: 10000 / (dt * 1000) at 2 ms
  kv: 60.0                 # servo damping (N m s / rad), implicit in MuJoCo's implicitfast
  joint_damping: 0.0       # passive joint damping (N m s / rad)
  friction: [1.0, 0.005, 0.0001]   # floor and wall: sliding, torsional, rolling
  solref: [0.02, 1.0]      # floor and wall contact softness (time constant s, damping ratio)
  lock_solref: [0.004, 1.0]        # locked-joint equality (stiff: 2 x timestep)
  height_gap: 0.4          # m: head or base height gap between robot and controller model that counts as a fall

controller:
  backend: osqp            # osqp (default) or proxqp
  qp_settings: {}          # passed to the backend (osqp: eps_abs, eps_rel, max_iter, ...; proxqp: eps_abs, max_iter)
  com_weight: 1000.0
  com_kp: 30.0
  com_axes: [1.0, 1.0, 0.0]        # CoM task on x and y only
  torso_weight: 100.0
  torso_kp: 30.0
  hand_weight: 1000.0
  hand_kp: 30.0
  posture_weight: 0.3
  posture_kp: 10.0
  left_arm_posture_scale: 10.0     # x posture weight on the left arm (keeps it off the left thigh)
  foot_kp: 30.0
  hand_contact_kp: 30.0
  hand_contact_weight: 10000.0   # a hand on the wall is held there by this cost (not a hard constraint)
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

scenario:
  fault_time: 4.0          # s
  max_time: 10.0           # s, f_max
  posture_time: 3.0        # s, pre-fault hand targets reached along a minimum-jerk path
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
