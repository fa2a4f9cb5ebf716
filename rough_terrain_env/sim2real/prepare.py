"""Logged trials made ready for the comparison: rotated to body axes, aligned on the front
contact found in the data, cut to the analysis window, grouped into sets of repeats; and
simulations put on each trial's own sample instants.

What is left out, and why, is listed (never silently dropped): a trial the diagnosis cannot
simulate (a free-driving replay or a braking run: not yet supported), a log that starts too
close to the contact for a quiet baseline, one whose contact is not found, one that does not
cover the window, one whose time stamps run far from the sensor's nominal rate.

A log whose time stamps run a little fast or slow against the sensor's nominal rate (a logger
clock off by a percent or two) is put back on the sensor's time base and the correction is
recorded (:attr:`Prepared.clock_error`): a stretched time axis shifts every later event, and no
physical effect of the library may absorb it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rough_terrain_env.field import LoadedDataset
from rough_terrain_env.field.summary import RATE_TOLERANCE
from rough_terrain_env.sim2real import events
from rough_terrain_env.sim2real.model import LEAD_TIME, TrialRun

FloatArray = NDArray[np.float64]

#: Channel names, in order (body axes).
CHANNELS = ("ax", "ay", "az")

#: Where the front contact is registered to under a sample (s around the detected onset),
#: how far (s) and on what grid (s): see :func:`~rough_terrain_env.sim2real.events.best_shift`.
CONTACT_WINDOW = (-0.01, 0.03)
MAX_SHIFT = 0.003
SHIFT_STEP = 5.0e-5

#: A trial's stamp rate further than this fraction from the sensor's nominal rate is corrected
#: to it (a quartz clock is good to 1e-4: this is well above any sound logger's drift).
#: ASSUMPTION: the sensor samples at its nominal rate and the logger's clock stamps the samples.
CLOCK_TOLERANCE = 0.002


@dataclass(frozen=True)
class Settings:
    """How trials are prepared (every value is the diagnosis's choice, documented here)."""

    #: Analysis window around the front contact, s.
    window: tuple[float, float] = (-0.25, 1.0)
    #: Quiet approach at the log's start used for the baseline, s.
    baseline_time: float = 0.15
    #: Onset threshold in noise standard deviations, and its floor, m/s².
    onset_sigmas: float = 6.0
    onset_floor: float = 1.0


@dataclass(frozen=True)
class Prepared:
    """One trial, aligned: samples at ``tau`` (s after the detected front contact, inside the
    window) of the three body axes ``x`` (3 x n, m/s²)."""

    index: int
    file: str
    group: str
    obstacle: str
    speed: float
    tau: FloatArray
    x: FloatArray
    onset: float
    threshold: float
    rotation: FloatArray
    #: The fraction by which the log's time stamps ran fast against the sensor's nominal rate
    #: (0: within :data:`CLOCK_TOLERANCE`, or no nominal rate given); ``tau`` is corrected.
    clock_error: float = 0.0


@dataclass(frozen=True)
class Left:
    """A trial left out of the diagnosis, and why."""

    file: str
    reason: str


def _group(spec_group: str | None, obstacle: str, speed: float) -> str:
    """The set of repeats: the manifest's label, else the obstacle and the speed to the
    nearest 0.5 m/s (a guess, stated in the report)."""
    if spec_group:
        return spec_group
    return f"{obstacle}@{round(2 * speed) / 2:.1f}"


def stamp_error(t: FloatArray, nominal_rate: float) -> float:
    """The fraction by which the time stamps ``t`` run fast against ``nominal_rate``: their
    mean interval, gaps (intervals over 1.5 times the median) aside, times the rate, less 1.
    The mean, not the median, so that stamps quantised to a coarse tick still resolve it; 1.5,
    not the field check's 2.5 periods, so that one dropped sample is a gap here too. Counting
    a gap's periods instead loses a period per gap when the median itself is one tick off."""
    d = np.diff(t)
    if d.size == 0:
        return 0.0
    d = d[d < 1.5 * float(np.median(d))]
    return float(d.mean()) * nominal_rate - 1.0 if d.size else 0.0


def prepare(data: LoadedDataset, settings: Settings) -> tuple[list[Prepared], list[Left]]:
    """The trials of ``data`` ready for comparison, and those left out."""
    kept: list[Prepared] = []
    left = [Left(e.spec.file, e.reason) for e in data.excluded]
    rot = data.manifest.sensor.rotation()
    nominal_rate = data.manifest.sensor.sample_rate_hz
    w0, w1 = settings.window
    for k, trial in enumerate(data.trials):
        spec = trial.spec
        if spec.maneuver != "traverse" or spec.obstacle not in ("bump", "ramp"):
            left.append(Left(spec.file, f"a {spec.maneuver} trial over {spec.obstacle}: the "
                             "diagnosis compares bump and ramp traversals"))
            continue
        t = np.asarray(trial.t, dtype=np.float64)
        clock = 0.0 if nominal_rate is None else stamp_error(t, nominal_rate)
        if abs(clock) > RATE_TOLERANCE:
            left.append(Left(spec.file, f"its time stamps run {clock:+.1%} against the sensor's "
                             f"nominal {nominal_rate:g} Hz: beyond {RATE_TOLERANCE:.0%} the "
                             "stated rate itself is in doubt, so no correction is made"))
            continue
        if abs(clock) > CLOCK_TOLERANCE:
            t = t[0] + (t - t[0]) / (1.0 + clock)
        else:
            clock = 0.0
        x = trial.accel_body(rot).T.astype(np.float64)
        n_base = int(np.searchsorted(t, settings.baseline_time))
        if n_base < 8:
            left.append(Left(spec.file, f"fewer than 8 samples in the first "
                             f"{settings.baseline_time} s for the baseline"))
            continue
        base = events.baseline(x[2], samples=n_base)
        threshold = max(settings.onset_sigmas * base.sigma, settings.onset_floor)
        if np.any(np.abs(x[2, :n_base] - base.level) >= threshold):
            left.append(Left(spec.file, "the log starts during the contact (no quiet "
                             f"approach in its first {settings.baseline_time} s)"))
            continue
        on = events.onset(t, x[2], level=base.level, threshold=threshold,
                          start=settings.baseline_time)
        if on is None:
            left.append(Left(spec.file, "no obstacle contact found in the vertical channel"))
            continue
        tau = t - on
        if tau[0] > w0 or tau[-1] < w1:
            left.append(Left(spec.file, f"the log covers {tau[0]:.2f} to {tau[-1]:.2f} s "
                             f"around the contact, not the window {w0} to {w1} s"))
            continue
        sel = (tau >= w0) & (tau <= w1)
        kept.append(Prepared(k, spec.file, _group(spec.group, spec.obstacle,
                                                  spec.approach_speed),
                             spec.obstacle, float(spec.approach_speed), tau[sel],
                             x[:, sel], float(on), float(threshold), rot, clock))
    return kept, left


@dataclass(frozen=True)
class SimTrace:
    """A simulation on a trial's grid: the three body axes (3 x n) and the events relative
    to the simulation's own detected contact."""

    x: FloatArray
    events: dict[str, float]


def on_trial(p: Prepared, run: TrialRun, range_si: float | None) -> SimTrace:
    """``run`` aligned on its own contact (the same detector and threshold as the data's),
    evaluated at the trial's instants, and saturated at the sensor's range in its own axes."""
    t = run.t
    az = run.accel[:, 2]
    quiet = (t > LEAD_TIME - 0.3) & (t < LEAD_TIME - 0.1)
    level = float(np.median(az[quiet])) if quiet.any() else float(az[0])
    on = events.onset(t, az, level=level, threshold=p.threshold, start=LEAD_TIME - 0.1)
    if on is None:
        raise ValueError(f"{p.file}: the simulation's contact is not found")
    # The detector interpolates between samples, so where it fires depends on where the
    # samples fall: find the contact again on the simulation sampled at the trial's own
    # instants, until the two detections agree (the data's is at tau = 0 by construction).
    quiet_tau = float(p.tau[0])
    for _ in range(3):
        az_at = np.interp(on + p.tau, t, az)
        again = events.onset(p.tau, az_at, level=level, threshold=p.threshold,
                             start=max(quiet_tau, -0.1))
        if again is None or abs(again) < 1e-7:
            break
        on += again

    def model(tau: FloatArray) -> FloatArray:
        x = np.stack([np.interp(on + tau, t, run.accel[:, c]) for c in range(3)])
        if range_si is None:
            return x
        sensor = np.tensordot(p.rotation.T, x, axes=1)
        return np.tensordot(p.rotation, np.clip(sensor, -range_si, range_si), axes=1)

    on += events.best_shift(p.tau, p.x, model, window=CONTACT_WINDOW,
                            max_shift=MAX_SHIFT, step=SHIFT_STEP)
    tau = t - on
    x = np.vstack([np.interp(p.tau, tau, run.accel[:, c]) for c in range(3)])
    if range_si is not None:
        sensor = p.rotation.T @ x
        x = p.rotation @ np.clip(sensor, -range_si, range_si)
    ev = {k: float(v) - on for k, v in run.events.items() if v is not None}
    return SimTrace(x, ev)


def registered(trials: Sequence[Prepared], members: Sequence[int], passes: int = 2
               ) -> list[FloatArray]:
    """The sample instants of a set's trials registered to each other on the front contact:
    each trial shifted (:func:`~rough_terrain_env.sim2real.events.best_shift`) onto the mean
    of the others, twice. Only the repeatability uses them; each trial is compared with its
    simulation on its own detected contact, registered the same way."""
    from rough_terrain_env.sim2real.gap import on_grid

    taus = [trials[i].tau.copy() for i in members]
    if len(members) < 2:
        return taus
    for _ in range(passes):
        for k, i in enumerate(members):
            others = [on_grid(taus[j], trials[members[j]].x, taus[k])
                      for j in range(len(members)) if j != k]
            mean_tau = taus[k]
            mean_x = np.mean(others, axis=0)

            def model(tau: FloatArray, mt: FloatArray = mean_tau,
                      mx: FloatArray = mean_x) -> FloatArray:
                return np.stack([np.interp(tau, mt, row) for row in mx])

            d = events.best_shift(taus[k], trials[i].x, model, window=CONTACT_WINDOW,
                                  max_shift=MAX_SHIFT, step=SHIFT_STEP)
            taus[k] = taus[k] + d
    return taus


def groups(trials: Sequence[Prepared]) -> dict[str, list[int]]:
    """Positions in ``trials`` by set."""
    out: dict[str, list[int]] = {}
    for i, p in enumerate(trials):
        out.setdefault(p.group, []).append(i)
    return out
