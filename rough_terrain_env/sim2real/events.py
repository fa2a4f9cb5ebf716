"""Events found in logged traces: the onset of an obstacle contact, and the local time shift
of an event between two traces.

A trial is aligned with its simulation on an event found in the data itself (the front wheels'
first contact with the obstacle), never by averaging or cross-correlating whole traces, so
that a timing error of the model stays visible as a shift of the later events instead of being
absorbed by the alignment. The same detector, with the same threshold, runs on the data and on
the simulation, so any bias of the detector (it fires a little after the true contact, later
for a softer onset) is common to both.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Baseline:
    """The quiet level of a channel before an event: median and robust noise scale."""

    level: float
    sigma: float


def baseline(x: FloatArray, *, samples: int) -> Baseline:
    """Median and noise scale of the first ``samples`` values of ``x``.

    The scale is 1.4826 x the median absolute first difference over sqrt(2): for white noise
    it estimates the standard deviation, and a slow trend in the quiet segment (a drifting
    speed) does not inflate it the way a standard deviation would.
    """
    if samples < 8 or samples > x.size:
        raise ValueError(f"baseline needs 8 <= samples <= {x.size}, got {samples}")
    head = np.asarray(x[:samples], dtype=np.float64)
    if not np.all(np.isfinite(head)):
        raise ValueError("baseline: the quiet segment holds non-finite values")
    mad = np.median(np.abs(np.diff(head)))
    return Baseline(float(np.median(head)), float(1.4826 * mad / np.sqrt(2.0)))


def onset(t: FloatArray, x: FloatArray, *, level: float, threshold: float,
          start: float | None = None) -> float | None:
    """The first time at or after ``start`` where ``|x - level|`` reaches ``threshold``,
    linearly interpolated between the two samples around the crossing; None if it never does.

    ``t`` must be strictly increasing and as long as ``x``.
    """
    if t.shape != x.shape:
        raise ValueError(f"onset: t has shape {t.shape}, x {x.shape}")
    if not threshold > 0.0:
        raise ValueError(f"onset: threshold must be > 0, got {threshold}")
    dev = np.abs(np.asarray(x, dtype=np.float64) - level)
    first = 0 if start is None else int(np.searchsorted(t, start, side="left"))
    above = np.flatnonzero(dev[first:] >= threshold)
    if above.size == 0:
        return None
    i = first + int(above[0])
    if i == 0 or dev[i - 1] >= threshold:
        return float(t[i])
    frac = (threshold - dev[i - 1]) / (dev[i] - dev[i - 1])
    return float(t[i - 1] + frac * (t[i] - t[i - 1]))


def local_lag(a: FloatArray, b: FloatArray, dt: float, *, max_lag: float) -> float:
    """The shift (s) of ``b`` against ``a`` that best lines them up, within +-``max_lag``:
    the peak of their cross-correlation, refined by a parabola through the peak and its two
    neighbours. Positive: ``b``'s event comes later than ``a``'s.

    ``a`` and ``b`` are equal-length windows of two traces on the same time grid (step ``dt``),
    each with its mean removed here.
    """
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError(f"local_lag: windows must be equal 1-D arrays, got {a.shape}, {b.shape}")
    n = a.size
    k = int(round(max_lag / dt))
    if k < 1 or k >= n:
        raise ValueError(f"local_lag: max_lag {max_lag} s must span 1..{n - 1} samples")
    a0 = a - a.mean()
    b0 = b - b.mean()
    if not np.any(a0) or not np.any(b0):
        return 0.0
    lags = np.arange(-k, k + 1)
    c = np.array([float(np.dot(a0[max(0, -m):n - max(0, m)], b0[max(0, m):n - max(0, -m)]))
                  for m in range(-k, k + 1)])
    j = int(np.argmax(c))
    shift = float(lags[j])
    if 0 < j < c.size - 1:
        den = c[j - 1] - 2.0 * c[j] + c[j + 1]
        if den < 0.0:
            shift += 0.5 * (c[j - 1] - c[j + 1]) / den
    return shift * dt


def best_shift(tau: FloatArray, x: FloatArray, model: Callable[[FloatArray], FloatArray],
               *, window: tuple[float, float], max_shift: float, step: float) -> float:
    """The shift d (s) that minimises sum over the samples of ``x`` (channels x n, at ``tau``)
    inside ``window`` of |x(tau) - model(tau + d)|², searched on a grid of ``step`` within
    +-``max_shift`` and refined by a parabola through the best point and its neighbours.
    ``model`` maps an array of times of any shape to the channels at them (channels first),
    so that the whole grid is evaluated in one call.

    This registers an event found by :func:`onset` to well under a sample: at an impact the
    filtered trace rises by tens of m/s² within a few milliseconds, so a threshold crossing in
    10 mg of noise still leaves a few tenths of a millisecond, and that much misalignment
    alone would leave residuals of several m/s² on the impact's flanks.
    """
    sel = (tau >= window[0]) & (tau <= window[1])
    if np.count_nonzero(sel) < 2:
        return 0.0
    ts = tau[sel]
    xs = x[:, sel]
    shifts = np.arange(-max_shift, max_shift + 0.5 * step, step)
    grid = model(ts[None, :] + shifts[:, None])  # channels x shifts x samples
    cost = np.sum((xs[:, None, :] - grid) ** 2, axis=(0, 2))
    j = int(np.argmin(cost))
    d = float(shifts[j])
    if 0 < j < cost.size - 1:
        den = cost[j - 1] - 2.0 * cost[j] + cost[j + 1]
        if den > 0.0:
            d += 0.5 * step * (cost[j - 1] - cost[j + 1]) / den
    return d
