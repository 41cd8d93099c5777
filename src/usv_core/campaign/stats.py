"""Statistics of a campaign's results: per cell and level, the distribution of each metric; paired
ratios between levels of the paired factor with bootstrap 95 % intervals; means with bootstrap 95 %
intervals; proportions (collision, corridor exit) with Wilson 95 % intervals, and between two
paired levels the discordant counts with the exact McNemar test.

Paired ratio of a metric between level A and the reference level B in one cell: over the
replicates i where both ran, mean(A_i) / mean(B_i), its 95 % interval by the paired bootstrap
(scipy.stats.bootstrap, paired=True: the replicates are resampled as pairs; BCa, 2000 resamples,
seeded), and the median of the per-replicate ratios A_i / B_i.
"""
from __future__ import annotations

import dataclasses
import math
import warnings
from typing import Any, Iterable

import numpy as np
from scipy import stats as sps

BOOTSTRAP_RESAMPLES = 2000
Z95 = 1.959963984540054


@dataclasses.dataclass(frozen=True)
class Summary:
    n: int
    mean: float
    median: float
    p95: float


@dataclasses.dataclass(frozen=True)
class Interval:
    estimate: float
    low: float
    high: float
    n: int


def summary(values: Iterable[float]) -> Summary:
    v = np.array([x for x in values if x is not None and math.isfinite(x)], float)
    if v.size == 0:
        return Summary(0, math.nan, math.nan, math.nan)
    return Summary(int(v.size), float(v.mean()), float(np.median(v)), float(np.percentile(v, 95)))


def paired_ratio(a: Iterable[float], b: Iterable[float], seed: int = 0) -> tuple[Interval, float]:
    """(mean(a) / mean(b) with its paired-bootstrap 95 % interval, median of a_i / b_i) over the
    pairs where both values are finite."""
    pairs = [(x, y) for x, y in zip(a, b) if x is not None and y is not None
             and math.isfinite(x) and math.isfinite(y)]
    if not pairs:
        return Interval(math.nan, math.nan, math.nan, 0), math.nan
    x, y = (np.array(v, float) for v in zip(*pairs))
    estimate = float(x.mean() / y.mean()) if y.mean() != 0 else math.nan
    with np.errstate(divide="ignore", invalid="ignore"):
        ratios = x / y
    median = float(np.median(ratios[np.isfinite(ratios)])) if np.isfinite(ratios).any() else math.nan
    low = high = math.nan
    if len(x) >= 3 and np.ptp(x) + np.ptp(y) > 0 and y.mean() != 0:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = sps.bootstrap((x, y), lambda p, q, axis=-1: np.mean(p, axis) / np.mean(q, axis),
                                paired=True, vectorized=True, n_resamples=BOOTSTRAP_RESAMPLES,
                                confidence_level=0.95, method="BCa", random_state=np.random.default_rng(seed))
        low, high = float(res.confidence_interval.low), float(res.confidence_interval.high)
    return Interval(estimate, low, high, len(x)), median


def mean_interval(values: Iterable[float], seed: int = 0) -> Interval:
    """The mean of the finite values with its bootstrap 95 % interval (BCa, seeded)."""
    v = np.array([x for x in values if x is not None and math.isfinite(x)], float)
    if v.size == 0:
        return Interval(math.nan, math.nan, math.nan, 0)
    low = high = math.nan
    if v.size >= 3 and np.ptp(v) > 0:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = sps.bootstrap((v,), np.mean, vectorized=True, n_resamples=BOOTSTRAP_RESAMPLES,
                                confidence_level=0.95, method="BCa", random_state=np.random.default_rng(seed))
        low, high = float(res.confidence_interval.low), float(res.confidence_interval.high)
    return Interval(float(v.mean()), low, high, int(v.size))


def proportion(successes: int, n: int) -> Interval:
    """successes / n with the Wilson score 95 % interval."""
    if n == 0:
        return Interval(math.nan, math.nan, math.nan, 0)
    p = successes / n
    denom = 1 + Z95 ** 2 / n
    centre = (p + Z95 ** 2 / (2 * n)) / denom
    half = Z95 * math.sqrt(p * (1 - p) / n + Z95 ** 2 / (4 * n * n)) / denom
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == n else min(1.0, centre + half)
    return Interval(p, low, high, n)


@dataclasses.dataclass(frozen=True)
class Discordant:
    """Paired yes / no outcomes of a level A against the reference B over the same replicates."""
    only_a: int        # A yes, B no
    only_b: int        # B yes, A no
    both: int
    neither: int
    p_value: float     # exact two-sided McNemar (binomial on the discordant pairs; 1 without any)


def discordant(pairs: Iterable[tuple[bool, bool]]) -> Discordant:
    """The discordant counts of (A, B) outcome pairs and the exact McNemar p-value: twice the
    binomial(only_a + only_b, 1/2) tail of the smaller count, capped at 1."""
    pairs = [(bool(a), bool(b)) for a, b in pairs]
    only_a = sum(a and not b for a, b in pairs)
    only_b = sum(b and not a for a, b in pairs)
    both = sum(a and b for a, b in pairs)
    n = only_a + only_b
    p = 1.0 if n == 0 else min(1.0, 2.0 * float(sps.binom.cdf(min(only_a, only_b), n, 0.5)))
    return Discordant(only_a, only_b, both, len(pairs) - n - both, p)


def by_cell(rows: list[dict[str, Any]], paired: str) -> dict[tuple, dict[Any, dict[int, dict]]]:
    """cell key (the crossed factor values but the paired one) -> paired level -> replicate -> metrics."""
    out: dict[tuple, dict[Any, dict[int, dict]]] = {}
    for row in rows:
        if row["status"] != "ok":
            continue
        values = row["spec"]["values"]
        key = (row["cell"],)
        level = values.get(paired)
        out.setdefault(key, {}).setdefault(level, {})[row["replicate"]] = row["metrics"]
    return out


def metric_of(metrics: dict, name: str) -> float | None:
    value = metrics.get(name)
    if isinstance(value, bool):
        return float(value)
    return float(value) if isinstance(value, (int, float)) else None
