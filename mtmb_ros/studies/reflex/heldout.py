"""The learned reflex measured on held-out situations, D-Reflex's way and two wider ways, with 95% intervals.

A held-out situation's every contact of two grids was simulated: D-Reflex's 21 x 21 right-hand grid and the
B^4 both-hands grid (``bench/policy_grids.py --grid 21 --both-grid 4``). The policy is asked once per
situation for its best right-hand and both-hands contacts among those grids, and three measures are counted:

- ``dreflex``: D-Reflex's test rule (resibots/d-reflex, ``prepare_test_set``). A situation is avoidable when
  some right-hand cell saves with its whole 3 x 3 neighbourhood (:func:`.candidates.robustly_avoidable`); the
  measure is the share of those whose right-hand pick saves. The headline.
- ``wider``: avoidable when any contact of either grid saves; the share whose pick under the policy's hand
  rule (the more probable of its two contacts, or one hand set) saves.
- ``both``: avoidable with both hands when some both-hands contact saves; the share whose both-hands pick
  saves (what the policy gives when it offers both hands first).

``random`` beside each is the mean share of saving contacts over the same situations: what a uniformly drawn
contact of that hand set's grid achieves (for ``wider``, of the two grids pooled). Intervals are Wilson's
(``scipy.stats.binomtest``).
"""

from dataclasses import dataclass
from typing import Dict, List, Mapping, Optional, Sequence, Tuple, TypedDict

import numpy as np

from mtmb_ros.reflex import candidates
from mtmb_ros.reflex.candidates import robustly_avoidable
from mtmb_ros.reflex.data import GridRecord
from mtmb_ros.reflex.model import ReflexModel
from mtmb_ros.scenario.situation import ScenarioConfig
from . import store

MEASURES = ('dreflex', 'wider', 'both')


class Pick(TypedDict):
    """What the policy picks on one situation: whether its right-hand and both-hands picks save, and its rule's."""

    right: bool
    both: bool
    hands: str          # the hand set its hand rule offers first
    best: bool          # whether that one saves


class Measure(TypedDict):
    """One measure over the held-out situations (:func:`measure`): the avoidable ones saved, with a 95% interval."""

    hits: int
    avoidable: int
    pct: Optional[float]            # None: none avoidable
    ci95: List[float]               # [] when none is avoidable
    random_pct: Optional[float]     # a uniformly drawn contact's mean share


class Paired(TypedDict):
    """Two policies' picks compared on one measure (:func:`paired`): saved by both, by one only, McNemar's p."""

    both_save: int
    a_only: int
    b_only: int
    p: float


@dataclass
class HeldOut:
    """Held-out situations: features (n, F), right-hand outcomes on the G x G grid (n, G^2), both-hands (n, B)."""

    features: np.ndarray
    right: np.ndarray
    both: np.ndarray
    right_grid: np.ndarray
    both_grid: np.ndarray
    n_right: int

    def __post_init__(self) -> None:
        """Check the shapes: one outcome per situation and grid contact."""
        self.features = np.atleast_2d(np.asarray(self.features, dtype=float))
        n = len(self.features)
        self.right = np.asarray(self.right, dtype=bool).reshape(n, -1)
        self.both = np.asarray(self.both, dtype=bool).reshape(n, -1)
        for name, out, grid in (('right', self.right, self.right_grid), ('both', self.both, self.both_grid)):
            if out.shape[1] != len(grid):
                raise ValueError(f'{name} outcomes have {out.shape[1]} contacts a situation, the grid {len(grid)}')
        if self.n_right ** 2 != len(self.right_grid):
            raise ValueError(f'the right-hand grid has {len(self.right_grid)} contacts, not {self.n_right}^2')

    @classmethod
    def from_records(cls, records: Sequence[GridRecord], right_grid: np.ndarray, both_grid: np.ndarray,
                     n_right: int) -> 'HeldOut':
        """Build it from outcome-store records ('features', 'right', 'both')."""
        return cls(np.array([r['features'] for r in records], dtype=float),
                   np.array([r['right'] for r in records], dtype=bool).reshape(len(records), -1),
                   np.array([r['both'] for r in records], dtype=bool).reshape(len(records), -1),
                   np.asarray(right_grid, dtype=float),
                   np.asarray(both_grid, dtype=float), int(n_right))

    def __len__(self) -> int:
        """Return the number of situations."""
        return len(self.features)


def from_store(root: str, key: str, order: Sequence[Sequence[int]], scenario: ScenarioConfig, n_right: int = 21,
               n_both: int = 4) -> HeldOut:
    """Return the held-out situations ``order`` ([seed, situation] pairs) from the outcome store, in that order.

    ``scenario`` gives the grids' command ranges; ``ValueError`` names the situations the store lacks.
    """
    recs: Dict[Tuple[int, int], GridRecord] = {}
    for seed in sorted({int(s) for s, _ in order}):
        recs.update({(seed, i): r for i, r in store.read(root, key, seed, n_right, n_both).items()})
    missing = [list(k) for k in order if (int(k[0]), int(k[1])) not in recs]
    if missing:
        raise ValueError(f'the store {root} lacks held-out situations {missing[:5]} ({len(missing)} in all)')
    return HeldOut.from_records([recs[(int(s), int(i))] for s, i in order],
                                candidates.grid('right', scenario, n_right), candidates.grid('both', scenario, n_both),
                                n_right)


