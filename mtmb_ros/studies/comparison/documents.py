"""The JSON documents of a comparison campaign, as :mod:`campaign` and its report write and read them.

``campaign.json`` (:class:`CampaignJson`), ``provenance.json`` (:class:`Provenance`), ``stability-<rule>.json``
(:class:`StabilityFile`) and ``comparison-<rule>.json`` (:class:`CampaignComparison`: :mod:`stats`'s comparison
plus the per-task table, the decision and the transfer). The keys are in the order the files hold them.
"""

from typing import Any, Dict, List, NotRequired, Optional, Tuple, TypedDict

from mtmb_ros.experiment.situations import FolderSituation
from .stats import Comparison, Described, MannWhitney


class CampaignJson(TypedDict):
    """``campaign.json``: the configuration as requested and as merged at creation, the situations, when."""

    requested: Dict[str, Any]           # the YAML mapping of the file and overrides that made the campaign
    config: Dict[str, Any]              # the whole configuration mapping at creation (defaults merged in)
    situations: List[FolderSituation]
    created: str


class Estimate(TypedDict):
    """The campaign's size and cost so far (:func:`campaign.estimate`)."""

    planned_episodes: int
    episodes_left: int
    simulated: int                      # logged episodes whose wall time the mean is of
    mean_episode_s: Optional[float]
    hours_left: Optional[float]
    processes: int


class JobResult(TypedDict):
    """What a job of the campaign did (:func:`campaign.run_job`): its state, evaluations, episodes, minutes."""

    job: str
    state: str
    evaluations: int
    simulated: int
    minutes: float


class CampaignRun(TypedDict):
    """A run of ``bench/comparison.py`` on the folder (``estimate_at_start``: absent from the first runs)."""

    commit: Optional[str]
    dirty: Optional[bool]
    processes: int
    started: str
    elapsed_s: float
    estimate_at_start: NotRequired[Optional[Estimate]]


class Provenance(TypedDict):
    """``provenance.json`` of a campaign: every run that worked on it."""

    runs: List[CampaignRun]


class StabilityEpisode(TypedDict):
    """A solution re-run with the longer timeout: what ended it (status, time, the stop's event)."""

    situation: int
    hands: str
    command: List[float]
    fitness: float
    status: str
    event: str
    wall_time: float


class LabelStability(TypedDict):
    """One label's stability: distinct solutions, re-run, fell before the timeout, the statuses of the falls."""

    distinct_solutions: int
    rerun: int
    fell: int
    share_fell: Optional[float]
    statuses_of_falls: Dict[str, int]


class StabilitySummary(TypedDict):
    """A rule set's stability check per label (:func:`campaign_stability.summary`)."""

    by_label: Dict[str, LabelStability]


class StabilityReport(StabilitySummary):
    """The stability check of a rule set as its report holds it: the timeout and the labels (no episodes)."""

    stability_time: float


class StabilityFile(TypedDict):
    """``stability-<rule>.json``: the timeout, the summary (absent while the check runs), every episode."""

    stability_time: float
    by_label: NotRequired[Dict[str, LabelStability]]
    episodes: List[StabilityEpisode]


class HandSet(TypedDict):
    """Both metrics on one hand set's tasks alone (:func:`campaign_report.by_hands`)."""

    tasks: int
    statistics: Dict[str, Dict[str, Described]]         # algorithm -> metric -> over its runs
    tests: Dict[str, Dict[str, MannWhitney]]            # metric -> algorithm -> the reference against it


class PerTaskCounts(TypedDict):
    """The per-task counts (``random_density`` with random search, ``mtmb_over_random`` with both)."""

    cells: Dict[str, List[float]]                       # algorithm -> mean solution cells per task
    solved_by: Dict[str, List[int]]                     # algorithm -> its runs that solved each task
    runs: Dict[str, int]
    random_density: NotRequired[List[Optional[float]]]
    mtmb_over_random: NotRequired[List[Optional[float]]]


class PerTask(PerTaskCounts):
    """The per-task table of a rule set's report (:func:`campaign_report.per_task`)."""

    by_hands: Dict[str, HandSet]


class BootstrapRatio(TypedDict):
    """The S ratio and its percentile interval over resampled situations (:func:`campaign_decision.bootstrap_ratio`)."""

    ratio: Optional[float]
    low: Optional[float]
    high: Optional[float]
    level: float
    resamples: int
    defined: int
    seed: int


class SolutionCells(TypedDict):
    """Solution cells summed over the tasks, per run of both algorithms, and their test."""

    values: Dict[str, List[int]]
    test: MannWhitney


class Decision(TypedDict):
    """The decision rule's verdict, its reasons and what they read (:func:`campaign_decision.decide`)."""

    verdict: str
    reasons: List[str]
    tasks_solved: MannWhitney
    solutions_per_solved_task: MannWhitney
    solution_cells: SolutionCells
    s_ratio: BootstrapRatio
    runs: NotRequired[Dict[str, List[int]]]     # label -> [runs read, runs planned] (campaign reports)


class TransferKind(TypedDict):
    """Children whose parents come from other situations (both, one) or their own: share and solution rates."""

    children: int
    share: Optional[float]
    solution_rate: Optional[float]
    random_density: Optional[float]


class Transfer(TypedDict):
    """Transfer between tasks read from MTMB-MAP-Elites' logged parents (:func:`campaign_decision.transfer`)."""

    children: int
    without_parents: int
    both_other: TransferKind
    one_other: TransferKind
    same: TransferKind


class RuleComparison(Comparison):
    """A rule set's comparison, effect sizes, per-task table, decision and transfer (with MTMB and random search)."""

    rule_set: str
    effect_sizes: Dict[str, Dict[str, Optional[float]]]  # metric -> algorithm -> Cliff's delta of the reference
    per_task: PerTask
    decision: Optional[Decision]
    transfer: NotRequired[Transfer]


class CampaignComparison(RuleComparison):
    """``comparison-<rule>.json``: the rule set's comparison, its episodes, the paper's figures, the stability."""

    evaluations: int
    episodes_simulated: int
    paper: Dict[str, Tuple[float, float, float, float]]
    stability: Optional[StabilityReport]
