# The reference configuration: the default of commit c98cd11, under which every result published before the
# speed-up of the controller (results/published/fidelity, reproduce125, the one-worker soak) was made.
# bench/episode_cost.py runs c98cd11's own code against the current one; with this file the current code runs that
# configuration (its QP arithmetic is c98cd11's up to rounding: compiled tasks, the same contacts), and the
# dense training grids of the learned reflex (results/published/reflex/store/cfbb7bb62) are keyed by it.
controller:
  qp_scaling: every_step   # OSQP's own equilibration at every matrix update (the default: cold_start)
  qp_iteration_cap: 0      # up to OSQP's max_iter (4,000) and a cold retry (the default: 200)
  qp_warm_start: previous  # OSQP's own warm start, from the last step's solution (the default: extrapolate)
simulation:                # MuJoCo's own friction (the default's is hard: elliptic cones, impratio 10)
  cone: pyramidal
  impratio: 1.0
  noslip_iterations: 0
  friction_from: start
