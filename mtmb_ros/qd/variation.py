"""Variation operators on normalised genomes (in [0, 1]^n; children are clipped to the bounds).

``sbx``: bounded simulated binary crossover (Deb & Agrawal 1995; eta 10 as pymap_elites' default), each gene
crossed with probability ``sbx_rate``, then polynomial mutation (Deb, eta ``mutation_eta``) of each gene with
probability ``mutation_rate``: the paper's "traditional cross-over and mutation". Two copies of one elite
(a task with a single elite) therefore still give a new command.
``iso_dd``: the Iso+LineDD operator of Vassiliades & Mouret (2018), ``x + sigma_iso N(0, I) +
sigma_line N(0, 1) (y - x)``, as pymap_elites' ``iso_dd`` (sigma_iso 0.01, sigma_line 0.2).
"""

from dataclasses import dataclass
import math
from typing import Any, Mapping, Optional

import numpy as np
from numpy.typing import ArrayLike

from mtmb_ros.params import from_mapping

OPERATORS = ('sbx', 'iso_dd')


@dataclass
class VariationConfig:
    """Parameters of the variation operator (config section ``variation``)."""

    operator: str = 'sbx'
    sbx_eta: float = 10.0
    sbx_rate: float = 1.0          # probability that a gene is crossed
    mutation_eta: float = 20.0
    mutation_rate: float = 0.25    # probability that a gene is mutated (1 / 4 genes)
    sigma_iso: float = 0.01
    sigma_line: float = 0.2

    @classmethod
    def from_dict(cls, d: Optional[Mapping[str, Any]]) -> 'VariationConfig':
        """Build from a mapping; unknown keys and bad values raise ``ValueError``."""
        cfg: VariationConfig = from_mapping(cls, d, 'variation')
        return cfg

    def validate(self) -> None:
        """Raise ``ValueError`` for an unknown operator or an out-of-range value."""
        if self.operator not in OPERATORS:
            raise ValueError(f'variation: operator must be one of {list(OPERATORS)}, got {self.operator!r}')
        for k in ('sbx_eta', 'mutation_eta', 'sigma_iso', 'sigma_line'):
            v = getattr(self, k)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f'variation: {k} must be finite and >= 0, got {v}')
        for k in ('sbx_rate', 'mutation_rate'):
            v = getattr(self, k)
            if not 0 <= v <= 1:
                raise ValueError(f'variation: {k} must be in [0, 1], got {v}')


def sbx(x: ArrayLike, y: ArrayLike, eta: float, rate: float, rng: np.random.Generator) -> np.ndarray:
    """One child of the bounded SBX crossover of ``x`` and ``y`` (arrays in [0, 1])."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    n = x.size
    u, pick, cross = rng.random(n), rng.random(n), rng.random(n) < rate
    lo, hi = np.minimum(x, y), np.maximum(x, y)
    span = hi - lo
    cross &= span > 1e-14
    child = np.where(rng.random(n) < 0.5, x, y)     # genes not crossed come from either parent
    if not cross.any():
        return child
    lo, hi, span, u, pick = lo[cross], hi[cross], span[cross], u[cross], pick[cross]
    e = 1.0 / (eta + 1.0)
    out = []
    for beta in (1.0 + 2.0 * lo / span, 1.0 + 2.0 * (1.0 - hi) / span):   # room below lo, above hi
        alpha = 2.0 - beta ** -(eta + 1.0)
        bq = np.where(u <= 1.0 / alpha, (u * alpha) ** e, (1.0 / (2.0 - u * alpha)) ** e)
        out.append(bq)
    c1 = 0.5 * (lo + hi - out[0] * span)
    c2 = 0.5 * (lo + hi + out[1] * span)
    child[cross] = np.where(pick < 0.5, c1, c2)
    return np.clip(child, 0.0, 1.0)


def polynomial_mutation(x: ArrayLike, eta: float, rate: float, rng: np.random.Generator) -> np.ndarray:
    """Bounded polynomial mutation of each gene of ``x`` (in [0, 1]) with probability ``rate``."""
    x = np.array(x, dtype=float)
    n = x.size
    mutate = rng.random(n) < rate
    u = rng.random(n)
    e = 1.0 / (eta + 1.0)
    d1, d2 = x, 1.0 - x
    left = 2.0 * u + (1.0 - 2.0 * u) * (1.0 - d1) ** (eta + 1.0)
    right = 2.0 * (1.0 - u) + 2.0 * (u - 0.5) * (1.0 - d2) ** (eta + 1.0)
    dq = np.where(u < 0.5, left ** e - 1.0, 1.0 - right ** e)
    return np.clip(np.where(mutate, x + dq, x), 0.0, 1.0)


def iso_dd(x: ArrayLike, y: ArrayLike, sigma_iso: float, sigma_line: float,
           rng: np.random.Generator) -> np.ndarray:
    """Iso+LineDD child of ``x`` toward ``y``."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    z = x + sigma_iso * rng.standard_normal(x.size) + sigma_line * rng.standard_normal() * (y - x)
    return np.clip(z, 0.0, 1.0)


def vary(x: ArrayLike, y: ArrayLike, cfg: VariationConfig, rng: np.random.Generator) -> np.ndarray:
    """Child of parents ``x`` and ``y`` by the operator of ``cfg`` (a :class:`VariationConfig`)."""
    if cfg.operator == 'sbx':
        return polynomial_mutation(sbx(x, y, cfg.sbx_eta, cfg.sbx_rate, rng), cfg.mutation_eta,
                                   cfg.mutation_rate, rng)
    return iso_dd(x, y, cfg.sigma_iso, cfg.sigma_line, rng)
