"""What an experiment reports: its progress while it runs, ``summary.json`` and ``archives.json``."""

from typing import Dict, List, TypedDict

from mtmb_ros.qd.archive import EliteJson
from mtmb_ros.qd.metrics import ArchiveMetrics, CurvePoint, TaskMetrics


class Progress(CurvePoint):
    """The counts of a running experiment (the optimizer's progress message)."""

    budget: int
    tasks: int
    tasks_solved: int
    evaluations_per_second: float       # over this run (not the runs it resumed)
    running: int


class Summary(ArchiveMetrics):
    """``summary.json``: the experiment, its metrics, statuses and timings, the progress curve, each task."""

    algorithm: str
    seed: int
    situation_seed: int
    family: str
    budget: int
    planned_evaluations: int
    evaluations: int
    state: str
    statuses: Dict[str, int]
    mean_episode_wall_time: float
    reused_episodes: int
    evaluations_per_second: float
    resumed_from: int
    curve: List[CurvePoint]
    per_task: List[TaskMetrics]


class TaskArchive(TypedDict):
    """A task's archive as ``archives.json`` holds it."""

    task: int
    situation: int
    hands: str
    elites: List[EliteJson]
