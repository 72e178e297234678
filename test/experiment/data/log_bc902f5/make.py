"""Write this folder's logs with the runner of the tree on PYTHONPATH (they were written by commit bc902f5's).

Usage: git archive bc902f5 mtmb_ros config | tar -x -C /tmp/ref && PYTHONPATH=/tmp/ref python make.py
``full/``: an analytic experiment run to the end; ``cut/``: the same experiment killed after 45 evaluations
with 2 more asked (what a killed process leaves: the flushed lines, no summary).
"""

import os
import shutil

from mtmb_ros.config import load_config
from mtmb_ros.experiment import evaluators, runner

HERE = os.path.dirname(os.path.abspath(__file__))
EXPERIMENT = {'family': 'analytic', 'situations': 3, 'budget': 80, 'algorithm': 'mtmb', 'checkpoint_every': 10}


def main() -> None:
    cfg = load_config(overrides={'experiment': EXPERIMENT})
    ticks = iter(range(10 ** 6))
    for name in ('full', 'cut'):
        shutil.rmtree(os.path.join(HERE, name), ignore_errors=True)
        exp = runner.Experiment(os.path.join(HERE, name), cfg, clock=lambda: 1.7e9 + 0.25 * next(ticks))
        ev = evaluators.analytic_evaluator(evaluators.analytic_family(cfg))
        n = exp.alg.budget if name == 'full' else 45
        for _ in range(n):
            a = exp.next_ask()
            exp.record(a, ev(exp.task_of(a), exp.command_of(a), a.genome), 'in-process')
        if name == 'full':
            exp.finish(plots=False)
        else:
            exp.next_ask()
            exp.next_ask()
            exp.log.f.close()
        shutil.rmtree(os.path.join(HERE, name, 'plots'), ignore_errors=True)


if __name__ == '__main__':
    main()
