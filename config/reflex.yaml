# The learned reflex's data (bench/policy_grids.py, bench/reflex_curves.py --config config/reflex.yaml): the
# held-out grids of fresh situation seeds and the MTMB-MAP-Elites training archives are simulated under this
# one configuration, so that they share one key in results/published/reflex/store (the dense training grids
# ran under config/reference-c98cd11.yaml, the same task: doc/reflex.md). It is the default of commit 6d6998b
# with the controller's QP path written out, so that a later change of those defaults does not move the data's
# configuration (the store's key would change with it).
controller:
  qp_scaling: cold_start      # OSQP's Ruiz equilibration at each cold start of the QP
  qp_iteration_cap: 200       # a solve stops after 200 ADMM iterations when nearly feasible
  qp_warm_start: extrapolate  # a warm step starts from the line through the last two steps' solutions
simulation:                   # MuJoCo's own friction (the default's before its hard friction)
  cone: pyramidal
  impratio: 1.0
  noslip_iterations: 0
  friction_from: start
