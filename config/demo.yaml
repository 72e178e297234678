# `make demo`: two composed Talos workers, the optimizer, and a small MTMB-MAP-Elites experiment
# (3 situations x 2 hand sets = 6 tasks, 800 episodes) that takes about 3 minutes on a 2-core machine.
launch:
  workers: 2
  timeout: 60

experiment:
  algorithm: mtmb
  situations: 3
  situation_seed: 0
  seed: 0
  budget: 800
  results_root: results/demo
  checkpoint_every: 10
