"""The classifiers of the reflex: scikit-learn estimators by name, a constant prior, and a seed ensemble.

One classifier fitted with one random state is one draw: with about a hundred training situations, the
gradient-boosting model's early-stopping split and the MLP's initial weights moved the share of held-out
situations the policy saved by up to 20 points from seed to seed. An :class:`Ensemble` averages the
probabilities of the same classifier fitted with several seeds, which removes most of that spread (and the
need to be lucky with one seed) at the price of fitting it several times.
"""

from typing import Any, List, Protocol, Sequence

import numpy as np

ESTIMATORS = ('hgb', 'hgb_smooth', 'mlp', 'logistic')


class Classifier(Protocol):
    """A fitted binary classifier: a scikit-learn estimator, a :class:`Constant` or an :class:`Ensemble`."""

    def predict_proba(self, x: np.ndarray) -> np.ndarray:
        """Return (n, 2) probabilities of the negative and the positive class of the rows of ``x``."""


class Constant:
    """A classifier that always predicts its training prior (a hand set with a single class)."""

    def __init__(self, p: float) -> None:
        """Predict probability ``p`` of the positive class for every row."""
        self.p = float(p)

    def predict_proba(self, x: np.ndarray) -> np.ndarray:
        """Return (n, 2) probabilities."""
        n = np.asarray(x).shape[0]
        return np.column_stack([np.full(n, 1.0 - self.p), np.full(n, self.p)])


class Ensemble:
    """The mean probability of fitted classifiers (the same estimator fitted with different seeds)."""

    def __init__(self, members: Sequence[Classifier]) -> None:
        """Average ``members`` (fitted classifiers with ``predict_proba``); at least one."""
        if not members:
            raise ValueError('an ensemble needs at least one member')
        self.members: List[Classifier] = list(members)

    def predict_proba(self, x: np.ndarray) -> np.ndarray:
        """Return (n, 2) probabilities, the mean of the members'."""
        p = np.mean([np.asarray(m.predict_proba(x)[:, 1], dtype=float) for m in self.members], axis=0)
        return np.column_stack([1.0 - p, p])


def make_estimator(name: str, seed: int = 0) -> Any:
    """Return an unfitted scikit-learn classifier: 'hgb', 'hgb_smooth', 'mlp' or 'logistic'.

    'hgb_smooth' is gradient boosting held back (small trees, large leaves, strong L2, few slow steps): with tens
    of training situations the situation features overfit, and grouped validation on unseen situations scored
    the default 'hgb' worse than the constant prior in log loss.
    """
    from sklearn.ensemble import HistGradientBoostingClassifier
    from sklearn.linear_model import LogisticRegression
    from sklearn.neural_network import MLPClassifier
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler
    if name == 'hgb':
        return HistGradientBoostingClassifier(max_iter=150, learning_rate=0.1, max_leaf_nodes=15,
                                              l2_regularization=1.0, random_state=seed)
    if name == 'hgb_smooth':
        return HistGradientBoostingClassifier(max_iter=60, learning_rate=0.05, max_leaf_nodes=7, min_samples_leaf=200,
                                              l2_regularization=10.0, random_state=seed)
    if name == 'mlp':
        return make_pipeline(StandardScaler(), MLPClassifier(hidden_layer_sizes=(64, 64), alpha=1e-3,
                                                             max_iter=200, random_state=seed))
    if name == 'logistic':
        return make_pipeline(StandardScaler(), LogisticRegression(C=1.0, max_iter=2000))
    raise ValueError(f'unknown estimator {name!r}; known: {", ".join(ESTIMATORS)}')


def fit(name: str, x: np.ndarray, y: np.ndarray, seed: int = 0, ensemble: int = 1) -> Classifier:
    """Fit estimator ``name`` on (x, y); ``ensemble`` > 1: that many seeds from ``seed * ensemble`` on, averaged.

    One class only gives a :class:`Constant` (its prior). Seeds of different ``seed`` never overlap, so that
    ensembles of seeds 0, 1, ... are independent draws.
    """
    import warnings
    from sklearn.exceptions import ConvergenceWarning
    if ensemble < 1:
        raise ValueError(f'ensemble must be >= 1, got {ensemble}')
    if len(np.unique(y)) < 2:
        return Constant(float(y.mean()) if len(y) else 0.0)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', ConvergenceWarning)    # the MLP's iteration cap: validation judges it
        if ensemble == 1:
            return make_estimator(name, seed).fit(x, y)
        return Ensemble([make_estimator(name, seed * ensemble + k).fit(x, y) for k in range(ensemble)])
