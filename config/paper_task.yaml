# The comparison on the paper's task (bench/comparison.py --config config/paper_task.yaml
# --out results/paper_task --jobs 2; resumable; doc/reproduction.md, "The comparison on the paper's task"):
# the default's hard friction (elliptic cones, impratio 10: doc/fidelity.md) and the command box of
# bench/command_box.py's probe (results/published/paper_task/command_box/box.json: 99.6% of the reached
# contacts of 1,600 random commands over X [-1.5, 1.5] x Z [0, 2.2] on 20 situations of seed 7), fixed before
# any run of this campaign. 20 situations of seed 0 x 2 hand sets = 40 tasks, B = 5,000 (125 per task, the
# paper's); the headline rule set arm_spheres (the paper's two-arm self-collision) first, then none.
simulation:
  cone: elliptic
  impratio: 10.0
  noslip_iterations: 0
  friction_from: start
scenario:
  command_x: [-1.2, 1.4]
  command_z: [0.0, 2.0]
experiment:
  situations: 20
  situation_seed: 0
  budget: 5000
  checkpoint_every: 100

compare:
  algorithms: [mtmb, random, grid, grid_paper, taskwise]
  replications: 5
  runs: {taskwise: 3, grid: 1, grid_paper: 1}
  rule_sets: [arm_spheres, none]
  stability_time: 15.0     # s: a seeded sample of the solutions is re-run with this timeout
  stability_sample: 100    # per rule set and algorithm (>= 300 distinct solutions over the algorithms)
