"""Choosing the reflex model on dense-grid validation situations: the policy measured as it is used.

Grouped cross-validation on the training archives (:func:`mtmb_ros.reflex.training.validate`) scores a model on
the commands each validation situation's MAP-Elites run evaluated, and those cluster where its archive found
solutions. The policy instead picks the best-scored contact of a dense grid. On the Talos held-out sets the two
disagreed: the view and estimator that cross-validation ranked first were among the worst on the grids.

A :class:`GridValidation` holds situations of another seed whose every grid contact was simulated, like the
held-out ones; :func:`policy_score` is what the policy achieves on them: the avoidable situations (some grid
contact saves) whose best-scored grid contact saves. Its ties are broken by how well the model ranks the
saving contacts of a situation above the others (the mean within-situation AUC), a smoother measure of the
same thing. The grids' episodes are part of what the model cost.

Which of its two contacts the policy offers first (:data:`HAND_RULES`) is chosen the same way: the two hand
sets' classifiers are fitted apart, so "the more probable" compares two differently calibrated models, and
on the validation grids it sometimes did worse than either hand set alone (:func:`hand_rule_scores`).
"""

from dataclasses import dataclass
from typing import Dict, Mapping, Sequence

import numpy as np

from .data import GridRecord, HANDS, outcomes
from .meta import PolicyScore

#: How the policy's best contact is chosen: the more probable of the two, or always one hand set.
HAND_RULES = ('probability', 'right', 'both')


@dataclass
class GridValidation:
    """Validation situations: their features (n, F) and, per hand set, its grid (G, d) and outcomes (n, G)."""

    features: np.ndarray
    grids: Dict[str, np.ndarray]
    saved: Dict[str, np.ndarray]

    def __post_init__(self) -> None:
        """Check that every hand set has a grid and an outcome per situation and grid contact."""
        self.features = np.atleast_2d(np.asarray(self.features, dtype=float))
        n = len(self.features)
        for h in HANDS:
            if h not in self.grids or h not in self.saved:
                raise ValueError(f'grid validation has no {h} grid or outcomes')
            self.grids[h] = np.asarray(self.grids[h], dtype=float)
            self.saved[h] = np.asarray(self.saved[h], dtype=bool)
            if self.saved[h].shape != (n, len(self.grids[h])):
                raise ValueError(f'{h} outcomes have shape {self.saved[h].shape}, expected {(n, len(self.grids[h]))}'
                                 ' (situations x grid contacts)')

    @classmethod
    def from_records(cls, records: Sequence[GridRecord], grids: Mapping[str, np.ndarray]) -> 'GridValidation':
        """Build it from grid records (``evaluation.test_grid``: 'features', 'right', 'both')."""
        saved = {h: np.array([outcomes(r, h) for r in records], dtype=bool).reshape(len(records), -1) for h in HANDS}
        return cls(np.array([r['features'] for r in records], dtype=float), {h: grids[h] for h in HANDS}, saved)

    def __len__(self) -> int:
        """Return the number of validation situations."""
        return len(self.features)

    @property
    def episodes(self) -> int:
        """Return the episodes its grids cost."""
        return int(sum(self.saved[h].size for h in HANDS))


def policy_score(p: np.ndarray, saved: np.ndarray) -> PolicyScore:
    """Return what picking the highest ``p`` of each row does: ``saved`` of ``avoidable`` rows, the share, the AUC.

    ``p`` and ``saved`` are (situations, grid contacts). ``rank_auc`` is the mean, over the avoidable rows with
    a contact that does not save, of the chance that a saving contact scores above a non-saving one (ties half).
    """
    p, saved = np.asarray(p, dtype=float), np.asarray(saved, dtype=bool)
    rows = np.flatnonzero(saved.any(axis=1))
    hits = int(saved[rows, np.argmax(p[rows], axis=1)].sum()) if len(rows) else 0
    aucs = []
    for k in rows:
        pos, neg = p[k, saved[k]], p[k, ~saved[k]]
        if len(neg):
            aucs.append(float(((pos[:, None] > neg[None, :]).mean() + 0.5 * (pos[:, None] == neg[None, :]).mean())))
    return {'saved': hits, 'avoidable': int(len(rows)), 'share': hits / len(rows) if len(rows) else None,
            'rank_auc': float(np.mean(aucs)) if aucs else None}


def best(scores: Mapping[str, PolicyScore]) -> str:
    """Return the ``view/estimator`` key that saves the most validation situations (then rank AUC, then name)."""
    return min(scores, key=lambda k: (-(scores[k]['saved'] or 0), -(scores[k]['rank_auc'] or 0.0), k))


def hand_rule_scores(p: Mapping[str, np.ndarray], saved: Mapping[str, np.ndarray]) -> Dict[str, int]:
    """Return, per hand rule, the situations whose best contact under it saves them.

    ``p[hands]`` and ``saved[hands]`` are (situations, grid contacts) of each hand set's grid.
    """
    top = {h: np.argmax(p[h], axis=1) for h in HANDS}
    rows = np.arange(len(top['right']))
    hit = {h: saved[h][rows, top[h]] for h in HANDS}
    by_p = np.asarray(p['both'], dtype=float).max(axis=1) > np.asarray(p['right'], dtype=float).max(axis=1)
    return {'probability': int(np.where(by_p, hit['both'], hit['right']).sum()),
            'right': int(hit['right'].sum()), 'both': int(hit['both'].sum())}


def best_rule(scores: Mapping[str, int]) -> str:
    """Return the hand rule that saves the most (ties: the order of :data:`HAND_RULES`)."""
    return min(HAND_RULES, key=lambda r: (-scores[r], HAND_RULES.index(r)))
