# The paper's comparison in the paper's regime (bench/comparison.py --config config/comparison.yaml
# --out results/comparison --jobs 2; resumable; doc/reproduction.md):
# 20 situations of seed 0 x 2 hand sets = 40 tasks, B = 5,000 (B/n = 125, the paper's), MTMB-MAP-Elites
# initialised until n = 40 elites (algorithms.mtmb.init_elites 0), under two stop-rule sets: none (D-Reflex's,
# the default) and arm_spheres (the paper's self-collision between the two arms). MTMB-MAP-Elites and random
# search 5 replications (seeds 1..5), task-wise MAP-Elites 3, the balanced grid and the paper's literal grid
# (grid_paper) once each (deterministic). Random and grid search simulate each episode once for both rule sets.
# Size: 112,080 planned episodes (10 + 6 + 5 + 1.4 experiments of about 5,000). The published campaign took 8.4 h
# of wall time on 2 processes (results/published/comparison/provenance.json).
experiment:
  situations: 20
  situation_seed: 0
  budget: 5000             # 125 per task, as in the paper
  checkpoint_every: 100

compare:
  algorithms: [mtmb, random, grid, grid_paper, taskwise]
  replications: 5
  runs: {taskwise: 3, grid: 1, grid_paper: 1}
  rule_sets: [none, arm_spheres]
  stability_time: 15.0     # s: a seeded sample of the solutions is re-run with this timeout
  stability_sample: 100    # per rule set and algorithm
