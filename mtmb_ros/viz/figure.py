"""The paper's Fig. 1 for a results folder: per situation, the archives as 20 cm boxes and final postures.

One row per situation: its right-hand archive and its both-hands archive on the wall (X, Z), each elite a
20 cm box of its reached cell, filled when it is a solution (blue: right hand, orange: left hand, a grey line
joins the two hands of a both-hands solution), then snapshots of the final posture of a few diverse elites:
solutions first (farthest apart in their cells, greedily), then, if there are fewer solutions than
snapshots asked for, the best other elites, labelled with how their episode ended. Each posture is
re-simulated from the folder's configuration and situations (the episodes are deterministic).
"""

import os
from typing import Dict, Iterable, List, Optional, Tuple, TYPE_CHECKING, TypedDict

import matplotlib
matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mtmb_ros.experiment.plots import draw_archive  # noqa: E402
from mtmb_ros.experiment.summary import TaskArchive  # noqa: E402
from mtmb_ros.qd.archive import EliteJson  # noqa: E402
from mtmb_ros.scenario.result import EpisodeResult, TIMEOUT  # noqa: E402

if TYPE_CHECKING:
    from mtmb_ros.scenario.episode import Evaluator
    from mtmb_ros.scenario.situation import Situation

#: A task of an archives file and one of its elites.
TaskElite = Tuple[TaskArchive, EliteJson]


class Shown(TypedDict):
    """A posture of the figure: the elite and how its re-simulated episode ended."""

    situation: int
    hands: str
    evaluation: int
    command: List[float]
    cell: Optional[List[int]]
    status: str
    fitness: float
    logged_fitness: float


class Figure(TypedDict):
    """What :func:`archive_figure` shows: its situations, its postures and the layout."""

    situations: List[int]
    postures: int
    shown: List[Shown]
    f_max: float
    cell_size: float
    rows: int
    columns: int


def pick_diverse(tasks: Iterable[TaskArchive], k: int, f_max: float) -> List[TaskElite]:
    """Up to ``k`` (task, elite) pairs: solutions first, far apart in cell space, then the best other elites."""
    def key(task: TaskArchive, e: EliteJson) -> np.ndarray:
        c = list(e['cell'] or ())
        return np.array(c + c[:2] if len(c) == 2 else c, dtype=float) + (0 if task['hands'] == 'right' else 100)

    cands = [(t, e) for t in tasks for e in t['elites']]
    cands.sort(key=lambda te: (-te[1]['fitness'], te[1]['evaluation']))
    sols = [c for c in cands if c[1]['fitness'] >= f_max - 1e-9]
    rest = [c for c in cands if c[1]['fitness'] < f_max - 1e-9]
    chosen: List[TaskElite] = []
    for pool in (sols, rest):
        while len(chosen) < k and pool:
            if not chosen:
                best = pool[0]
            else:   # the farthest from those chosen; among equals, the fittest (pool is sorted by fitness)
                best = max(pool, key=lambda c: min(np.linalg.norm(key(*c) - key(*d)) for d in chosen))
            chosen.append(best)
            pool = [c for c in pool if c is not best]
    return chosen


def _posture(ev: 'Evaluator', situation: 'Situation', task: TaskArchive, elite: EliteJson,
             size: Tuple[int, int], backend: Optional[str]) -> Tuple[np.ndarray, EpisodeResult]:
    """Image of the final posture of ``elite`` (re-simulated) and its episode result."""
    from mtmb_ros.viz.record import record_episode
    from mtmb_ros.viz.render import EpisodeScene
    rec = record_episode(ev, situation, task['hands'], tuple(elite['command']), fps=1.0)
    scene = EpisodeScene(rec, *size, backend=backend)
    try:
        img = scene.image(rec.snapshots[-1], text=False)
    finally:
        scene.close()
    return img, rec.result


