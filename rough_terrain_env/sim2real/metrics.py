"""Validation metrics from the literature: how well a candidate history matches a reference.

The sim-to-real tool reports these beside its own repeatability-normalised gap, "for
comparison with the literature":

* :func:`sprague_geers`: Sprague and Geers' magnitude, phase and comprehensive error factors
  (the 2004 form, with the arc-cosine phase);
* :func:`russell`: Russell's (1997) magnitude, phase and comprehensive error factors;
* :func:`theil_u`: Theil's inequality coefficient ``U = RMSE / (rms x + rms y)``;
* :func:`iso18571`: the ISO/TS 18571:2014 objective rating (corridor, phase, magnitude and
  slope scores, overall rating R and its grade), returned as an :class:`ISO18571Result`;
  :func:`iso18571_grade` maps a rating to its grade.

Conventions shared by every function:

* ``reference`` is the trusted history (the logged run), ``candidate`` the one being rated
  (the simulation). Theil's U, the phase factors and Russell's comprehensive factor are
  symmetric in the two; the others are relative to the reference.
* Both are 1-D sequences of real, finite numbers of the same length, sampled at the same
  uniform interval and in the same unit (any unit: every metric here is dimensionless and
  invariant to a common gain, so m/s² and g give the same numbers up to rounding).
* Bad input raises :class:`ValueError` naming the argument and the offending value.
* A reference that is zero (or, for the ISO slope score, flat) makes a relative error
  unbounded; each function documents the value it returns then instead of dividing by zero.

Every computation first multiplies both signals by the same power of two, chosen from their
largest magnitude: that is exact in floating point (so a common gain of a power of two gives
bit-identical results) and keeps squares and sums clear of overflow and underflow.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rough_terrain_env import _core

__all__ = [
    "ISO18571_CONSTANTS",
    "ErrorFactors",
    "Grade",
    "ISO18571Constants",
    "ISO18571Result",
    "iso18571",
    "iso18571_grade",
    "russell",
    "sprague_geers",
    "theil_u",
]

Array = NDArray[np.float64]
Grade = Literal["excellent", "good", "fair", "poor"]


class ErrorFactors(NamedTuple):
    """Magnitude, phase and comprehensive error factors (0 for a perfect match).

    A tuple, so ``m, p, c = sprague_geers(x, y)`` works.
    """

    magnitude: float
    """Magnitude factor M: > 0 when the candidate is larger than the reference."""
    phase: float
    """Phase factor P, 0 (in phase) to 1 (opposite)."""
    comprehensive: float
    """Comprehensive factor C, combining M and P."""


# --- input checks -----------------------------------------------------------------------------


def _as_signal(values: ArrayLike, name: str) -> Array:
    """``values`` as a 1-D float64 array, or a ValueError naming ``name``."""
    if np.iscomplexobj(values):
        raise ValueError(f"{name} must hold real numbers, got complex values")
    try:
        array = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be a 1-D array of real numbers: {error}") from error
    if array.ndim != 1:
        raise ValueError(f"{name} must be a 1-D array of samples, got shape {array.shape}")
    bad = np.flatnonzero(~np.isfinite(array))
    if bad.size:
        first = int(bad[0])
        raise ValueError(
            f"{name} must be finite: {name}[{first}] = {float(array[first])!r} "
            f"({bad.size} non-finite sample{'s' if bad.size > 1 else ''})"
        )
    return array


def _as_pair(reference: ArrayLike, candidate: ArrayLike, min_samples: int) -> tuple[Array, Array]:
    """Both signals checked, equal in length, at least ``min_samples`` long, scaled together
    by a power of two so that their largest magnitude lies in [0.5, 1)."""
    ref = _as_signal(reference, "reference")
    cand = _as_signal(candidate, "candidate")
    if ref.size != cand.size:
        raise ValueError(
            "reference and candidate must have the same length (resample them onto one "
            f"time base first): reference has {ref.size} samples, candidate {cand.size}"
        )
    if ref.size < min_samples:
        raise ValueError(
            f"reference and candidate need at least {min_samples} samples, got {ref.size}"
        )
    peak = max(float(np.max(np.abs(ref))), float(np.max(np.abs(cand))))
    if peak > 0.0:
        exponent = -math.frexp(peak)[1]  # np.ldexp: exact, even where 2**exponent overflows
        ref, cand = np.ldexp(ref, exponent), np.ldexp(cand, exponent)
    return ref, cand


def _as_interval(dt: float) -> float:
    """``dt`` as a positive finite number of seconds, or a ValueError naming it."""
    try:
        value = float(dt)
    except (TypeError, ValueError) as error:
        raise ValueError(f"dt must be the sample interval in s, got {dt!r}") from error
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"dt must be a finite sample interval > 0 s, got {dt!r}")
    return value


# --- Sprague & Geers, Russell, Theil -------------------------------------------------------------


def _mean_product(x: Array, y: Array) -> float:
    """mean(x * y), by numpy's pairwise sum (not BLAS: the same bits on any thread count)."""
    return float(np.mean(x * y))


