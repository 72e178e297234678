# `make demo`: two composed Talos workers, the optimizer, and a small MTMB-MAP-Elites experiment
# (3 situations x 2 hand sets = 6 tasks, 400 episodes; an episode costs about 0.5-1 s of a core on the
# default task set-up, whose episodes run to a fall or to 10 s).
launch:
  workers: 2
  timeout: 60

experiment:
  algorithm: mtmb
  situations: 3
  situation_seed: 0
  seed: 0
  budget: 400
  results_root: results/demo
  checkpoint_every: 10