def _index(grid: np.ndarray, command: Sequence[float]) -> int:
    """Return the grid contact nearest to ``command`` (the policy answers with one of the grid's)."""
    return int(np.argmin(np.abs(grid - np.asarray(command, dtype=float)).max(axis=1)))


def picks(policy: ReflexModel, held: HeldOut) -> List[Pick]:
    """Ask ``policy`` (its ``select(features, candidates)``) for every situation.

    Returns, per situation, whether each of its picks saves and which hand set its rule chose.
    """
    out: List[Pick] = []
    for i, x in enumerate(held.features):
        sel = policy.select(x, {'right': held.right_grid, 'both': held.both_grid})
        r = bool(held.right[i, _index(held.right_grid, sel.right.command)])
        b = bool(held.both[i, _index(held.both_grid, sel.both.command)])
        hands = sel.best.hands
        out.append({'right': r, 'both': b, 'hands': hands, 'best': r if hands == 'right' else b})
    return out


def interval(hits: int, n: int) -> List[float]:
    """Return the 95% Wilson interval of ``hits`` of ``n``, in percent ([] when n is 0)."""
    if not n:
        return []
    from scipy.stats import binomtest
    ci = binomtest(int(hits), int(n)).proportion_ci(method='wilson')
    return [round(100.0 * ci.low, 1), round(100.0 * ci.high, 1)]


def measure(held: HeldOut, chosen: Sequence[Pick]) -> Dict[str, Measure]:
    """Return the three measures (hits, avoidable, percent, 95% interval, random share) from :func:`picks`."""
    if len(chosen) != len(held):
        raise ValueError(f'{len(chosen)} picks for {len(held)} situations')
    hits = {m: 0 for m in MEASURES}
    shares: Dict[str, List[float]] = {m: [] for m in MEASURES}
    for i, c in enumerate(chosen):
        for name, avoidable, hit, share in _cases(held, i, c):
            if avoidable:
                hits[name] += bool(hit)
                shares[name].append(float(share))
    out: Dict[str, Measure] = {}
    for name in MEASURES:
        n, k = len(shares[name]), hits[name]
        out[name] = {'hits': k, 'avoidable': n, 'pct': round(100.0 * k / n, 1) if n else None,
                     'ci95': interval(k, n),
                     'random_pct': round(100.0 * float(np.mean(shares[name])), 1) if n else None}
    return out


def _cases(held: HeldOut, i: int, c: Pick) -> Tuple[Tuple[str, bool, bool, float], ...]:
    """Return, per measure, whether situation ``i`` is avoidable, whether pick ``c`` saves it, a random share."""
    right, both = held.right[i], held.both[i]
    pooled = (right.sum() + both.sum()) / (right.size + both.size)
    return (('dreflex', robustly_avoidable(right, held.n_right), bool(c['right']), float(right.mean())),
            ('wider', bool(right.any() or both.any()), bool(c['best']), float(pooled)),
            ('both', bool(both.any()), bool(c['both']), float(both.mean())))


def paired(held: HeldOut, a: Sequence[Pick], b: Sequence[Pick]) -> Dict[str, Paired]:
    """Return, per measure, two policies' picks compared on the same situations (McNemar's exact test).

    ``a_only`` and ``b_only`` count the avoidable situations that one pick saves and the other does not; ``p`` is
    the two-sided binomial test of those discordant pairs at one half (1.0 when there are none).
    """
    if not len(a) == len(b) == len(held):
        raise ValueError(f'{len(a)} and {len(b)} picks for {len(held)} situations')
    from scipy.stats import binomtest
    counts = {m: [0, 0, 0] for m in MEASURES}              # both save, a only, b only
    for i in range(len(held)):
        for (name, avoidable, hit_a, _), (_, _, hit_b, _) in zip(_cases(held, i, a[i]), _cases(held, i, b[i])):
            if avoidable and (hit_a or hit_b):
                counts[name][0 if hit_a and hit_b else 1 if hit_a else 2] += 1
    out: Dict[str, Paired] = {}
    for name, (same, k_a, k_b) in counts.items():
        p = binomtest(k_a, k_a + k_b).pvalue if k_a + k_b else 1.0
        out[name] = {'both_save': same, 'a_only': k_a, 'b_only': k_b, 'p': round(float(p), 4)}
    return out


def encode(chosen: Sequence[Pick]) -> Dict[str, str]:
    """Return :func:`picks` compactly, for a published file: '0'/'1' strings and the hand sets as 'r'/'b'."""
    return {'right': ''.join('1' if c['right'] else '0' for c in chosen),
            'both': ''.join('1' if c['both'] else '0' for c in chosen),
            'hands': ''.join('r' if c['hands'] == 'right' else 'b' for c in chosen)}


def decode(encoded: Mapping[str, str]) -> List[Pick]:
    """Return the picks of :func:`encode`'s strings (a recount's input to :func:`measure`)."""
    out: List[Pick] = []
    for r, b, h in zip(encoded['right'], encoded['both'], encoded['hands']):
        hands = 'right' if h == 'r' else 'both'
        out.append({'right': r == '1', 'both': b == '1', 'hands': hands, 'best': (r if h == 'r' else b) == '1'})
    return out