def archive_figure(results_dir: str, out: str, situations: Optional[Iterable[int]] = None, snapshots: int = 3,
                   size: Tuple[int, int] = (320, 320), backend: Optional[str] = None) -> Figure:
    """Write the figure of ``results_dir`` to ``out`` (PNG); return what it shows."""
    from mtmb_ros.config import load_config
    from mtmb_ros.experiment.results import read_json
    from mtmb_ros.scenario.episode import Evaluator
    from mtmb_ros.scenario.situation import situation_from_dict
    for f in ('config.yaml', 'situations.json', 'archives.json'):
        if not os.path.exists(os.path.join(results_dir, f)):
            raise ValueError(f'{results_dir} is not a results folder with archives (no {f})')
    ev = Evaluator(load_config(os.path.join(results_dir, 'config.yaml')))
    sc = ev.cfg.scenario
    archives: List[TaskArchive] = read_json(os.path.join(results_dir, 'archives.json'))
    sits = {s['id']: s for s in read_json(os.path.join(results_dir, 'situations.json'))}
    by_sit: Dict[int, List[TaskArchive]] = {}
    for t in archives:
        by_sit.setdefault(t['situation'], []).append(t)
    ids = sorted(by_sit)[:3] if situations is None else list(situations)
    unknown = [i for i in ids if i not in by_sit or i not in sits]
    if unknown:
        raise ValueError(f'situations {unknown} are not in {results_dir} (it has {sorted(by_sit)})')
    if not ids:
        raise ValueError('no situation to show')
    if any(sits[i].get('family') == 'analytic' for i in ids):
        raise ValueError('the analytic family has no robot to show')
    f_max, cs = sc.max_time, sc.cell_size
    ncols = 2 + snapshots
    fig, axes = plt.subplots(len(ids), ncols, figsize=(2.9 * ncols, 3.0 * len(ids)), squeeze=False)
    shown: List[Shown] = []
    postures = 0
    for row, sid in zip(axes, ids):
        tasks = sorted(by_sit[sid], key=lambda t: t['hands'] != 'right')
        picks = pick_diverse(tasks, snapshots, f_max) if snapshots else []
        marked = {e['evaluation'] for _, e in picks}
        for ax, hands in zip(row[:2], ('right', 'both')):
            task = next((t for t in tasks if t['hands'] == hands), None)
            if task is None:
                ax.set_axis_off()
                ax.set_title(f'{hands}: no task', fontsize=8)
                continue
            draw_archive(ax, task, sc.command_x, sc.command_z, cs, f_max, marked, fontsize=8)
        row[0].text(-0.42, 0.5, f'situation {sid}', transform=row[0].transAxes, rotation=90, va='center',
                    fontsize=10)
        situation = situation_from_dict(sits[sid], sc) if picks else None
        for j, ax in enumerate(row[2:]):
            ax.set_axis_off()
            if j >= len(picks) or situation is None:     # (None when there are no picks)
                continue
            task, elite = picks[j]
            img, res = _posture(ev, situation, task, elite, size, backend)
            postures += 1
            ax.imshow(img)
            saved = res.status == TIMEOUT
            cells = ','.join(str(c) for c in elite['cell'] or ())
            ax.set_title(f'{task["hands"]}, cell ({cells}) *\n'
                         + (f'saved ({res.fitness:.0f} s)' if saved else f'{res.status} at {res.fitness:.2f} s'),
                         fontsize=8, color='k' if saved else 'tab:red')
            shown.append({'situation': sid, 'hands': task['hands'], 'evaluation': elite['evaluation'],
                          'command': elite['command'], 'cell': elite['cell'], 'status': res.status,
                          'fitness': res.fitness, 'logged_fitness': elite['fitness']})
    fig.suptitle(f'{os.path.basename(os.path.normpath(results_dir))}: archives (20 cm boxes, filled: solution; '
                 'blue: right hand, orange: left) and final postures (*)', fontsize=9)
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return {'situations': ids, 'postures': postures, 'shown': shown, 'f_max': f_max,
            'cell_size': cs, 'rows': len(ids), 'columns': ncols}
