"""The validation runs of chapter 3: bump and ramp traversals and the negative obstacle.

* Bump (section 3.5.2, Table 3.3) and ramp (section 3.5.3, Table 3.4): the robot starts from
  rest, accelerates under the eq. 3.2 proportional speed controller to the approach speed and
  crosses the obstacle while the accelerometer chain of Tables A.6-A.7 logs at 200 Hz (with
  its ±4 g saturation, which the thesis replicates at "about 40 m/s²"). Traces are aligned so
  that first contact is at 0.5 s, as in figures 3.10-3.16. The thesis simulates only the mean
  speed of each set of ten trials; here every trial speed is simulated too, giving the band of
  traces that the trial-to-trial speed spread alone produces (the "simulation band" section
  5.2 asks for), against which the thesis's averaged experiment curves can be read.
* Negative obstacle (section 3.5.1, Table 3.2): traversability at 1.4, 3.2 and 7.4 m/s.

All runs of a study go through one :func:`~rough_terrain_env.maneuvers.run_batch` call.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from rough_terrain_env import maneuvers

__all__ = [
    "BUMP_TRIALS",
    "DITCH_TABLE",
    "RAMP_TRIALS",
    "ObstacleStudy",
    "SpeedGroup",
    "ditch_study",
    "obstacle_study",
]

#: Table 3.3: approach speeds (m/s) of the ten bump trials at low, mid and high speed, and the
#: means the thesis simulated.
BUMP_TRIALS: dict[str, tuple[float, ...]] = {
    "low": (1.7, 1.8, 1.8, 1.8, 1.8, 1.8, 1.8, 1.7, 1.8, 1.8),
    "mid": (2.7, 3.0, 2.6, 3.0, 3.0, 2.9, 2.6, 3.0, 3.0, 2.9),
    "high": (4.2, 4.6, 3.7, 3.9, 3.4, 3.4, 3.7, 3.2, 3.4, 3.7),
}
BUMP_MEANS = {"low": 1.8, "mid": 2.9, "high": 3.7}

#: Table 3.4: the ramp trials and means.
RAMP_TRIALS: dict[str, tuple[float, ...]] = {
    "low": (2.0, 2.6, 3.0, 2.7, 2.7, 2.4, 2.3, 2.3, 2.2, 2.2),
    "mid": (2.9, 3.0, 3.0, 2.7, 2.9, 2.9, 2.5, 2.9, 2.6, 2.9),
    "high": (3.7, 3.4, 3.7, 3.4, 3.4, 3.7, 3.2, 3.4, 3.4, 3.4),
}
RAMP_MEANS = {"low": 2.5, "mid": 2.8, "high": 3.5}

#: Table 3.2: speed (m/s) and whether the experiment (and the thesis's simulation) crossed.
DITCH_TABLE: tuple[tuple[float, bool], ...] = ((1.4, True), (3.2, False), (7.4, True))

#: Thesis figure numbers of the acceleration plots.
FIGURES = {("bump", "low"): "3.10", ("bump", "mid"): "3.11", ("bump", "high"): "3.12",
           ("ramp", "low"): "3.14", ("ramp", "mid"): "3.15", ("ramp", "high"): "3.16"}

#: Common time grid of the traces, s: 0 to 2 s at the logger's 200 Hz.
TRACE_T = np.round(np.arange(0.0, 2.0 + 1e-9, 0.005), 6)


def _traverse_case(kind: str, speed: float, seed: int, record_every: int = 0) -> str:
    cfg = {"speed": speed, "drive": "speed_control", "seed": seed, "obstacle_x": 0.0,
           "record_every": record_every}
    return maneuvers.case("traverse", cfg, terrain=maneuvers.obstacle(kind, 0.0))  # type: ignore[arg-type]


def _on_grid(t: np.ndarray, v: np.ndarray) -> np.ndarray:
    """A trace resampled on :data:`TRACE_T` (NaN outside the run's window)."""
    if len(t) < 2:
        return np.full(len(TRACE_T), np.nan)
    out = np.interp(TRACE_T, t, v)
    # Within one logger interval of the window's ends the nearest sample stands in.
    out[(TRACE_T < t[0] - 0.005) | (TRACE_T > t[-1] + 0.005)] = np.nan
    return out


@dataclass
class SpeedGroup:
    """One speed set of a table: the mean-speed run and the runs at each trial speed
    (``trial_az``: their vertical traces, one row per simulated trial speed)."""

    name: str
    figure: str
    mean_speed: float
    trial_speeds: tuple[float, ...]
    ax: np.ndarray
    az: np.ndarray
    band_ax: np.ndarray
    band_az: np.ndarray
    trial_az: np.ndarray
    success: bool
    failure: str | None
    trial_success: list[bool]
    contact_speed: float
    history: dict[str, np.ndarray] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary: speeds, outcomes, peaks of the mean run and of the band."""
        def peak(a: np.ndarray) -> float:
            return float(np.nanmax(np.abs(a)))
        return {"group": self.name, "figure": self.figure, "mean_speed": self.mean_speed,
                "trial_speeds": list(self.trial_speeds), "success": self.success,
                "failure": self.failure, "trial_success": self.trial_success,
                "contact_speed": self.contact_speed,
                "peak_ax": peak(self.ax), "peak_az": peak(self.az - 9.81),
                "band_peak_ax": [peak(self.band_ax[0]), peak(self.band_ax[1])],
                "band_peak_az": [peak(self.band_az[0] - 9.81), peak(self.band_az[1] - 9.81)]}


@dataclass
class ObstacleStudy:
    """All speed groups of one obstacle."""

    obstacle: str
    t: np.ndarray
    groups: list[SpeedGroup]
    runs: int
    wall_time: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {"obstacle": self.obstacle, "runs": self.runs, "wall_time": self.wall_time,
                "groups": [g.to_dict() for g in self.groups]}


def obstacle_study(kind: Literal["bump", "ramp"], *, unique_trials: bool = False,
                   seed: int = 0, threads: int | None = None,
                   record_every: int = 10) -> ObstacleStudy:
    """The bump or ramp runs at the table's mean speeds and at every trial speed.

    Args:
        unique_trials: Simulate each distinct trial speed once instead of all ten trials
            (each trial otherwise gets its own sensor-noise seed); the band is then the same
            up to the noise, for a fraction of the runs.
        seed: Base seed of the sensor noise.
        record_every: History stride of the mean-speed runs (steps), for the side-view
            sequence of figure 3.13.
    """
    if kind not in ("bump", "ramp"):
        raise ValueError(f"obstacle must be bump or ramp, got {kind!r}")
    start = time.perf_counter()
    trials = BUMP_TRIALS if kind == "bump" else RAMP_TRIALS
    means = BUMP_MEANS if kind == "bump" else RAMP_MEANS
    cases: list[str] = []
    index: list[tuple[str, int]] = []
    for g, speeds in trials.items():
        cases.append(_traverse_case(kind, means[g], seed, record_every))
        index.append((g, -1))
        run_speeds = sorted(set(speeds)) if unique_trials else list(speeds)
        for j, v in enumerate(run_speeds):
            cases.append(_traverse_case(kind, v, seed + 1 + j))
            index.append((g, j))
    results = maneuvers.run_batch(cases, threads)
    for r in results:
        if isinstance(r, BaseException):
            raise r
    groups = []
    for g, speeds in trials.items():
        mine = [(j, r) for (gg, j), r in zip(index, results, strict=True) if gg == g]
        mean_run = next(r for j, r in mine if j == -1)
        trial_runs = [r for j, r in mine if j >= 0]
        ax = np.array([_on_grid(r.accel_t, r.accel_x) for r in trial_runs])
        az = np.array([_on_grid(r.accel_t, r.accel_z) for r in trial_runs])
        groups.append(SpeedGroup(
            name=g, figure=FIGURES[(kind, g)], mean_speed=means[g], trial_speeds=speeds,
            ax=_on_grid(mean_run.accel_t, mean_run.accel_x),
            az=_on_grid(mean_run.accel_t, mean_run.accel_z),
            band_ax=np.array([np.nanmin(ax, axis=0), np.nanmax(ax, axis=0)]),
            band_az=np.array([np.nanmin(az, axis=0), np.nanmax(az, axis=0)]),
            trial_az=az, success=mean_run.success, failure=mean_run.failure,
            trial_success=[r.success for r in trial_runs],
            contact_speed=mean_run.contact_speed,
            history={k: np.asarray(v) for k, v in mean_run.history.items()}))
    return ObstacleStudy(kind, TRACE_T, groups, len(cases), time.perf_counter() - start)


def ditch_study(threads: int | None = None) -> list[dict[str, Any]]:
    """Table 3.2: one traverse of the ditch at each speed, with the thesis's outcome."""
    cases = [_traverse_case("ditch", v, 0) for v, _ in DITCH_TABLE]
    rows = []
    for (v, thesis), r in zip(DITCH_TABLE, maneuvers.run_batch(cases, threads), strict=True):
        if isinstance(r, BaseException):
            raise r
        rows.append({"speed": v, "thesis_success": thesis, "success": r.success,
                     "failure": r.failure, "agrees": r.success == thesis})
    return rows
