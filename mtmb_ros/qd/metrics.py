"""The paper's metrics, plus QD-score and coverage per task.

- % of tasks solved: tasks whose archive holds at least one solution (an elite with fitness f_max);
- solutions per solved task: solutions summed over the solved tasks, divided by their number (0 if none);
- per task: elites, solutions, QD-score (sum of elite fitness) and coverage (elites over the number of cells
  of the commanded wall range, ``BehaviorSpace.per_hand() ** hands``; a reached contact can fall outside that range, so
  coverage is a ratio to a reference, not a share bounded by 1).
"""

from typing import List, Mapping, NotRequired, Optional, Sequence, TypedDict

from .archive import MultiTaskArchive
from .space import Task


class CurvePoint(TypedDict):
    """A point of the progress curve."""

    evaluations: int
    tasks_solved_pct: float
    solutions_per_solved_task: float


class TaskMetrics(TypedDict):
    """The metrics of one task's archive (``coverage``: when the reference cells are given)."""

    task: int
    situation: int
    hands: str
    elites: int
    solutions: int
    qd_score: float
    coverage: NotRequired[float]


class ArchiveMetrics(TypedDict):
    """The metrics of a multi-task archive as a whole (an experiment's ``summary.json`` holds them too)."""

    tasks: int
    tasks_solved: int
    tasks_solved_pct: float
    solutions: int
    solutions_per_solved_task: float
    elites: int
    qd_score: float


class Metrics(ArchiveMetrics):
    """The metrics of a multi-task archive (``per_task``: when its tasks are given)."""

    per_task: NotRequired[List[TaskMetrics]]


def summarize(archive: MultiTaskArchive, tasks: Optional[Sequence[Task]] = None,
              n_cells: Optional[Mapping[str, int]] = None) -> Metrics:
    """Return the metrics of a :class:`MultiTaskArchive` (``n_cells``: hands -> reference cells)."""
    sols = archive.solutions_per_task()
    solved = int((sols > 0).sum())
    n = len(archive)
    out: Metrics = {
        'tasks': n,
        'tasks_solved': solved,
        'tasks_solved_pct': 100.0 * solved / n if n else 0.0,
        'solutions': int(sols.sum()),
        'solutions_per_solved_task': float(sols.sum()) / solved if solved else 0.0,
        'elites': archive.n_elites(),
        'qd_score': float(sum(a.qd_score() for a in archive.archives)),
    }
    if tasks is not None:
        per: List[TaskMetrics] = []
        for t, a in zip(tasks, archive.archives):
            row: TaskMetrics = {'task': t.index, 'situation': t.situation, 'hands': t.hands, 'elites': len(a),
                                'solutions': len(a.solutions()), 'qd_score': a.qd_score()}
            if n_cells:
                row['coverage'] = len(a) / n_cells[t.hands]
            per.append(row)
        out['per_task'] = per
    return out


def progress_row(archive: MultiTaskArchive, evaluations: int) -> CurvePoint:
    """Return a point of the progress curve: evaluations, % solved, solutions per solved task."""
    sols = archive.solutions_per_task()
    solved = int((sols > 0).sum())
    return {'evaluations': int(evaluations),
            'tasks_solved_pct': 100.0 * solved / len(archive) if len(archive) else 0.0,
            'solutions_per_solved_task': float(sols.sum()) / solved if solved else 0.0}
