"""The intervals the zoo's tables give: a mean over training seeds with its bootstrap interval.

Intervals over seeds are percentile bootstrap intervals of the mean (``scipy.stats.bootstrap``, 10,000
resamples, fixed seed). rliable, which rl-zoo's ``--rliable`` plots use, computes the same stratified
bootstrap, but its release pins ``arch < 8``, and arch 7 does not import with pandas 3. A single
model's (or a controller's) success over episodes has its Wilson interval instead
(``EpisodeStats.summary``).
"""

from __future__ import annotations

import numpy as np
from scipy import stats as scipy_stats


def mean_interval(values: list[float] | np.ndarray, seed: int = 0) -> tuple[float, float, float]:
    """Mean and its 95% percentile-bootstrap interval (a single value is its own interval)."""
    values = np.asarray(values, dtype=float)
    mean = float(values.mean())
    if len(values) < 2 or np.all(values == values[0]):
        return mean, mean, mean
    result = scipy_stats.bootstrap(
        (values,), np.mean, n_resamples=10_000, confidence_level=0.95, method="percentile", random_state=seed
    )
    return mean, float(result.confidence_interval.low), float(result.confidence_interval.high)