def _energies(ref: Array, cand: Array) -> tuple[float, float, float]:
    """The mean products psi_mm, psi_cc, psi_mc of the reference m and the candidate c."""
    return _mean_product(ref, ref), _mean_product(cand, cand), _mean_product(ref, cand)


def _phase_factor(mm: float, cc: float, mc: float) -> float:
    """arccos(psi_mc / sqrt(psi_mm psi_cc)) / pi; 1/2 (no common component) when a signal is
    zero."""
    if mm == 0.0 or cc == 0.0:
        return 0.5
    cosine = min(1.0, max(-1.0, mc / math.sqrt(mm * cc)))
    return math.acos(cosine) / math.pi


def sprague_geers(reference: ArrayLike, candidate: ArrayLike) -> ErrorFactors:
    """Sprague and Geers' magnitude, phase and comprehensive error factors.

    Definition (Sprague and Geers, "A spectral-element method for modelling cavitation in
    transient fluid-structure interaction", Int. J. Numer. Meth. Engng 60, 2004, 2467-2499;
    restated by Schwer, "Validation metrics for response histories: perspectives and case
    studies", Engineering with Computers 23, 2007, 295-309). With the reference m, the
    candidate c and ``psi_xy = (1/T) integral of x(t) y(t) dt`` over the record::

        M = sqrt(psi_cc / psi_mm) - 1
        P = arccos(psi_mc / sqrt(psi_mm psi_cc)) / pi
        C = sqrt(M**2 + P**2)

    This is the 2004 form: the phase factor of Geers' 1984 metric (Shock and Vibration
    Bulletin 54) was ``1 - psi_mc / sqrt(psi_mm psi_cc)``; the arc cosine makes P the angle
    between the two histories, linear in a time shift of a sinusoid (a shift of phase angle
    ``phi`` in [0, pi] gives ``P = phi / pi``).

    Contract: the integrals are sums over the samples (the uniform sample interval cancels
    in every ratio, so no ``dt`` is needed). M >= -1, > 0 when the candidate carries more
    energy, ``M = a - 1`` for ``candidate = a * reference`` with a > 0 (and P = 0); P is in
    [0, 1]. All three are dimensionless and invariant to a gain common to both signals; 0 is
    a perfect match.

    Zero signals: both zero gives (0, 0, 0). A zero candidate against a non-zero reference
    gives M = -1 and a zero reference against a non-zero candidate M = inf; in both cases P
    is taken as 1/2 (a zero history shares no component with the other, as orthogonal
    histories do).

    Raises:
        ValueError: if the arguments are not 1-D, finite, real, of one length and non-empty.
    """
    ref, cand = _as_pair(reference, candidate, min_samples=1)
    mm, cc, mc = _energies(ref, cand)
    if mm == 0.0 and cc == 0.0:
        return ErrorFactors(0.0, 0.0, 0.0)
    magnitude = math.inf if mm == 0.0 else math.sqrt(cc / mm) - 1.0
    phase = _phase_factor(mm, cc, mc)
    return ErrorFactors(magnitude, phase, math.hypot(magnitude, phase))


