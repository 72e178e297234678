"""The reflex's learning curves as a PNG (``bench/reflex_curves.py``): held-out share against training episodes.

matplotlib with the Agg backend (no display needed).
"""

from typing import Any, Mapping, Sequence

import matplotlib
matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.ticker import NullFormatter  # noqa: E402
import numpy as np  # noqa: E402

#: The reflex's held-out measures (heldout.MEASURES) and their panel titles.
REFLEX_MEASURES = (('dreflex', "D-Reflex's rule (right hand)"), ('wider', 'any contact (hand rule)'),
                   ('both', 'both hands'))


def plot_reflex_curves(rows: Sequence[Mapping[str, Any]], path: str, goal_pct: float = 75.0) -> None:
    """Held-out share against training episodes, one line per training set (``bench/reflex_curves.py`` rows).

    Each point is the mean over its classifier seeds, the band their range; the dotted line is a random
    contact's share on the same situations, the dashed one the goal on D-Reflex's rule.
    """
    fig, axes = plt.subplots(1, len(REFLEX_MEASURES), figsize=(5 * len(REFLEX_MEASURES), 4), sharey=True)
    for k, row in enumerate(rows):
        pts = [p for p in row['points'] if p.get('seeds')]
        if not pts:
            continue
        ep = np.array([p['train_episodes'] for p in pts], dtype=float)
        for ax, (m, _) in zip(axes, REFLEX_MEASURES):
            v = np.array([[s['measures'][m]['pct'] for s in p['seeds']] for p in pts], dtype=float)
            if np.isnan(v).all():
                continue
            ax.plot(ep, v.mean(axis=1), 'o-', color=f'C{k}', label=row['kind'])
            ax.fill_between(ep, v.min(axis=1), v.max(axis=1), color=f'C{k}', alpha=0.2)
    first = rows[0]['points'][0]['seeds'][0]['measures'] if rows and rows[0]['points'] else {}
    budgets = sorted({p['budget'] for row in rows for p in row['points'] if 'budget' in p})
    for ax, (m, title) in zip(axes, REFLEX_MEASURES):
        if first.get(m, {}).get('random_pct') is not None:
            ax.axhline(first[m]['random_pct'], color='gray', ls=':', label='random contact')
        if m == 'dreflex':
            ax.axhline(goal_pct, color='k', ls='--', lw=0.8, label=f'goal {goal_pct:g}%')
        n = first.get(m, {}).get('avoidable')
        ax.set_title(f'{title}, {n} avoidable' if n else title, fontsize=10)
        ax.set_xscale('log')
        if budgets:                          # the budgets as ticks: log scale's own minor labels overlap
            ax.set_xticks(budgets, [f'{b / 1000:g}k' for b in budgets])
            ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel('training episodes')
        ax.grid(alpha=0.3)
    axes[0].set_ylabel('held-out avoidable falls avoided (%)')
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
