"""bench/policy.py's ``policy.json``: what the policy saves, its baselines, curve, spread and recipe, typed.

:func:`.policy_run.measure` makes it (the keys in the order they are written), :func:`.policy_report.report`
prints it, and bench/policy_pool.py pools several (its ``per_situation`` rows). The shares are percent of the
avoidable held-out situations, to 0.1, None where none is avoidable.
"""

from typing import Dict, List, Optional, TypedDict

from mtmb_ros.reflex.meta import Validation
from .curves import TrainingPoint


class Spread(TypedDict):
    """Per-seed shares (percent; None where nothing was avoidable) with their median, min and max."""

    seeds: int
    best_of: List[Optional[float]]
    median: Optional[float]
    min: Optional[float]
    max: Optional[float]


class SeedSpread(Spread):
    """The full-size model's share per classifier seed, and each seed's choice (``'view/estimator'`` per hand set)."""

    choices: List[Dict[str, str]]       # hand set -> 'view/estimator', and 'hand_rule' -> the rule


class Uncertainty(TypedDict):
    """The 95% intervals of the learned and the most frequent contact's shares, and their paired exact test."""

    best_of_ci95: Optional[List[float]]
    frequent_ci95: Optional[List[float]]
    learned_only: int
    frequent_only: int
    paired_p: float


class PolicyShares(TypedDict):
    """What the model trained on ``train_situations`` situations saves, per contact it offers."""

    train_situations: int
    train_rows: int
    grid_situations: int                # of them, dense-grid situations
    right: Optional[float]
    both: Optional[float]
    best_of: Optional[float]


class CurveRow(PolicyShares, TrainingPoint):
    """A learning-curve point: its model's shares, then its training episodes (and budget)."""


class Shares(TypedDict):
    """The shares over a subset of the avoidable situations (D-Reflex's test rule)."""

    avoidable: int
    right_pct: Optional[float]
    best_of_pct: Optional[float]
    frequent_right_pct: Optional[float]


class PatchShares(Shares):
    """The shares over the situations with a saving block of ``cells`` x ``cells`` grid cells."""

    cells: int


class DreflexShares(Shares):
    """The shares over D-Reflex's avoidable situations (a 3 x 3 saving neighbourhood), and over its block's."""

    patch: PatchShares


class Baselines(TypedDict):
    """The uniform random contact's shares (expectations over the grids) and the most frequent contact's."""

    random_pct: Optional[float]
    random_pct_by_hands: Dict[str, Optional[float]]
    frequent_pct: Optional[float]
    frequent_hands: str
    frequent_pct_by_hands: Dict[str, Optional[float]]
    frequent_contact: Dict[str, Optional[List[float]]]


class GridSets(TypedDict):
    """Dense-grid situation sets (``[seed, N]`` pairs): their situations and episodes."""

    sets: List[List[int]]
    situations: int
    episodes: int


class RecipeJson(TypedDict):
    """The training recipe as the command line gave it (None: chosen)."""

    view: Optional[str]
    estimator: Optional[str]
    ensemble: int
    smoothing: Dict[str, float]
    candidates: str
    hand_rule: Optional[str]


class Costs(TypedDict):
    """The training's recipe and cost: the grid training sets, the recipe, the validation grids, the episodes."""

    grid_training: Optional[GridSets]
    recipe: RecipeJson
    grid_validation: Optional[GridSets]
    training_cost_episodes: int


class PerSituation(TypedDict):
    """An avoidable held-out situation: which contacts save it (so that held-out sets pool)."""

    situation: int
    learned: bool
    frequent: bool
    right: bool
    dreflex: bool
    patch: bool
    learned_by_seed: List[bool]


class CurveBy(TypedDict):
    """How the learning curve's points were chosen: episode budgets or shares of the situations."""

    budgets: Optional[List[int]]
    budgets_below_one_situation: List[int]
    shares: Optional[int]
    counts: str


class PolicyJson(Costs, Baselines):
    """``policy.json``: the bench's row."""

    bench: str
    family: str
    train_situations: int
    train_episodes: int
    evals_per_task: int
    test_situations: int
    test_seed: int
    grid: int
    both_grid: int
    avoidable: int
    avoidable_right: int
    avoided_pct_of_avoidable: Dict[str, Optional[float]]    # right, both, best_of
    oracle_pct: Optional[float]
    dreflex: DreflexShares
    learning_curve: List[CurveRow]
    learning_curve_by: CurveBy
    uncertainty: Uncertainty
    per_situation: List[PerSituation]
    seed_spread: SeedSpread
    estimators: Dict[str, str]
    views: Dict[str, str]
    selected_by: Dict[str, str]
    hand_rule: str
    hand_rules: Dict[int, str]          # per training size (JSON: its string)
    validation: Dict[str, Validation]
    test_episodes: int
    minutes: float