def russell(reference: ArrayLike, candidate: ArrayLike) -> ErrorFactors:
    """Russell's magnitude, phase and comprehensive error factors.

    Definition (Russell, "Error measures for comparing transient data: Part I: development of
    a comprehensive error measure", Proc. 68th Shock and Vibration Symposium, 1997, 175-184;
    restated by Schwer 2007, see :func:`sprague_geers`). With the reference m, the candidate
    c and the same ``psi_xy`` as Sprague and Geers::

        m  = (psi_cc - psi_mm) / sqrt(psi_mm psi_cc)
        RM = sign(m) log10(1 + |m|)
        RP = arccos(psi_mc / sqrt(psi_mm psi_cc)) / pi
        RC = sqrt(pi / 4 (RM**2 + RP**2))

    Contract: sums over the samples as in :func:`sprague_geers`. RM is antisymmetric
    (swapping the signals flips its sign) and scaling the candidate up or down by the same
    factor gives opposite RM of equal size: ``candidate = a * reference`` gives
    ``RM = sign(a**2 - 1) log10(1 + |a - 1/a|)`` for a > 0. RP (the Sprague-Geers P) is in
    [0, 1]; RP and RC are symmetric. All dimensionless, invariant to a common gain, 0 for a
    perfect match.

    Zero signals: both zero gives (0, 0, 0); one zero signal gives RM = +inf (the candidate
    is the non-zero one) or -inf (the reference is), RP = 1/2 as in :func:`sprague_geers`,
    and RC = inf.

    Raises:
        ValueError: if the arguments are not 1-D, finite, real, of one length and non-empty.
    """
    ref, cand = _as_pair(reference, candidate, min_samples=1)
    mm, cc, mc = _energies(ref, cand)
    if mm == 0.0 and cc == 0.0:
        return ErrorFactors(0.0, 0.0, 0.0)
    if mm == 0.0 or cc == 0.0:
        magnitude = math.inf if mm == 0.0 else -math.inf
    else:
        relative = (cc - mm) / math.sqrt(mm * cc)
        magnitude = math.copysign(math.log10(1.0 + abs(relative)), relative)
    phase = _phase_factor(mm, cc, mc)
    return ErrorFactors(magnitude, phase, math.sqrt(math.pi / 4.0 * (magnitude**2 + phase**2)))


def theil_u(reference: ArrayLike, candidate: ArrayLike) -> float:
    """Theil's inequality coefficient U.

    Definition (Theil, "Economic Forecasts and Policy", 1961; the "U1" form)::

        U = sqrt(mean((c - m)**2)) / (sqrt(mean(m**2)) + sqrt(mean(c**2)))

    the root-mean-square error over the sum of the two root-mean-square values.

    Contract: symmetric; dimensionless; invariant to a common gain; in [0, 1], 0 for
    identical signals and 1 for ``candidate = -a * reference`` (a > 0) or a zero signal
    against a non-zero one. Two zero signals give 0 (they are identical).

    Raises:
        ValueError: if the arguments are not 1-D, finite, real, of one length and non-empty.
    """
    ref, cand = _as_pair(reference, candidate, min_samples=1)
    diff = cand - ref
    rmse = math.sqrt(_mean_product(diff, diff))
    denominator = math.sqrt(_mean_product(ref, ref)) + math.sqrt(_mean_product(cand, cand))
    if denominator == 0.0:
        return 0.0
    # The triangle inequality bounds U by 1; rounding may not.
    return min(1.0, rmse / denominator)


