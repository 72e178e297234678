"""The comparison of the algorithms, as ``bench/comparison.py`` and ``bench/reproduce.py`` run and report it.

``stats`` its statistics and tests; ``campaign`` the runs of ``bench/comparison.py``; ``campaign_report``,
``campaign_stability`` and ``campaign_decision`` its report; ``documents`` the campaign's JSON files;
``reproduction`` the report of ``bench/reproduce.py``.
"""
