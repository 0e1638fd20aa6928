"""Imitation metrics: how well a predicted PID term follows its target.

All functions take pooled *segments*: a list of (prediction, target) pairs of 1-D arrays, one pair per
flight, so that a lag shift never pairs samples across two flights.

- Pearson r and NMSE are computed at zero lag, on every pooled sample.
  NMSE = mean((pred − target)²) / var(target): 1.0 is as good as predicting the target's mean.
- The best-fit lag L ∈ [0, max_lag] maximises the pooled correlation of pred[t + L] with target[t]: a
  positive L means the prediction lags the target by L samples.
- The amplitude ratio ("gain") is std(pred) / std(target) at zero lag.
- ``band_limit`` is the control-band filter used for ``d_band``: a 2nd-order Butterworth low-pass at
  20 Hz applied forward and backward (zero phase), to prediction and target alike.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np
from scipy.signal import butter, filtfilt

Segments = Sequence[tuple[np.ndarray, np.ndarray]]

D_BAND_CUTOFF_HZ = 20.0
D_BAND_ORDER = 2


@dataclass(frozen=True)
class TermScore:
    r: float
    nmse: float
    lag: int
    gain: float

    def as_dict(self) -> dict:
        """Plain values; an undefined figure (NaN: a constant target, such as yaw D with kd = 0) is None,
        so the JSON that carries it stays strict JSON (null, not NaN)."""
        return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in asdict(self).items()}


def _pool(segments: Segments, lag: int = 0) -> tuple[np.ndarray, np.ndarray]:
    preds, targets = [], []
    for pred, target in segments:
        n = len(target) - lag
        if n <= 1:
            continue
        preds.append(np.asarray(pred, dtype=np.float64)[lag : lag + n])
        targets.append(np.asarray(target, dtype=np.float64)[:n])
    if not preds:
        return np.empty(0), np.empty(0)
    return np.concatenate(preds), np.concatenate(targets)


def pearson(pred: np.ndarray, target: np.ndarray) -> float:
    pc = pred - pred.mean()
    tc = target - target.mean()
    denom = np.sqrt(np.dot(pc, pc) * np.dot(tc, tc))
    return float(np.dot(pc, tc) / denom) if denom > 0 else float("nan")


def best_lag(segments: Segments, max_lag: int = 50) -> int:
    """The lag in [0, max_lag] samples at which the prediction best correlates with the target."""
    best, best_r = 0, -np.inf
    for lag in range(max_lag + 1):
        pred, target = _pool(segments, lag)
        if len(target) < 2:
            break
        r = pearson(pred, target)
        if np.isfinite(r) and r > best_r:
            best, best_r = lag, r
    return best


def score_term(segments: Segments, max_lag: int = 50) -> TermScore:
    pred, target = _pool(segments)
    if len(target) < 2:
        raise ValueError("no samples to score")
    var = float(np.var(target))
    nmse = float(np.mean((pred - target) ** 2) / var) if var > 0 else float("nan")
    std_t = float(np.std(target))
    gain = float(np.std(pred) / std_t) if std_t > 0 else float("nan")
    return TermScore(r=pearson(pred, target), nmse=nmse, lag=best_lag(segments, max_lag), gain=gain)


def band_limit(x: np.ndarray, rate_hz: float, cutoff_hz: float = D_BAND_CUTOFF_HZ) -> np.ndarray:
    """Zero-phase low-pass: the control band in which a rate controller acts."""
    b, a = butter(D_BAND_ORDER, cutoff_hz / (rate_hz / 2.0))
    x = np.asarray(x, dtype=np.float64)
    pad = min(3 * max(len(a), len(b)), len(x) - 1)
    return filtfilt(b, a, x, padlen=pad)