# --- ISO/TS 18571 ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class ISO18571Constants:
    """The constants of ISO/TS 18571:2014, as its open implementations give them."""

    time_step: float = 1e-4
    """Time step the metric is defined at, s (10 kHz); inputs are resampled to it."""
    a0: float = 0.05
    """Inner corridor half width, fraction of the reference's largest magnitude."""
    b0: float = 0.5
    """Outer corridor half width, fraction of the reference's largest magnitude."""
    k_z: float = 2.0
    """Exponent of the corridor score between the corridors."""
    eps_p: float = 0.2
    """Largest time shift, fraction of the record: the search stops there and E_P is 0."""
    k_p: float = 1.0
    """Exponent of the phase score."""
    eps_m: float = 0.5
    """Magnitude error at and beyond which E_M is 0."""
    k_m: float = 1.0
    """Exponent of the magnitude score."""
    eps_s: float = 2.0
    """Slope error at and beyond which E_S is 0."""
    k_s: float = 1.0
    """Exponent of the slope score."""
    dtw_band: float = 0.1
    """Sakoe-Chiba band of the time warping, fraction of the record (``|i - j| <
    ceil(dtw_band n)``)."""
    slope_window: int = 9
    """Samples of the centred moving average that smooths the derivatives."""
    w_z: float = 0.4
    """Weight of the corridor score in R."""
    w_p: float = 0.2
    """Weight of the phase score in R."""
    w_m: float = 0.2
    """Weight of the magnitude score in R."""
    w_s: float = 0.2
    """Weight of the slope score in R."""
    excellent: float = 0.94
    """R above this is graded excellent."""
    good: float = 0.8
    """R above this (up to ``excellent``) is graded good."""
    fair: float = 0.58
    """R above this (up to ``good``) is graded fair; at or below it, poor."""


ISO18571_CONSTANTS = ISO18571Constants()
"""The standard's values, used by :func:`iso18571` and :func:`iso18571_grade`."""

#: Fewest samples on the 1e-4 s grid: the shifted records keep at least 80 % of them and the
#: nine-point slope smoothing needs nine.
_ISO_MIN_SAMPLES = 16
#: Most samples on the grid (20 s): the warping's work grows as n**2, minutes at this size.
_ISO_MAX_SAMPLES = 200_001


@dataclass(frozen=True)
class ISO18571Result:
    """The ISO/TS 18571 rating of a candidate history against a reference."""

    rating: float
    """Overall rating R = 0.4 Z + 0.2 E_P + 0.2 E_M + 0.2 E_S, 0 to 1 (1: identical)."""
    grade: Grade
    """``"excellent"`` (R > 0.94), ``"good"`` (R > 0.80), ``"fair"`` (R > 0.58) or
    ``"poor"``."""
    corridor: float
    """Corridor score Z, 0 to 1."""
    phase: float
    """Phase score E_P, 0 to 1."""
    magnitude: float
    """Magnitude score E_M, 0 to 1."""
    slope: float
    """Slope score E_S, 0 to 1."""
    time_shift: float
    """Shift of the candidate that maximises the correlation, s: > 0 when the candidate lags
    (is late), < 0 when it leads."""
    correlation: float | None
    """Pearson correlation at that shift; None when it is undefined at every shift (a
    constant signal)."""
    magnitude_error: float
    """Magnitude error eps_M after the shift and the time warping (inf for a zero reference
    against a non-zero candidate)."""
    slope_error: float
    """Slope error eps_S after the shift (inf for a flat reference against a sloped
    candidate)."""
    n_samples: int
    """Samples of each signal on the standard's 1e-4 s grid."""


def iso18571_grade(rating: float) -> Grade:
    """The ISO/TS 18571 grade of an overall rating R.

    ``"excellent"`` for R > 0.94, ``"good"`` for 0.80 < R <= 0.94, ``"fair"`` for
    0.58 < R <= 0.80 and ``"poor"`` for R <= 0.58 (ISO/TS 18571 as crashmetrics'
    documentation quotes it).

    Raises:
        ValueError: if ``rating`` is not a finite number.
    """
    value = float(rating)
    if not math.isfinite(value):
        raise ValueError(f"rating must be a finite number, got {rating!r}")
    if value > ISO18571_CONSTANTS.excellent:
        return "excellent"
    if value > ISO18571_CONSTANTS.good:
        return "good"
    if value > ISO18571_CONSTANTS.fair:
        return "fair"
    return "poor"


