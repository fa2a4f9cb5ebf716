"""The gap between a simulation and logged trials, measured against the trials' own
repeatability.

Definitions (per trial i, channel c, over the analysis window of N samples at instants tau):

- repeatability of a set S of repeated trials (same maneuver, obstacle and speed set, each
  registered to the others on its own front-contact event), per channel and instant:
  ``s²_S,c(tau)``, the variance across the set's trials at tau (each trial evaluated there by a
  cubic spline), smoothed over :data:`SMOOTH` s and floored at the sensor's noise variance. The
  spread of repeated trials is far from uniform in time: at an impact, trial-to-trial timing
  and speed scatter make it tens of times the quiet approach's, which is the sensor noise;
- normalised gap of a trial: ``g_i = mean over c and tau of (x_i - sim_i)² / s²_S(i)(tau) - 1``:
  0 means the simulation is as close to the trial, instant by instant, as the set's trials are
  to their mean (a model that gets each trial's speed right does a little better: negative
  values), 1 means twice the mean-square residual the repeatability allows;
- dataset gap: the mean of ``g_i`` over the trials, with a bootstrap interval over trials;
- systematic gap (:func:`systematic_gap`): the mean over trials, channels and instants of
  the residual's part common to a set's trials, squared, in the same units: the mean over
  pairs of different trials of the product of their residuals. Independent scatter (noise,
  nuisances) contributes nothing to it on average, whatever its size, so data with no
  missing cause give about 0 on it (a little above: what the refitted factors leave of the
  robot's own departure from its nominal parameters), where the gap itself sits below 0 (a
  simulation at a trial's own speed follows it better than the other repeats do).

Where there are no repeats (a set of one), ``s²`` falls back to the declared or estimated
sensor noise variance, and the report says so.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import CubicSpline  # type: ignore[import-untyped]

FloatArray = NDArray[np.float64]


def mse(a: FloatArray, b: FloatArray) -> FloatArray:
    """Mean-square difference per channel (last axis: time)."""
    d = np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)
    return np.mean(d * d, axis=-1)


def on_grid(tau_from: FloatArray, x: FloatArray, tau_to: FloatArray) -> FloatArray:
    """Channels ``x`` (channels x time, at ``tau_from``) evaluated at ``tau_to`` by a cubic
    spline (natural ends); points outside ``tau_from`` take the end values."""
    spline = CubicSpline(tau_from, x, axis=-1, bc_type="natural", extrapolate=False)
    out = spline(np.clip(tau_to, tau_from[0], tau_from[-1]))
    return np.asarray(out, dtype=np.float64)


#: Width of the moving average over the variance profile, s (five logger periods at 200 Hz
#: either side: with ten trials the raw variance at one instant scatters by about half its
#: value).
SMOOTH = 0.05


@dataclass(frozen=True)
class VarianceProfile:
    """``s²(tau)`` of one set per channel on a uniform grid (see the module docs)."""

    grid: FloatArray
    variance: FloatArray  # channels x grid
    trials: int
    source: str  # "repeats" or "sensor_noise"

    def at(self, tau: FloatArray) -> FloatArray:
        """The profile at ``tau`` (channels x len(tau)), linear between grid points."""
        return np.vstack([np.interp(tau, self.grid, v) for v in self.variance])


def variance_profile(taus: Sequence[FloatArray], traces: Sequence[FloatArray],
                     grid: FloatArray, noise_variance: FloatArray) -> VarianceProfile:
    """The repeatability profile of a set of trials (``traces[k]``: channels x time on
    ``taus[k]``) on ``grid``; with fewer than two trials, the noise variance everywhere."""
    floor = np.asarray(noise_variance, dtype=np.float64)[:, None]
    if len(traces) < 2:
        return VarianceProfile(grid, np.repeat(floor, grid.size, axis=1), len(traces),
                               "sensor_noise")
    on = np.array([on_grid(t, x, grid) for t, x in zip(taus, traces, strict=True)])
    var = on.var(axis=0, ddof=1)
    dt = float(grid[1] - grid[0])
    half = max(1, int(round(SMOOTH / dt / 2)))
    kernel = np.ones(2 * half + 1) / (2 * half + 1)
    padded = np.pad(var, ((0, 0), (half, half)), mode="edge")
    smooth = np.vstack([np.convolve(v, kernel, mode="valid") for v in padded])
    return VarianceProfile(grid, np.maximum(smooth, floor), len(traces), "repeats")


@dataclass(frozen=True)
class SetRepeatability:
    """``s²`` per channel of one set of repeated trials, and how it was obtained."""

    variance: FloatArray
    pairs: int
    source: str  # "repeats" or "sensor_noise"


def repeatability(taus: Sequence[FloatArray], traces: Sequence[FloatArray],
                  noise_variance: FloatArray) -> SetRepeatability:
    """``s²`` of a set of trials (each ``traces[k]`` channels x time on its grid
    ``taus[k]``); with fewer than two trials, ``noise_variance``."""
    n = len(traces)
    if n < 2:
        return SetRepeatability(np.asarray(noise_variance, dtype=np.float64), 0, "sensor_noise")
    vals = []
    for i in range(n):
        for j in range(i + 1, n):
            other = on_grid(taus[j], traces[j], taus[i])
            vals.append(mse(traces[i], other) / 2.0)
    var = np.median(np.asarray(vals), axis=0)
    # A set of identical traces (no noise at all) must not give a zero scale.
    floor = np.asarray(noise_variance, dtype=np.float64)
    return SetRepeatability(np.maximum(var, floor), len(vals), "repeats")


def normalised_gap(data: FloatArray, sim: FloatArray, variance: FloatArray) -> FloatArray:
    """``mean((data - sim)² / s²) - 1`` per channel for one trial; ``variance`` is per channel
    (shape (channels,)) or per channel and instant (the shape of ``data``)."""
    v = np.asarray(variance, dtype=np.float64)
    if v.ndim == 1:
        v = v[:, None]
    d = np.asarray(data, dtype=np.float64) - np.asarray(sim, dtype=np.float64)
    return np.mean(d * d / v, axis=-1) - 1.0


def shared_energy(residuals: FloatArray) -> FloatArray:
    """Per trial of one set (``residuals``: n x channels x time on one grid, in
    repeatability units), the jackknife pseudo-value ``2 c_i - U`` of the set's U-statistic
    ``U = sum_{i != j} <r_i r_j> / (n (n - 1))``, with ``c_i = <r_i mean_{j != i} r_j>`` and
    ``<>`` the mean over channels and instants. Their mean is ``U``: an unbiased estimate of
    the squared departure common to the trials when their own scatter is independent between
    them, whatever its size; a bootstrap over them gives its interval (the pseudo-values
    carry the U-statistic's variance, the ``c_i`` alone a quarter of it)."""
    r = np.asarray(residuals, dtype=np.float64)
    if r.ndim != 3 or r.shape[0] < 2:
        raise ValueError(f"shared_energy: expected n >= 2 trials x channels x time, got "
                         f"shape {r.shape}")
    n = r.shape[0]
    others = (r.sum(axis=0)[None] - r) / (n - 1)
    c = np.mean(r * others, axis=(1, 2))
    return np.asarray(2.0 * c - c.mean(), dtype=np.float64)


@dataclass(frozen=True)
class Systematic:
    """The systematic gap of a dataset: the mean over its trials of :func:`shared_energy`,
    its bootstrap interval over trials (as the gap's), and each set's value."""

    value: float
    interval: tuple[float, float]
    per_set: dict[str, float]


def systematic_gap(sets: dict[str, FloatArray], *, level: float = 0.95, resamples: int = 2000,
                   seed: int = 0) -> Systematic:
    """:class:`Systematic` of ``sets`` (name: n x channels x time residuals, as
    :func:`shared_energy` takes them); sets of one trial say nothing about what repeats share
    and are left out."""
    usable = {g: r for g, r in sets.items() if len(r) >= 2}
    if not usable:
        raise ValueError("systematic_gap: no set with two or more trials")
    values = {g: shared_energy(r) for g, r in usable.items()}
    m, lo, hi = bootstrap_mean(np.concatenate(list(values.values())), level=level,
                               resamples=resamples, seed=seed)
    return Systematic(m, (lo, hi), {g: float(v.mean()) for g, v in values.items()})


def bootstrap_mean(values: FloatArray, *, level: float = 0.95, resamples: int = 2000,
                   seed: int = 0) -> tuple[float, float, float]:
    """Mean of ``values`` and its percentile bootstrap interval at ``level``: (mean, lo, hi).
    Deterministic for a seed."""
    v = np.asarray(values, dtype=np.float64)
    if v.size == 0:
        raise ValueError("bootstrap_mean: no values")
    if v.size == 1:
        return float(v[0]), float(v[0]), float(v[0])
    rng = np.random.default_rng(seed)
    means = v[rng.integers(0, v.size, size=(resamples, v.size))].mean(axis=1)
    a = (1.0 - level) / 2.0
    lo, hi = np.quantile(means, [a, 1.0 - a])
    return float(v.mean()), float(lo), float(hi)
