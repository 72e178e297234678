"""The reflex model: P(saved | situation features, hand set, command), and the policy that uses it.

One classifier per hand set (a right-hand command has 2 values, a both-hands one 4) over the inputs of a
*view* (:mod:`.views`: the situation features and the command, the command alone, or the command and how far
it is from where the hands are on the wall); :func:`.training.train` chooses and fits them.

The policy (:meth:`ReflexModel.select`) scores candidate commands (a dense grid over the command space and
the commands that saved a training situation) and returns the best right-hand and the best both-hands
contact with their predicted probabilities.

The model file is a joblib pickle (load only files you trust: unpickling runs code) holding the estimators,
the candidates and the training metadata, with the format, scikit-learn and numpy versions it was written
with; :func:`load_model` refuses another format or scikit-learn release. The metadata is also written beside
it as ``<file>.json``.
"""

from dataclasses import dataclass, field
import json
import os
import platform
from typing import Any, cast, Dict, List, Optional, Tuple

import numpy as np
from numpy.typing import ArrayLike

from . import features as feat
from . import reach, robust, views as vw
from .data import HANDS
from .estimators import Classifier, ESTIMATORS  # noqa: F401 (the estimators' names, as the benches read them here)
from .grid_validation import HAND_RULES
from .meta import ModelMeta

FORMAT = 'mtmb_ros reflex model 3'


class ModelFileError(ValueError):
    """A model file that cannot be used (missing, unreadable, another format or library version)."""


@dataclass
class Choice:
    """A contact of one hand set and its predicted probability of saving the robot."""

    hands: str
    command: Tuple[float, ...]
    probability: float


@dataclass
class Selection:
    """What the policy answers: the best right-hand and both-hands contacts, and which of the two to use."""

    right: Choice
    both: Choice
    rule: str = 'probability'

    @property
    def best(self) -> Choice:
        """Return the contact of the model's hand rule (:data:`.grid_validation.HAND_RULES`).

        'probability': the more probable one (the right hand on a tie: one hand is simpler); or one hand set.
        """
        if self.rule in HANDS:
            return self.right if self.rule == 'right' else self.both
        return self.both if self.both.probability > self.right.probability else self.right


@dataclass
class ReflexModel:
    """A trained reflex: per hand set a classifier, its view and its candidate commands, with the training metadata."""

    feature_names: List[str]
    estimators: Dict[str, Classifier]
    candidates: Dict[str, np.ndarray]
    meta: ModelMeta
    views: Dict[str, str] = field(default_factory=lambda: {h: 'situation' for h in HANDS})
    hand_rule: str = 'probability'
    smoothing: Dict[str, float] = field(default_factory=lambda: {h: 0.0 for h in HANDS})

    def probabilities(self, features: ArrayLike, hands: str, commands: ArrayLike) -> np.ndarray:
        """Return P(saved) of each command (rows of ``commands``) of ``hands`` in the situation ``features``."""
        x = feat.check(features, self.feature_names)
        d = 2 if hands == 'right' else 4
        c = np.asarray(commands, dtype=float).reshape(-1, d)
        view = self.views[hands]
        hw = reach.hands_on_wall(x, self.feature_names) if view.startswith('reach') else None
        inputs = vw.inputs(view, x, c, self.feature_names, hw)
        return np.asarray(self.estimators[hands].predict_proba(inputs)[:, 1], dtype=float)

    def scores(self, features: ArrayLike, hands: str, commands: ArrayLike) -> np.ndarray:
        """Return what the policy ranks commands of ``hands`` by: P(saved), averaged over a neighbourhood.

        The neighbourhood is :mod:`.robust`'s, of ``smoothing[hands]`` metres (0: the probability itself),
        within the range of the model's candidates.
        """
        c = np.asarray(commands, dtype=float).reshape(-1, 2 if hands == 'right' else 4)
        box = self.candidates[hands]
        return robust.scores(lambda pts: self.probabilities(features, hands, pts), c,
                             float(self.smoothing.get(hands, 0.0)), box.min(axis=0), box.max(axis=0))

    def choose(self, features: ArrayLike, hands: str, candidates: Optional[ArrayLike] = None) -> Choice:
        """Return the candidate of ``hands`` with the highest score (the model's candidates by default).

        Its probability is that score: with smoothing, the mean P(saved) around the contact.
        """
        c = self.candidates[hands] if candidates is None else np.asarray(candidates, dtype=float)
        p = self.scores(features, hands, c)
        k = int(np.argmax(p))
        return Choice(hands, tuple(float(v) for v in c[k]), float(p[k]))

    def select(self, features: ArrayLike, candidates: Optional[Dict[str, ArrayLike]] = None) -> Selection:
        """Return the best right-hand and both-hands contacts for the situation ``features``."""
        candidates = candidates or {}
        right, both = (self.choose(features, h, candidates.get(h)) for h in HANDS)
        return Selection(right, both, self.hand_rule)

    # -- file ------------------------------------------------------------------------------------------
    def save(self, path: str) -> None:
        """Write the model file ``path`` and its metadata ``path + '.json'``."""
        import joblib
        import sklearn
        payload = {'format': FORMAT, 'versions': versions(sklearn.__version__),
                   'feature_names': list(self.feature_names), 'estimators': self.estimators,
                   'candidates': {h: np.asarray(c, dtype=float) for h, c in self.candidates.items()},
                   'views': dict(self.views), 'hand_rule': self.hand_rule, 'smoothing': dict(self.smoothing),
                   'meta': self.meta}
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
        tmp = path + '.tmp'
        joblib.dump(payload, tmp, compress=3)
        os.replace(tmp, path)
        with open(path + '.json', 'w') as f:
            json.dump({'format': FORMAT, 'versions': payload['versions'], 'feature_names': self.feature_names,
                       'candidates': {h: len(c) for h, c in self.candidates.items()}, 'views': self.views,
                       'hand_rule': self.hand_rule, 'smoothing': self.smoothing, 'meta': self.meta},
                      f, indent=1, default=_jsonable)