def _to_iso_grid(values: Array, dt: float) -> Array:
    """``values`` sampled every ``dt`` s, linearly interpolated onto the 1e-4 s grid that
    starts at the first sample and ends at or before the last."""
    step = ISO18571_CONSTANTS.time_step
    if math.isclose(dt, step, rel_tol=1e-9, abs_tol=0.0):
        return values
    count = int(math.floor((values.size - 1) * dt / step + 1e-9)) + 1
    return np.interp(np.arange(count) * step, np.arange(values.size) * dt, values)


def _threshold_score(error: float, limit: float, exponent: float) -> float:
    """1 for no error, 0 at and beyond ``limit``, ``((limit - error) / limit)**exponent``
    between."""
    if error <= 0.0:
        return 1.0
    if error >= limit:
        return 0.0
    return ((limit - error) / limit) ** exponent


def _relative_l1(numerator: float, denominator: float) -> float:
    """numerator / denominator, with 0/0 = 0 and x/0 = inf."""
    if denominator == 0.0:
        return 0.0 if numerator == 0.0 else math.inf
    return numerator / denominator


def _corridor_score(ref: Array, cand: Array) -> float:
    """Mean over the samples of 1 inside the inner corridor, 0 outside the outer one and
    ``((outer - d) / (outer - inner))**k_z`` between, d = |candidate - reference|."""
    k = ISO18571_CONSTANTS
    norm = float(np.max(np.abs(ref)))
    deviation = np.abs(cand - ref)
    if norm == 0.0:
        # Corridors of zero width: only samples on the (zero) reference count.
        return float(np.mean(deviation == 0.0))
    inner, outer = k.a0 * norm, k.b0 * norm
    score = np.clip((outer - deviation) / (outer - inner), 0.0, 1.0) ** k.k_z
    return float(np.mean(score))


def _change_counts(x: Array) -> NDArray[np.intp]:
    """counts[i] = number of q < i with x[q + 1] != x[q]; x[lo:hi] is constant iff
    counts[hi - 1] == counts[lo]."""
    return np.concatenate(([0], np.cumsum(x[1:] != x[:-1])))


def _segment_correlations(ref: Array, cand: Array, largest: int) -> tuple[Array, Array]:
    """Pearson correlations of the overlaps for shifts 0 .. ``largest``: ``late[m]`` of
    ref[:n - m] with cand[m:] (rho_L, candidate moved m samples earlier), ``early[m]`` of
    ref[m:] with cand[:n - m] (rho_R). NaN where either overlap is constant (undefined).

    From prefix sums and one FFT cross-correlation of the mean-removed signals: O(n log n),
    and no BLAS call, whose threads crawl on a loaded machine.
    """
    n = ref.size
    t = ref - ref.mean()
    c = cand - cand.mean()

    def prefix(x: Array) -> Array:
        return np.concatenate(([0.0], np.cumsum(x)))

    pt, ptt, pc, pcc = prefix(t), prefix(t * t), prefix(c), prefix(c * c)
    # cross[lag] = sum_i t[i] c[i + lag], negative lags from the end (a circular correlation
    # zero-padded past 2 n - 1 points, so it wraps nothing)
    size = 1 << (2 * n - 2).bit_length()
    cross = np.fft.irfft(np.fft.rfft(c, size) * np.conj(np.fft.rfft(t, size)), size)
    m = np.arange(largest + 1)
    length = (n - m).astype(np.float64)
    ref_changes, cand_changes = _change_counts(ref), _change_counts(cand)

    def correlations(
        s_tc: Array, s_t: Array, s_tt: Array, s_c: Array, s_cc: Array, constant: NDArray[np.bool_]
    ) -> Array:
        cov = s_tc - s_t * s_c / length
        var = (s_tt - s_t * s_t / length) * (s_cc - s_c * s_c / length)
        with np.errstate(divide="ignore", invalid="ignore"):
            rho = np.clip(cov / np.sqrt(var), -1.0, 1.0)
        rho[constant | ~(var > 0.0)] = np.nan
        return rho

    late = correlations(
        cross[m],
        pt[n - m],
        ptt[n - m],
        pc[n] - pc[m],
        pcc[n] - pcc[m],
        (ref_changes[n - m - 1] == ref_changes[0]) | (cand_changes[n - 1] == cand_changes[m]),
    )
    early = correlations(
        cross[-m % size],
        pt[n] - pt[m],
        ptt[n] - ptt[m],
        pc[n - m],
        pcc[n - m],
        (ref_changes[n - 1] == ref_changes[m]) | (cand_changes[n - m - 1] == cand_changes[0]),
    )
    return late, early


