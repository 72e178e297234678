# `make reproduce` (bench/reproduce.py): the paper's comparison at a reduced scale: 10 situations x 2 hand sets
# = 20 tasks, 25 evaluations per task, 3 replications of each algorithm: up to 6,000 episodes, about 16 min of 2 cores
# at the 0.31 core-s an episode of results/published/speed/episode_cost.json, plus the stability re-runs.
launch:
  workers: 2
  timeout: 60

experiment:
  situations: 10
  situation_seed: 0
  budget: 500              # 25 per task (the paper: 125)
  checkpoint_every: 10
  reuse_episodes: true     # grid search's replications rerun the same episodes: taken from the first one's log

compare:
  algorithms: [mtmb, random, grid, taskwise]
  replications: 3
  stability_time: 15.0     # s: every solution is re-run with this timeout
