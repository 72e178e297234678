"""A fixed, seeded set of episodes for speed benchmarks (bench/episode_cost.py, bench/episode_profile.py).

Situations of the comparison's sample, right-hand and both-hands tasks alternately, commands uniform over the
scenario's command box: the mix of an experiment's random initialisation, the same list for every tree and
configuration measured against each other.
"""

from typing import List, Sequence, TypedDict

import numpy as np

from mtmb_ros.qd.behavior import BehaviorSpace

BOX = BehaviorSpace()       # the scenario's default command box


class SeededEpisode(TypedDict):
    """An episode of the set: a situation of the sample, a hand set and a command in wall units."""

    situation: int
    hands: str
    command: List[float]


def seeded_episodes(n: int, situations: int, seed: int, command_x: Sequence[float] = BOX.x_range,
                    command_z: Sequence[float] = BOX.z_range) -> List[SeededEpisode]:
    """Return ``n`` episodes ``{'situation', 'hands', 'command'}`` drawn from ``seed`` (hand sets alternate)."""
    rng = np.random.default_rng(seed)
    lo = np.array([command_x[0], command_z[0]] * 2)
    hi = np.array([command_x[1], command_z[1]] * 2)
    out: List[SeededEpisode] = []
    for k in range(int(n)):
        hands = 'right' if k % 2 == 0 else 'both'
        c = rng.uniform(lo, hi)[:2 if hands == 'right' else 4]
        out.append({'situation': int(rng.integers(situations)), 'hands': hands, 'command': [float(x) for x in c]})
    return out