#: Correlations closer than this are tied in the phase search: rounding alone (about 1e-16
#: times a few log2(n)) must not decide between shifts that correlate equally.
_RHO_TIE = 1e-10


def _best_shift(ref: Array, cand: Array) -> tuple[int, float | None]:
    """The shift (samples, > 0: candidate late) with the highest Pearson correlation of the
    overlapping parts, searched up to eps_p of the record, and that correlation (None when
    no shift has one).

    Shifts are tried in increasing size, the late one (rho_L) before the early one (rho_R) at
    each size, and only a correlation higher by more than ``_RHO_TIE`` replaces the best so
    far: ties go to the smallest shift, then to rho_L. An undefined correlation (a constant
    overlap) is never chosen.
    """
    largest = int(math.floor(ISO18571_CONSTANTS.eps_p * ref.size + 1e-9))
    late, early = _segment_correlations(ref, cand, largest)
    best_shift = 0
    best: float | None = None if math.isnan(late[0]) else float(late[0])
    pairs = zip(late.tolist()[1:], early.tolist()[1:], strict=True)
    for m, (rho_l, rho_r) in enumerate(pairs, start=1):
        for shift, rho in ((m, rho_l), (-m, rho_r)):
            if not math.isnan(rho) and (best is None or rho > best + _RHO_TIE):
                best_shift, best = shift, rho
    return best_shift, best


def _apply_shift(ref: Array, cand: Array, shift: int) -> tuple[Array, Array]:
    """The overlapping parts of the two records once the candidate is moved by ``shift``."""
    if shift > 0:
        return ref[:-shift], cand[shift:]
    if shift < 0:
        return ref[-shift:], cand[:shift]
    return ref, cand


def _dtw_magnitude_error(cand: Array, ref: Array) -> float:
    """eps_M = sum |C_w - T_w| / sum |T_w| over the dynamic-time-warping path of the two
    equal-length records.

    Local cost (c_i - t_j)**2, steps (1, 0), (0, 1) and (1, 1) of equal weight from (0, 0) to
    (n - 1, n - 1), Sakoe-Chiba band |i - j| < ceil(0.1 n), i on the candidate. The path is
    the one backtracking would take with the predecessors tried in the order (i - 1, j),
    (i, j - 1), (i - 1, j - 1) and the first smallest accumulated cost kept (the order of
    the open implementations). The core walks the band (``rough_terrain_core::metrics``): on
    the standard's 10 kHz grid a record of n points has about 0.2 n² cells.
    """
    band = max(math.ceil(ISO18571_CONSTANTS.dtw_band * cand.size) - 1, 0)  # |i - j| <= band
    num, den = _core.dtw_path_sums(np.ascontiguousarray(cand, dtype=np.float64),
                                   np.ascontiguousarray(ref, dtype=np.float64), band)
    return _relative_l1(num, den)


def _smoothed_derivative(x: Array) -> Array:
    """Central-difference derivative (one-sided at the ends) on the 1e-4 s grid, smoothed by
    a centred nine-point moving average that shrinks to 7, 5, 3 and 1 points at the ends."""
    k = ISO18571_CONSTANTS
    d = np.gradient(x, k.time_step)
    half = k.slope_window // 2
    out = np.empty_like(d)
    out[half:-half] = np.convolve(d, np.full(k.slope_window, 1.0 / k.slope_window), "valid")
    for q in range(half):
        out[q] = d[: 2 * q + 1].mean()
        out[-q - 1] = d[-2 * q - 1 :].mean()
    return out


