"""The optimizer's workers as plain state: who runs what, who is usable, which evaluations to take back.

No ROS and no clock of its own (every call that depends on time takes ``now``), so it is unit-tested with a
fake clock. The optimizer node feeds it what it sees on the graph (:meth:`WorkerPool.seen`), the services'
answers (:meth:`accepted`) and the results (:meth:`result`); :meth:`tick` returns the evaluations to take back
(the worker left the graph, or was silent for ``episode_timeout`` s). An evaluation that comes back is run
elsewhere first: its worker is benched for a while (longer after each failure in a row), the others go on.

A ``worker_timeout`` result (the worker's controller stopped answering) benches that worker too, so its re-run
goes to another worker at once instead of back to the same one.
"""

from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple, Union

from mtmb_ros.qd.base import Ask
from mtmb_ros.scenario.result import EpisodeResult, WORKER_TIMEOUT

BENCH_FIRST, BENCH_MAX = 2.0, 30.0       # s: a worker that failed waits 2, 4, 8 ... s, at most 30 s
#: What an answer or a result calls for: ``('result', ask, result)`` or ``('take_back', ask, why)``.
Action = Tuple[str, Ask, Union[EpisodeResult, str]]


@dataclass
class Slot:
    """One worker namespace."""

    name: str
    present: bool = True          # its service and result topic are on the graph
    ask: Optional[Ask] = None     # the evaluation it runs
    episode: Optional[int] = None     # its episode id, once the worker accepted it
    since: float = 0.0            # when the evaluation was assigned
    failures: int = 0             # refusals, timeouts and lost evaluations in a row
    benched_until: float = 0.0    # not given an evaluation before this time
    why: str = ''                 # the last failure
    early: Dict[int, EpisodeResult] = field(default_factory=dict)   # results that came before the service's answer


class WorkerPool:
    """Workers, their evaluations and their health."""

    def __init__(self, episode_timeout: float) -> None:
        self.episode_timeout = float(episode_timeout)
        self.slots: Dict[str, Slot] = {}

    # -- the graph ------------------------------------------------------------------------------------
    def seen(self, name: str, present: bool) -> bool:
        """Record whether worker ``name`` is on the graph (adds it the first time); return True if new."""
        new = name not in self.slots
        if new:
            self.slots[name] = Slot(name, present=present)
        else:
            self.slots[name].present = present
        return new

    def usable(self, now: float) -> List[str]:
        """Names of the workers that can take an evaluation now or are running one (what the status counts)."""
        return [s.name for s in self.slots.values() if s.present and (s.ask is not None or now >= s.benched_until)]

    def idle(self, now: float) -> List[str]:
        """Names of the workers to give an evaluation to, in the order they were found."""
        return [s.name for s in self.slots.values() if s.present and s.ask is None and now >= s.benched_until]

    def running(self) -> Dict[str, Ask]:
        """Return the evaluations currently out: {name: ask}."""
        return {s.name: s.ask for s in self.slots.values() if s.ask is not None}

    # -- one evaluation -------------------------------------------------------------------------------
    def assign(self, name: str, ask: Ask, now: float) -> None:
        """Give ``ask`` to idle worker ``name``."""
        s = self.slots[name]
        if s.ask is not None:
            raise ValueError(f'{name} already runs evaluation {s.ask.id}')
        s.ask, s.episode, s.since, s.early = ask, None, now, {}

    def accepted(self, name: str, ask: Ask, ok: bool, episode: int, message: str, now: float) -> Optional[Action]:
        """Take the worker's answer to ``assign``.

        Return ``('result', ask, result)`` if its result had already arrived, ``('take_back', ask, why)`` if it
        refused, or None (wait for the result). An answer about an evaluation the worker no longer runs is
        ignored.
        """
        s = self.slots.get(name)
        if s is None or s.ask is not ask or s.episode is not None:
            return None
        if not ok:
            self._bench(s, f'refused the episode ({message})', now)
            s.ask = None
            return ('take_back', ask, s.why)
        s.episode = episode
        early = s.early.pop(episode, None)
        s.early = {}
        if early is not None:
            return self._done(s, early, now)
        return None

    def result(self, name: str, episode: int, result: EpisodeResult, now: float) -> Optional[Action]:
        """Take a result of worker ``name``; return ``('result', ask, result)`` if it is the one awaited, else None."""
        s = self.slots.get(name)
        if s is None or s.ask is None:
            return None
        if s.episode is None:
            # Results and service answers travel on different DDS channels: keep it until the answer comes.
            s.early[episode] = result
            return None
        if episode != s.episode:
            return None
        return self._done(s, result, now)

    def _done(self, s: Slot, result: EpisodeResult, now: float) -> Action:
        ask, s.ask, s.episode = s.ask, None, None
        assert ask is not None, f'{s.name} has no evaluation running'
        if result.status == WORKER_TIMEOUT:
            self._bench(s, 'its controller did not answer (worker_timeout)', now)
        else:
            s.failures, s.why = 0, ''
        return ('result', ask, result)

    def _bench(self, s: Slot, why: str, now: float) -> None:
        s.failures += 1
        s.why = why
        s.benched_until = now + min(BENCH_MAX, BENCH_FIRST * 2 ** (s.failures - 1))

    def tick(self, now: float) -> List[Tuple[str, Ask, str]]:
        """Return ``[(name, ask, why)]``: the evaluations to take back (worker gone or silent too long)."""
        out = []
        for s in self.slots.values():
            if s.ask is None:
                continue
            if not s.present:
                why = 'left the graph'
            elif now - s.since > self.episode_timeout:
                why = f'no result after {self.episode_timeout:g} s'
            else:
                continue
            out.append((s.name, s.ask, why))
            self._bench(s, why, now)
            s.ask, s.episode = None, None
        return out

    def release_all(self) -> List[Tuple[str, Ask]]:
        """Forget every running evaluation (the experiment stopped); return them as ``[(name, ask)]``."""
        out = [(s.name, s.ask) for s in self.slots.values() if s.ask is not None]
        for s in self.slots.values():
            s.ask, s.episode, s.early = None, None, {}
        return out
