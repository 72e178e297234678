"""PNG plots: progress against evaluations (the paper's Fig. 2) and the archive of each situation (Fig. 1).

matplotlib with the Agg backend (no display needed).
"""

import os
from typing import Any, Dict, List, Literal, Mapping, Sequence, Tuple

import matplotlib
matplotlib.use('Agg')
from matplotlib.patches import Rectangle  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mtmb_ros.qd.behavior import BehaviorSpace  # noqa: E402
from mtmb_ros.qd.metrics import CurvePoint  # noqa: E402
from .summary import Summary, TaskArchive  # noqa: E402

Metric = Literal['tasks_solved_pct', 'solutions_per_solved_task']

METRICS: Tuple[Tuple[Metric, str], ...] = (('tasks_solved_pct', '% of tasks solved'),
                                           ('solutions_per_solved_task', 'solutions per solved task'))


def _on_grid(curve: Sequence[CurvePoint], grid: np.ndarray, key: Metric) -> np.ndarray:
    ev = np.array([p['evaluations'] for p in curve], dtype=float)
    val = np.array([p[key] for p in curve], dtype=float)
    if ev.size == 0:
        return np.full(grid.shape, np.nan)
    # A step function: the value after the last curve point at or before each grid point.
    idx = np.searchsorted(ev, grid, side='right') - 1
    return np.where(idx >= 0, val[np.clip(idx, 0, None)], 0.0)


def plot_progress(curves: Mapping[str, Sequence[Sequence[CurvePoint]]], path: str, title: str = '') -> None:
    """``curves``: algorithm -> list (replications) of curves (lists of progress rows). Median, 25-75, 5-95."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for k, (name, reps) in enumerate(sorted(curves.items())):
        reps = [c for c in reps if c]
        if not reps:
            continue
        end = max(c[-1]['evaluations'] for c in reps)
        grid = np.linspace(0, end, 200)
        color = f'C{k}'
        for ax, (key, label) in zip(axes, METRICS):
            data = np.array([_on_grid(c, grid, key) for c in reps])
            q = np.nanpercentile(data, [5, 25, 50, 75, 95], axis=0)
            ax.plot(grid, q[2], color=color, label=f'{name} ({len(reps)} run{"s" if len(reps) > 1 else ""})')
            ax.fill_between(grid, q[1], q[3], color=color, alpha=0.3, lw=0)
            ax.fill_between(grid, q[0], q[4], color=color, alpha=0.12, lw=0)
            ax.set_xlabel('evaluations')
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
    axes[0].legend(loc='lower right', fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


HAND_COLORS = ('tab:blue', 'tab:orange')


def draw_archive(ax: Any, task: TaskArchive, x_range: Sequence[float], z_range: Sequence[float],
                 cell_size: float, f_max: float, marked: Any = (), fontsize: float = 9) -> int:
    """Draw one task's archive on ``ax`` as boxes on the wall (X, Z); return its number of solutions.

    Solutions are filled boxes, other elites outlines (blue: right hand, orange: left hand); a grey line joins
    the two hands of a both-hands solution; ``marked`` evaluations get a star; dashed: the command range.
    """
    sols = 0
    for e in task['elites']:
        solution = e['fitness'] >= f_max - 1e-9
        sols += solution
        cells = e['cell']
        if cells is None:        # an archive's elites all have a cell; the JSON type allows none
            continue
        for h, color in enumerate(HAND_COLORS):
            if 2 * h + 1 >= len(cells):
                continue
            x, z = cells[2 * h] * cell_size, cells[2 * h + 1] * cell_size
            ax.add_patch(Rectangle((x, z), cell_size, cell_size, facecolor=color if solution else 'none',
                                   edgecolor=color, alpha=0.6 if solution else 0.55, lw=1))
            if e['evaluation'] in marked:
                ax.plot(x + cell_size / 2, z + cell_size / 2, marker='*', color='k', ms=7)
        if len(cells) == 4 and solution:
            ax.plot([(cells[0] + 0.5) * cell_size, (cells[2] + 0.5) * cell_size],
                    [(cells[1] + 0.5) * cell_size, (cells[3] + 0.5) * cell_size], color='0.4', lw=0.6)
    ax.add_patch(Rectangle((x_range[0], z_range[0]), x_range[1] - x_range[0], z_range[1] - z_range[0],
                           facecolor='none', edgecolor='k', ls='--', lw=0.8))
    ax.set_xlim(x_range[0] - 2 * cell_size, x_range[1] + 2 * cell_size)
    ax.set_ylim(0, z_range[1] + 2 * cell_size)
    ax.set_aspect('equal')
    ax.tick_params(labelsize=fontsize - 1)
    ax.set_xlabel('wall X (m)', fontsize=fontsize)
    ax.set_ylabel('wall Z (m)', fontsize=fontsize)
    hands = task['hands']
    ax.set_title(f'{hands} hand{"s" if hands == "both" else ""}: {len(task["elites"])} elites, {sols} solutions',
                 fontsize=fontsize)
    return sols


def plot_situation_archive(tasks: Sequence[TaskArchive], path: str, x_range: Sequence[float],
                           z_range: Sequence[float], cell_size: float, f_max: float, title: str = '') -> None:
    """One figure per situation: its right-hand and both-hands archives as boxes on the wall (X, Z)."""
    fig, axes = plt.subplots(1, len(tasks), figsize=(5 * len(tasks), 4.4), squeeze=False)
    for ax, t in zip(axes[0], tasks):
        draw_archive(ax, t, x_range, z_range, cell_size, f_max)
    fig.suptitle(title + '  (filled: solution; blue: right hand, orange: left hand; dashed: command range)',
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def write_experiment_plots(folder: str, summary: Summary, archives: Sequence[TaskArchive],
                           behavior: BehaviorSpace, max_situations: int = 50) -> str:
    """progress.png and archive_situation_<i>.png (first ``max_situations`` situations) in folder/plots."""
    out = os.path.join(folder, 'plots')
    os.makedirs(out, exist_ok=True)
    plot_progress({summary['algorithm']: [summary['curve']]}, os.path.join(out, 'progress.png'),
                  f'{summary["algorithm"]}, seed {summary["seed"]}: {summary["evaluations"]} evaluations')
    by_sit: Dict[int, List[TaskArchive]] = {}
    for t in archives:
        by_sit.setdefault(t['situation'], []).append(t)
    for s in sorted(by_sit)[:max_situations]:
        plot_situation_archive(by_sit[s], os.path.join(out, f'archive_situation_{s}.png'), behavior.x_range,
                               behavior.z_range, behavior.cell_size, behavior.f_max, f'situation {s}')
    return out
