# The paper's comparison at the paper's 125 evaluations per task (bench/reproduce.py --config
# config/reproduce125.yaml --out results/reproduce125): 6 situations of seed 0 x 2 hand sets = 12 tasks,
# B = 1,500 (B/n = 125, the paper's), initialisation until n = 12 elites, all four algorithms, 3 replications.
# The published run (results/published/reproduce125) took 136 min of wall time on 2 workers, stability check
# included (its provenance.json). The grid is the balanced one (B/n = 125: 11 x 11 = 121 and
# 3 x 3 x 3 x 4 = 108 points per task, doc/architecture.md "Algorithms").
launch:
  workers: 2
  timeout: 60

experiment:
  situations: 6
  situation_seed: 0
  budget: 1500             # 125 per task, as in the paper
  checkpoint_every: 25
  reuse_episodes: true     # grid search's replications rerun the same episodes: taken from the first one's log

compare:
  algorithms: [mtmb, random, grid, taskwise]
  replications: 3
  stability_time: 15.0     # s: every solution is re-run with this timeout
  stability_sample: 300    # a seeded uniform sample of the distinct solutions (the paper re-ran 310)
