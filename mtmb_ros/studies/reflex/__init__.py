"""The learned reflex's benches (``bench/policy*.py``, ``bench/reflex_*.py``).

- :mod:`~mtmb_ros.studies.reflex.bench_args` and :mod:`~mtmb_ros.studies.reflex.bench_data`: their arguments, and
  the training and grid data they simulate or read;
- :mod:`~mtmb_ros.studies.reflex.evaluation`: the families the policy is evaluated on and their dense grids;
- :mod:`~mtmb_ros.studies.reflex.store`: the outcome store of simulated grid situations;
- :mod:`~mtmb_ros.studies.reflex.heldout`: the held-out measures (D-Reflex's rule, the wider one, both hands);
- :mod:`~mtmb_ros.studies.reflex.curves`: the learning curve's nested training subsets, by share of the
  situations or by budget of simulated training episodes;
- :mod:`~mtmb_ros.studies.reflex.policy_report`: the report of ``bench/policy.py``.
"""
