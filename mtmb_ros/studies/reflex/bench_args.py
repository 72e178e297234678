"""The command lines of the reflex benches: ``SEED:N`` pairs, and bench/policy.py's arguments.

bench/policy_cv.py reads its training set and grids as bench/policy.py does, through :func:`parse_policy`:
the same checks of the situation seeds (a grid or validation seed is neither the held-out nor a training one).
"""

import argparse
from typing import Dict, List, Optional, Sequence, Tuple

from mtmb_ros.reflex.grid_validation import HAND_RULES
from mtmb_ros.reflex.model import ESTIMATORS
from mtmb_ros.reflex.views import VIEWS

#: The first line of bench/policy.py's docstring: its parser's description.
POLICY_DESCRIPTION = "Learned reflex: how many avoidable falls of unseen situations the policy's contact avoids."


def seed_pairs(parser: argparse.ArgumentParser, flag: str, values: Sequence[str],
               what: str = 'SEED:N') -> List[Tuple[int, int]]:
    """Return ``values`` ('SEED:N' strings) as integer pairs; exit through ``parser.error`` naming ``flag``."""
    try:
        return [(int(a), int(b)) for a, b in (v.split(':') for v in values)]
    except ValueError:
        parser.error(f'{flag} takes {what} pairs of integers, got {" ".join(values)}')


def seed_map(parser: argparse.ArgumentParser, flag: str, values: Sequence[str],
             what: str = 'SEED:K') -> Dict[int, int]:
    """Return ``values`` ('SEED:K' strings) as a mapping {seed: K} (a later pair of a seed wins)."""
    return dict(seed_pairs(parser, flag, values, what))


def policy_parser(description: str = POLICY_DESCRIPTION) -> argparse.ArgumentParser:
    """Return the argument parser of bench/policy.py."""
    p = argparse.ArgumentParser(description=description)
    p.add_argument('--out', default='results/policy', help='working folder (resumed if it exists)')
    p.add_argument('--train-situations', type=int, default=50, help='generated training situations (0: none)')
    p.add_argument('--train-seed', type=int, default=100, help='situation seed of the first training chunk')
    p.add_argument('--chunk', type=int, default=5, help='training situations per MTMB-MAP-Elites experiment')
    p.add_argument('--evals-per-task', type=int, default=125)
    p.add_argument('--train-folders', nargs='*', default=[], help='results folders to train on as well')
    p.add_argument('--test-situations', type=int, default=20)
    p.add_argument('--test-seed', type=int, default=1000)
    p.add_argument('--grid', type=int, default=11, help='right-hand grid per axis (>= 2)')
    p.add_argument('--both-grid', type=int, default=4, help='both-hands grid per axis (>= 2)')
    p.add_argument('--validate', nargs='*', default=[], metavar='SEED:N',
                   help='choose the model on the first N situations of seed SEED, simulated on the grids')
    p.add_argument('--train-grids', nargs='*', default=[], metavar='SEED:N',
                   help='train on the first N situations of seed SEED as well, simulated on the grids (dense labels)')
    p.add_argument('--curve', type=int, default=4, help='learning-curve sizes (nested subsets of the training)')
    p.add_argument('--curve-episodes', type=int, nargs='+', default=None, metavar='B',
                   help='learning-curve points at these budgets of simulated training episodes instead of --curve '
                        '(the longest nested prefix of the training situations within each; '
                        'mtmb_ros/studies/reflex/curves.py)')
    p.add_argument('--estimator', default='auto', choices=('auto',) + ESTIMATORS)
    p.add_argument('--view', default=None, choices=VIEWS, help='force the view (default: chosen)')
    p.add_argument('--ensemble', type=int, default=1, help='average this many classifier seeds per model')
    p.add_argument('--smooth', type=float, nargs=2, default=[0.0, 0.0], metavar=('RIGHT', 'BOTH'),
                   help='rank contacts by the mean P(saved) around them (mtmb_ros/reflex/robust.py), sigma in m')
    p.add_argument('--hand-rule', default=None, choices=HAND_RULES,
                   help='force the contact offered first (default: chosen on --validate, else the more probable)')
    p.add_argument('--candidates', default='grid+solutions', choices=('grid', 'grid+solutions'),
                   help='what the policy chooses among without --validate (with it: the grids)')
    p.add_argument('--seeds', type=int, default=1,
                   help='train the full-size model with this many classifier seeds (0..K-1): the spread of the figure')
    p.add_argument('--jobs', type=int, default=2)
    p.add_argument('--store', default=None, metavar='DIR',
                   help='outcome store (grid situations, training folders) read before simulating and added to '
                        'after (mtmb_ros/studies/reflex/store.py; e.g. results/published/reflex/store)')
    p.add_argument('--config', default=None)
    p.add_argument('--set', default=None, help='YAML mapping of config sections overriding the config')
    p.add_argument('--analytic', action='store_true', help='the analytic family (tooling check, not a result)')
    p.add_argument('--save-model', default=None, metavar='FILE', help='write the model of all training situations')
    p.add_argument('--publish', default=None, metavar='DIR', help='copy the small outputs into DIR')
    return p


def parse_policy(argv: Optional[Sequence[str]] = None, description: str = POLICY_DESCRIPTION) -> argparse.Namespace:
    """Return bench/policy.py's arguments, checked; exit with a usage message naming the flag at fault."""
    p = policy_parser(description)
    args = p.parse_args(argv)
    if args.grid < 2 or args.both_grid < 2 or min(args.curve, args.chunk, args.jobs, args.seeds, args.ensemble) < 1:
        p.error('--grid, --both-grid >= 2 and --curve, --chunk, --jobs, --seeds, --ensemble >= 1 are required')
    if args.curve_episodes is not None and min(args.curve_episodes) < 1:
        p.error(f'--curve-episodes takes budgets >= 1, got {args.curve_episodes}')
    if not all(0 <= v < 1 for v in args.smooth):
        p.error(f'--smooth takes two sigmas in metres in [0, 1), got {args.smooth}')
    n_chunks = -(-args.train_situations // args.chunk)
    if args.train_seed <= args.test_seed < args.train_seed + n_chunks:
        p.error(f'--test-seed {args.test_seed} is one of the training seeds')
    if not args.train_situations and not args.train_folders and not args.train_grids:
        p.error('no training data: --train-situations > 0, --train-folders or --train-grids')
    for flag in ('validate', 'train_grids'):
        setattr(args, flag, seed_pairs(p, f'--{flag.replace("_", "-")}', getattr(args, flag)))
    dense = {seed for seed, _ in args.train_grids}
    for flag, seed, n in [('validate', *v) for v in args.validate] + [('train-grids', *v) for v in args.train_grids]:
        if n < 1 or seed == args.test_seed or args.train_seed <= seed < args.train_seed + n_chunks or (
                flag == 'validate' and seed in dense):
            p.error(f'--{flag} {seed}:{n}: N >= 1, and the seed neither the held-out, a training nor a '
                    'grid-training seed')
    return args