def iso18571(reference: ArrayLike, candidate: ArrayLike, dt: float) -> ISO18571Result:
    """The ISO/TS 18571:2014 objective rating of a candidate history against a reference.

    Definition (ISO/TS 18571:2014, "Road vehicles - Objective rating metric for non-ambiguous
    signals", clause 6, as its open implementations and descriptions state it: VSI TU Graz's
    objective-rating-metrics 1.2 (for the 2014 edition) and 1.3 (2024 edition), whose comments
    quote the standard; crashmetrics' correlation module; yeonsoo-p/ISO18571. The corridor
    method comes from CORA, Gehre, Gades and Wernicke, ESV 2009, paper 09-0407; the other
    three scores from EEARTH, Zhan, Fu and Yang, SAE 2011). Constants in
    :data:`ISO18571_CONSTANTS`.

    0. Resampling: both signals, sampled every ``dt`` s, are linearly interpolated onto the
       standard's 1e-4 s grid (10 kHz, which the TU Graz code requires and crashmetrics
       resamples to; the nine-point smoothing and the one-sample shifts are defined there)
       from the first sample to the last one the grid reaches. Interpolation does not
       filter: low-pass both signals alike before giving them at a rate above 10 kHz.
    1. Corridor score Z (weight 0.4): inner and outer corridors of half width a0 = 0.05 and
       b0 = 0.5 times the reference's largest magnitude; each sample scores 1 inside the
       inner one, 0 outside the outer one and ``((outer - d) / (outer - inner))**2``
       between (d = |candidate - reference|); Z is their mean, on the unshifted signals.
    2. Phase score E_P (0.2): the candidate is shifted one sample at a time, up to
       floor(0.2 N) samples either way, and the shift n_eps with the highest Pearson
       correlation of the overlapping parts is kept. ``E_P = 1`` for no shift, 0 at
       ``|n_eps| >= 0.2 N`` and ``((0.2 N - |n_eps|) / (0.2 N))**1`` between.
    3. Magnitude score E_M (0.2): the two overlapping parts are aligned by dynamic time
       warping (squared-difference cost, band of 10 % of their length) and
       ``eps_M = sum |C_w - T_w| / sum |T_w|`` over the warped pairs; ``E_M = 1`` for no
       error, 0 at ``eps_M >= 0.5``, ``((0.5 - eps_M) / 0.5)**1`` between.
    4. Slope score E_S (0.2): the derivatives of the two overlapping parts (central
       differences, one-sided at the two ends, smoothed by a centred nine-point moving
       average that shrinks to 7, 5, 3 and 1 points at the ends),
       ``eps_S = sum |C' - T'| / sum |T'|``; ``E_S = 1`` for no
       error, 0 at ``eps_S >= 2``, ``(2 - eps_S) / 2`` between.
    5. ``R = 0.4 Z + 0.2 E_P + 0.2 E_M + 0.2 E_S`` and its grade (:func:`iso18571_grade`).

    Where the sources disagree:

    * Ties in the phase search. objective-rating-metrics 1.3 cites the standard: rho_L (the
      candidate moved earlier, i.e. a candidate that lags) is examined first, and only a
      strictly higher correlation replaces the best, so that the smallest shift is used when
      the maximum is ambiguous. Release 1.2 searched floor(0.2 N) + 1 shifts of a leading
      candidate, kept the largest of equal shifts there and preferred a lead on a tie. The
      quoted rule is used, over floor(0.2 N) shifts each way (larger ones score 0 anyway),
      with correlations within 1e-10 counted as equal so that rounding does not pick among
      shifts that tie in exact arithmetic (plateaus of quantised signals do).
    * The warping band. crashmetrics says the 2014 text did not fix one; both TU Graz
      releases (the one for the 2014 edition included) use 10 % with this step pattern and
      tie order, which is used here.
    * The slope. crashmetrics says the 2014 edition computed it differently from 2024; no
      source quotes the 2014 text, and the TU Graz release for the 2014 edition uses the
      procedure of item 4, which is used here.

    Contract: the signals must be in the same unit and on one time base, each interval
    ``dt`` seconds. Every score and R are in [0, 1] and dimensionless; identical signals
    give R = 1. R is invariant to a gain common to both signals, negative gains included
    (bit for bit when it is a power of two), not to a common offset. The metric is not
    symmetric: corridors and relative errors are sized from the reference. Cost: the
    warping takes O(0.2 n**2) work on the 10 kHz grid: 0.7, 1.7 and 5.6 s for records of
    0.5, 1 and 2 s on a loaded 2-core machine.

    Zero and flat signals: a zero reference has corridors of zero width (Z is the share of
    samples where the candidate is zero too); a zero reference (after the shift) gives
    eps_M = inf and E_M = 0 unless the candidate is zero there as well (eps_M = 0); a flat
    reference gives eps_S = inf and E_S = 0 unless the candidate is flat too (eps_S = 0).
    A constant signal has no defined correlation: no shift is made and ``correlation`` is
    None (shifts whose overlap is constant in either signal are skipped).

    Raises:
        ValueError: if the signals are not 1-D, finite, real and of one length; if ``dt`` is
            not a positive finite number; or if the record covers fewer than 16 samples of
            the 1e-4 s grid (1.5 ms) or more than 200,001 (20 s).
    """
    k = ISO18571_CONSTANTS
    step = _as_interval(dt)
    ref, cand = _as_pair(reference, candidate, min_samples=2)
    ref, cand = _to_iso_grid(ref, step), _to_iso_grid(cand, step)
    n = ref.size
    if n < _ISO_MIN_SAMPLES:
        raise ValueError(
            f"the record covers {n} samples of the {k.time_step:g} s ISO/TS 18571 grid "
            f"({(n - 1) * k.time_step:g} s); at least {_ISO_MIN_SAMPLES} are needed"
        )
    if n > _ISO_MAX_SAMPLES:
        raise ValueError(
            f"the record covers {n} samples of the {k.time_step:g} s ISO/TS 18571 grid "
            f"({(n - 1) * k.time_step:g} s); at most {_ISO_MAX_SAMPLES} (20 s) are rated: "
            "cut it to the interval of the event (the time warping's work grows as n**2)"
        )

    corridor = _corridor_score(ref, cand)

    shift, correlation = _best_shift(ref, cand)
    threshold = k.eps_p * n
    phase = 0.0 if abs(shift) >= threshold else ((threshold - abs(shift)) / threshold) ** k.k_p
    ref_s, cand_s = _apply_shift(ref, cand, shift)

    magnitude_error = _dtw_magnitude_error(cand_s, ref_s)
    magnitude = _threshold_score(magnitude_error, k.eps_m, k.k_m)

    ref_d, cand_d = _smoothed_derivative(ref_s), _smoothed_derivative(cand_s)
    slope_error = _relative_l1(float(np.sum(np.abs(cand_d - ref_d))), float(np.sum(np.abs(ref_d))))
    slope = _threshold_score(slope_error, k.eps_s, k.k_s)

    rating = k.w_z * corridor + k.w_p * phase + k.w_m * magnitude + k.w_s * slope
    # The weights sum to 1, so R is in [0, 1]; rounding may not keep it there.
    rating = min(1.0, max(0.0, rating))
    return ISO18571Result(
        rating=rating,
        grade=iso18571_grade(rating),
        corridor=corridor,
        phase=phase,
        magnitude=magnitude,
        slope=slope,
        time_shift=shift * k.time_step,
        correlation=correlation,
        magnitude_error=magnitude_error,
        slope_error=slope_error,
        n_samples=n,
    )
