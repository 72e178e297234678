"""The reflex model's metadata: ``ReflexModel.meta``, kept in the model file and written beside it as JSON.

:func:`.training.train` records the training rows and situations, per hand set the classifier and view it
chose, with the validation scores it chose them by, the validation grids, the recipe (classifier seeds,
smoothing) and the hand rule; a caller adds the size of a learning-curve point (:class:`ExtraMeta`), and
bench/policy.py the figures of the model it saves (``bench_policy``).
"""

from typing import Dict, List, NotRequired, Optional, TypedDict, Union


class CvScore(TypedDict):
    """Grouped cross-validation of one view and estimator (:func:`.training.validate`)."""

    top1: Optional[float]           # None: no validation situation with a saved row
    log_loss: float
    auc: float


class PolicyScore(TypedDict):
    """What the policy of one view and estimator does on the validation grids (:func:`.grid_validation.policy_score`).

    ``saved`` of the ``avoidable`` situations, their ``share`` and the mean within-situation ``rank_auc`` (None
    when no situation is avoidable, or none has a contact that does not save).
    """

    saved: int
    avoidable: int
    share: Optional[float]
    rank_auc: Optional[float]


#: A hand set's validation scores by ``'view/estimator'``: cross-validation's or the validation grids' (empty when
#: the choice was forced).
Validation = Union[Dict[str, CvScore], Dict[str, PolicyScore]]


class HandMeta(TypedDict):
    """The classifier of one hand set: what it was trained on and how it was chosen."""

    estimator: str                  # an estimators.ESTIMATORS name, or 'constant' (its rows all of one class)
    view: str
    rows: int
    saved_rows: int
    situations: int
    situations_saved: int
    validation: Validation
    selected_by: str                # 'forced', 'grid validation' or 'grouped cross-validation'
    candidates: int
    grid_candidates: int


class GridValidationMeta(TypedDict):
    """The validation grids the model was chosen on: their situations and the episodes they cost."""

    situations: int
    episodes: int


class HandRuleMeta(TypedDict):
    """The hand rule of the model and how it was chosen: 'forced', or the situations each rule saves."""

    chosen: str
    validation: Union[str, Dict[str, int]]


class BenchPolicyMeta(TypedDict):
    """bench/policy.py's figures of the model it saves (its ``policy.json`` values of these names)."""

    train_episodes: int
    evals_per_task: int
    avoided_pct_of_avoidable: Dict[str, Optional[float]]


class ExtraMeta(TypedDict, total=False):
    """What a caller of :func:`.training.train` adds to the metadata: the size of a learning-curve point."""

    train_situations: int


class TrainedOn(TypedDict):
    """The first keys of a model's metadata: the training set, each hand set's classifier, when and how long."""

    family: str
    rows: int
    situations: int
    situation_keys: List[List[int]]     # [situation seed, id] of each training situation
    hands: Dict[str, HandMeta]
    trained_at: str                     # UTC, ISO 8601
    train_seconds: float


class ModelMeta(TrainedOn, ExtraMeta):
    """A model's metadata as :func:`.training.train` writes it: :class:`TrainedOn`'s keys, then these.

    ``train_situations`` (:class:`ExtraMeta`) comes after ``grid_validation``.
    """

    grid_validation: NotRequired[GridValidationMeta]
    ensemble: int
    smoothing: Dict[str, float]
    hand_rule: NotRequired[HandRuleMeta]
    bench_policy: NotRequired[BenchPolicyMeta]
