# The paper's full protocol (bench/reproduce.py --config config/paper.yaml): 100 situations x 2 hand sets =
# 200 tasks, B = 25,000 evaluations (125 per task), initialisation until 200 elites, 25 replications.
# 2.5 M episodes: about 109 h on 2 cores at the 0.31 core-s an episode of results/published/speed/episode_cost.json
# (README "Limits"); set launch.workers to
# the cores of a bigger machine (or start workers on several machines in one ROS domain).
launch:
  workers: 2
  timeout: 120

experiment:
  situations: 100
  situation_seed: 0
  budget: 25000
  checkpoint_every: 100
  reuse_episodes: true     # grid search's replications rerun the same episodes: taken from the first one's log

algorithms:
  mtmb:
    init_elites: 0         # = the number of tasks (200), as in the paper

compare:
  algorithms: [mtmb, random, grid, taskwise]
  replications: 25
  stability_time: 15.0
