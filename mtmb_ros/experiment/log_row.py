"""One line of an experiment's evaluation log: :class:`LogRow`, what is written and what a resume replays.

The line is compact JSON with the fields in the order of the dataclass; ``parents`` is absent from the lines
of logs written before the parents of an ask were logged (``LogRow.parents`` None). :meth:`LogRow.from_json`
keeps every value as it was read, so ``LogRow.from_json(line).to_json() == line`` for every line of a
published log (tested): a folder resumes on the same bytes.
"""

from dataclasses import dataclass
import json
from typing import Dict, List, NotRequired, Optional, Tuple, TypedDict

from mtmb_ros.qd.base import Outcome, Parent, ParentJson
from mtmb_ros.scenario.result import EpisodeResult, Points

#: The fields a line must have (``parents`` may be missing).
REQUIRED = ('n', 'ask', 'asked', 'task', 'situation', 'hands', 'origin', 'genome', 'command', 'fitness', 'status',
            'cells', 'reached', 'events', 'worker', 'episode', 'wall_time', 'time', 'insert')


class LogJson(TypedDict):
    """A log line as JSON (:func:`mtmb_ros.experiment.results.read_log`): :class:`LogRow`'s fields, in lists."""

    n: int
    ask: int
    asked: int
    task: int
    situation: int
    hands: str
    origin: str
    parents: NotRequired[List[ParentJson]]
    genome: List[float]
    command: List[float]
    fitness: float
    status: str
    cells: Optional[List[int]]
    reached: Dict[str, List[float]]
    events: List[str]
    worker: str
    episode: int
    wall_time: float
    time: float
    insert: str


@dataclass
class LogRow:
    """One evaluation told to the algorithm: the ask, its task and command, the result, who ran it, when."""

    n: int                                  # 1, 2, ... in the order the results were told
    ask: int                                # the ask's id
    asked: int                              # how many asks the algorithm had made when it was told
    task: int
    situation: int
    hands: str
    origin: str                             # how the ask was made: random, variation, grid
    parents: Optional[Tuple[Parent, ...]]   # the elites crossed (None: not logged, an older log)
    genome: Tuple[float, ...]
    command: Tuple[float, ...]              # in wall units
    fitness: float
    status: str
    cells: Optional[Tuple[int, ...]]
    reached: Points
    events: Tuple[str, ...]
    worker: str                             # the worker's namespace, 'in-process' or 'reused'
    episode: int                            # the worker's episode id
    wall_time: float                        # s the episode took
    time: float                             # the clock when it was told
    insert: str = ''                        # what the archive did with it (qd/archive.py)

    def outcome(self) -> Outcome:
        """Return what the algorithm is told."""
        return Outcome(self.fitness, self.cells, dict(self.reached), self.status)

    def result(self) -> EpisodeResult:
        """Return the episode's result as the row records it (for a sibling experiment that reuses it)."""
        return EpisodeResult(self.situation, self.hands, self.command, self.fitness, self.status, dict(self.reached),
                             self.cells, list(self.events), 0.0, episode=self.episode)

    def to_json(self) -> str:
        """Return the log line (compact JSON, no newline)."""
        d: Dict[str, object] = {'n': self.n, 'ask': self.ask, 'asked': self.asked, 'task': self.task,
                                'situation': self.situation, 'hands': self.hands, 'origin': self.origin}
        if self.parents is not None:
            d['parents'] = [p.to_dict() for p in self.parents]
        d.update(genome=list(self.genome), command=list(self.command), fitness=self.fitness, status=self.status,
                 cells=None if self.cells is None else list(self.cells),
                 reached={h: list(p) for h, p in self.reached.items()}, events=list(self.events),
                 worker=self.worker, episode=self.episode, wall_time=self.wall_time, time=self.time,
                 insert=self.insert)
        return json.dumps(d, separators=(',', ':'))

    @classmethod
    def from_json(cls, line: str) -> 'LogRow':
        """Return the row of a log line; ``ValueError`` names what is wrong with it."""
        d = json.loads(line)
        if not isinstance(d, dict):
            raise ValueError(f'an evaluation log line is a JSON object, got {type(d).__name__}')
        missing = [k for k in REQUIRED if k not in d]
        if missing:
            raise ValueError(f'evaluation log line {d.get("n", "?")}: no {", ".join(missing)}')
        parents = d.get('parents')
        try:
            return cls(d['n'], d['ask'], d['asked'], d['task'], d['situation'], d['hands'], d['origin'],
                       None if parents is None else tuple(_parent(p) for p in parents),
                       tuple(d['genome']), tuple(d['command']), d['fitness'], d['status'],
                       None if d['cells'] is None else tuple(d['cells']),
                       {h: tuple(p) for h, p in d['reached'].items()}, tuple(d['events']), d['worker'],
                       d['episode'], d['wall_time'], d['time'], d['insert'])
        except (AttributeError, KeyError, TypeError) as e:
            raise ValueError(f'evaluation log line {d.get("n", "?")}: malformed ({type(e).__name__}: {e})') from None


def _parent(d: ParentJson) -> Parent:
    cell = d['cell']
    return Parent(d['task'], None if cell is None else tuple(cell), d['evaluation'])


def rows_of(lines: List[str]) -> List[LogRow]:
    """Return the rows of complete log lines."""
    return [LogRow.from_json(line) for line in lines]