def versions(sklearn_version: str) -> Dict[str, str]:
    """Return the library versions a model file records."""
    return {'scikit-learn': sklearn_version, 'numpy': np.__version__, 'python': platform.python_version()}


def load_model(path: str) -> ReflexModel:
    """Load a model file; raise :class:`ModelFileError` saying why it cannot be used."""
    import joblib
    import sklearn
    if not path:
        raise ModelFileError('no model file given')
    if not os.path.isfile(path):
        raise ModelFileError(f'model file {path!r} does not exist')
    try:
        payload = joblib.load(path)
    except Exception as e:     # noqa: B902 (a corrupt pickle can raise anything; the caller gets one error)
        raise ModelFileError(f'model file {path!r} is unreadable ({type(e).__name__}: {e})') from None
    if not isinstance(payload, dict) or payload.get('format') != FORMAT:
        got = payload.get('format') if isinstance(payload, dict) else type(payload).__name__
        raise ModelFileError(f'model file {path!r} has format {got!r}, expected {FORMAT!r}')
    written = str((payload.get('versions') or {}).get('scikit-learn', '?'))
    # Estimators pickled by another scikit-learn release may load and predict wrongly: same major.minor only.
    if written.split('.')[:2] != sklearn.__version__.split('.')[:2]:
        raise ModelFileError(f'model file {path!r} was written with scikit-learn {written}, this is '
                             f'{sklearn.__version__}: retrain it')
    est, cand, views = payload.get('estimators') or {}, payload.get('candidates') or {}, payload.get('views') or {}
    missing = [h for h in HANDS if h not in est or h not in cand or views.get(h) not in vw.VIEWS]
    if missing:
        raise ModelFileError(f'model file {path!r} has no model for {", ".join(missing)}')
    rule = payload.get('hand_rule', 'probability')       # files written before the rule was chosen: the old one
    if rule not in HAND_RULES:
        raise ModelFileError(f'model file {path!r} has hand rule {rule!r}; known: {", ".join(HAND_RULES)}')
    try:
        smoothing = checked_smoothing(payload.get('smoothing'))
    except ValueError:
        raise ModelFileError(f'model file {path!r} has smoothing {payload.get("smoothing")!r}; expected metres >= 0 '
                             'per hand set') from None
    # The metadata is what training wrote in a file of this format (a dict of JSON values).
    meta = cast(ModelMeta, dict(payload.get('meta') or {}))
    return ReflexModel(list(payload.get('feature_names') or ()), est,
                       {h: np.asarray(c, dtype=float) for h, c in cand.items()}, meta,
                       {h: str(views[h]) for h in HANDS}, rule, smoothing)


def checked_smoothing(smoothing: Any) -> Dict[str, float]:
    """Return the smoothing sigma (m) of each hand set (0 where missing); raise ValueError unless all are >= 0."""
    try:
        out = {h: float((smoothing or {}).get(h, 0.0)) for h in HANDS}
    except (TypeError, ValueError, AttributeError):
        raise ValueError(f'smoothing must map hand sets to metres, got {smoothing!r}') from None
    if not all(np.isfinite(v) and v >= 0 for v in out.values()):
        raise ValueError(f'smoothing must be metres >= 0, got {smoothing!r}')
    return out


def _jsonable(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


def one_thread() -> Any:
    """Limit scikit-learn's OpenMP and BLAS pools to one thread; return the limit (a context manager).

    On these small sets a team of threads gives nothing, and on a machine whose cores are busy its threads
    spin waiting for each other: one ``select`` of a gradient-boosting model cost about 1 s of CPU with the
    default team there, 2 ms with one thread. threadpoolctl only sees the libraries loaded when it is called,
    so scikit-learn's OpenMP runtime is loaded first.
    """
    import sklearn.ensemble  # noqa: F401 (loads the OpenMP runtime that the limit must see)
    from threadpoolctl import threadpool_limits
    return threadpool_limits(limits=1)
