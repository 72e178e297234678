"""The studies: what the benches under ``bench/`` measure, compare and report, apart from the runtime.

Nothing in the rest of ``mtmb_ros`` imports this package (``test/test_imports.py``): the CLI, the nodes and the
experiment loop run without it. The benches' mains parse their arguments and call in here.

- :mod:`~mtmb_ros.studies.comparison`: the comparison of the algorithms (its statistics, the campaign of
  ``bench/comparison.py`` and its report, the reduced reproduction of ``bench/reproduce.py``);
- :mod:`~mtmb_ros.studies.reflex`: the learned reflex's benches (their arguments and data, the outcome store,
  the held-out measures, the learning curves, the policy report);
- :mod:`~mtmb_ros.studies.speed`: the speed and robustness benches (their seeded episodes and experiment loops).
"""
