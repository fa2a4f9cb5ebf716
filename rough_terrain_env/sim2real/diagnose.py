"""The diagnosis: where the simulation departs from logged trials, which unmodelled effect
explains it (or that none does), and how far the gap shrinks on trials it was not fitted to.
The method and its definitions are in ``docs/sim2real.md``; :func:`diagnose` runs it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rough_terrain_env.field import load_dataset, nominal_sensor_overrides
from rough_terrain_env.sim2real import cells, fit, gap, metrics
from rough_terrain_env.sim2real.model import ForwardModel, Point, TrialRun
from rough_terrain_env.sim2real.prepare import (
    CHANNELS,
    Left,
    Prepared,
    Settings,
    SimTrace,
    groups,
    on_trial,
    prepare,
    registered,
)
from rough_terrain_env.sim2real.twin import effect_registry

FloatArray = NDArray[np.float64]


#: The ways of splitting the trials into a fitting and a held-out half (:class:`Options`).
SPLITS = ("alternate", "speed")


@dataclass(frozen=True)
class Options:
    """The attribution's settings (each the diagnosis's choice, documented in the docs)."""

    prepare: Settings = field(default_factory=Settings)
    #: u = 3 sigma / mean of the Table 4.1 factors' normal priors (eq. 4.11's form): what
    #: the owner's identification of Appendix A leaves uncertain.
    prior_u: float = 0.3
    #: Relative finite-difference step of a factor's sensitivity column.
    factor_step: float = 0.05
    #: Confidence level of the intervals.
    level: float = 0.95
    resamples: int = 2000
    #: An effect must gain at least this (held out, normalised gap units) ...
    min_gain: float = 0.05
    #: ... and this fraction of the control's held-out gap.
    min_relative_gain: float = 0.1
    #: Signature test in the flagged cells: the fitted change's projection coefficient onto
    #: the control's residual must lie in this range, and the cells' excess must drop by this.
    signature_coefficient: tuple[float, float] = (0.5, 1.5)
    signature_drop: float = 0.3
    #: Cells flagged: the largest, until this share of the positive excess, at most 3.
    flag_share: float = 0.6
    #: Candidates refined by Gauss-Newton after the scan, and its iterations.
    refine: int = 5
    iterations: int = 2
    #: Further steps on the accepted effects' parameters jointly with the factors once the
    #: greedy selection ends (the cell rule sees a few per cent of parameter error in a large
    #: effect); the control reported beside them gets the same budget, the acceptance test's
    #: control the candidates' (``1 + iterations``).
    polish: int = 4
    #: Effects added at most.
    max_effects: int = 3
    #: A remaining held-out gap whose lower bound is above this is "unexplained" ...
    unexplained_gap: float = 0.25
    #: ... or a systematic gap whose lower bound is above this: the same quarter of the
    #: repeatability, on the part of the residual that the repeats share (data with no
    #: missing cause sit at 0 on it, and below 0 on the gap).
    unexplained_systematic: float = 0.25
    #: ... or one cell's energy over the repeats' there, minus 1, has its lower bound above
    #: this.
    unexplained_cell: float = 2.0
    #: An effect whose largest scanned change is below this (mean square, repeatability
    #: units) is not testable on these data.
    testable_energy: float = 0.05
    #: R² above which an effect's sensitivity is confounded with the factors'.
    confounded_r2: float = 0.9
    #: How the trials are split into a fitting and a held-out half: ``alternate`` within each
    #: speed set (manifest order), or ``speed``: fit on each obstacle's slower sets, hold out
    #: its fastest (whether the attribution extrapolates in speed).
    split: str = "alternate"
    seed: int = 0
    threads: int | None = None

    def __post_init__(self) -> None:
        if self.split not in SPLITS:
            raise ValueError(f"options.split must be one of {SPLITS}, got {self.split!r}")


# --- results ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class GapSummary:
    """A held-out (or all-trial) gap: mean with its interval, per channel, per phase and per
    trial (by file)."""

    value: float
    interval: tuple[float, float]
    per_channel: dict[str, float]
    per_phase: dict[str, float]
    trials: int
    per_trial: dict[str, float]


@dataclass(frozen=True)
class Cell:
    """A localisation cell and its share of the positive excess energy."""

    channel: str
    phase: str
    window: tuple[float, float]
    band: tuple[float, float]
    share: float


@dataclass(frozen=True)
class Attribution:
    """One candidate effect as fitted and tested."""

    effect: str
    params: dict[str, float]
    gap_reduction: float
    interval: tuple[float, float]
    significant: bool
    signature: dict[str, float]
    accepted: bool
    reason: str


@dataclass(frozen=True)
class TraceRecord:
    """One trial's traces for the report's figures (not in the JSON): the data, the nominal
    simulation and, for a held-out trial, the diagnosed model's, on the trial's ``tau``."""

    file: str
    group: str
    tau: FloatArray
    data: FloatArray
    before: FloatArray
    after: FloatArray | None


@dataclass(frozen=True)
class Result:
    """Everything the diagnosis found (JSON via :meth:`to_dict`)."""

    dataset: str
    trials: int
    left_out: list[Left]
    #: Corrections made to the data before the comparison: a trial's time stamps put back on
    #: the sensor's nominal rate (``{"file", "clock_error"}``, the fraction they ran fast).
    corrections: list[dict[str, Any]]
    repeatability: dict[str, dict[str, dict[str, float]]]
    repeatability_source: dict[str, str]
    gap_before: GapSummary
    gap_control: GapSummary
    gap_after: GapSummary
    timing_error_ms: dict[str, float]
    localization: list[Cell]
    attribution: list[Attribution]
    accepted: list[str]
    #: Effects that passed but left the gap unexplained (see the docs): not an attribution.
    partial: list[str]
    ambiguous: list[list[str]]
    not_testable: list[str]
    confounded: list[dict[str, Any]]
    parameter_drift: list[dict[str, Any]]
    unexplained: bool
    unexplained_cells: list[Cell]
    #: The held-out residual's part common to each set's trials, of the model behind
    #: ``gap_after`` (:func:`~rough_terrain_env.sim2real.gap.systematic_gap`); None without
    #: a set of two held-out repeats.
    systematic_gap: gap.Systematic | None
    literature: dict[str, Any]
    runs: int
    wall_time: float
    options: dict[str, Any]
    excluded_effects: list[str]
    traces: list[TraceRecord] = field(default_factory=list, repr=False)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (the issue's keys first)."""
        def gs(g: GapSummary) -> dict[str, Any]:
            return asdict(g)
        return {
            "gap_before": gs(self.gap_before),
            "gap_after": gs(self.gap_after),
            "localization": [asdict(c) for c in self.localization],
            "attribution": [asdict(a) for a in self.attribution],
            "ambiguous": self.ambiguous,
            "not_testable": self.not_testable,
            "parameter_drift": self.parameter_drift,
            "unexplained": self.unexplained,
            "accepted": self.accepted,
            "partial": self.partial,
            "confounded": self.confounded,
            "unexplained_cells": [asdict(c) for c in self.unexplained_cells],
            "systematic_gap": (asdict(self.systematic_gap) if self.systematic_gap is not None
                               else None),
            "gap_control": gs(self.gap_control),
            "timing_error_ms": self.timing_error_ms,
            "repeatability": self.repeatability,
            "repeatability_source": self.repeatability_source,
            "literature": self.literature,
            "dataset": self.dataset,
            "trials": self.trials,
            "left_out": [asdict(x) for x in self.left_out],
            "corrections": self.corrections,
            "excluded_effects": self.excluded_effects,
            "runs": self.runs,
            "wall_time": self.wall_time,
            "options": self.options,
        }


# --- the engine ------------------------------------------------------------------------------

@dataclass
class _Fit:
    """A fitted model: its point, its traces on the fitting and held-out trials."""

    point: Point
    train: list[SimTrace]
    test: list[SimTrace] | None = None
    objective: float = math.inf


def _split(trials: Sequence[Prepared], sets: dict[str, list[int]], how: str
           ) -> tuple[list[int], list[int]]:
    """Fitting and held-out trial indices (see :attr:`Options.split`)."""
    train: list[int] = []
    test: list[int] = []
    if how == "alternate":
        for members in sets.values():
            for j, i in enumerate(members):
                (train if j % 2 == 0 else test).append(i)
    else:
        by_obstacle: dict[str, list[tuple[float, list[int]]]] = {}
        for members in sets.values():
            speed = float(np.mean([trials[i].speed for i in members]))
            by_obstacle.setdefault(trials[members[0]].obstacle, []).append((speed, members))
        for obstacle, entries in by_obstacle.items():
            if len(entries) < 2:
                raise ValueError(f"options.split = 'speed' needs two speed sets or more per "
                                 f"obstacle; {obstacle} has {len(entries)}")
            entries.sort(key=lambda e: e[0])
            for _, members in entries[:-1]:
                train += members
            test += entries[-1][1]
    return sorted(train), sorted(test)


class _Engine:
    def __init__(self, trials: list[Prepared], model: ForwardModel, range_si: float | None,
                 opts: Options) -> None:
        self.trials = trials
        self.model = model
        self.range_si = range_si
        self.opts = opts
        self.dt = float(np.median(np.diff(trials[0].tau)))
        self.after = opts.prepare.window[1] + 0.15
        self.sets = groups(trials)
        self.train, self.test = _split(trials, self.sets, opts.split)
        self.factors = model.factors
        self.sigma = np.array([max(opts.prior_u * f.nominal / 3.0, 1e-12) for f in self.factors])
        self.profiles: dict[str, gap.VarianceProfile] = {}
        self.var: list[FloatArray] = []
        self.sources: dict[str, str] = {}
        self.rep_spectrum: dict[str, FloatArray] = {}
        self.left: list[Left] = []

    # -- simulation --
    def simulate(self, point: Point, idx: Sequence[int]) -> list[SimTrace]:
        runs = self.model.simulate([(self.trials[i].obstacle, self.trials[i].speed, point)
                                    for i in idx], after_contact=self.after)
        out = []
        for i, r in zip(idx, runs, strict=True):
            if isinstance(r, Exception):
                raise RuntimeError(f"{self.trials[i].file}: simulation failed: {r}") from r
            assert isinstance(r, TrialRun)
            out.append(on_trial(self.trials[i], r, self.range_si))
        return out

    def simulate_many(self, points: Sequence[Point], idx: Sequence[int]
                      ) -> list[list[SimTrace]]:
        """Several points over the same trials in one batch."""
        req = [(self.trials[i].obstacle, self.trials[i].speed, p) for p in points for i in idx]
        runs = self.model.simulate(req, after_contact=self.after)
        out: list[list[SimTrace]] = []
        k = 0
        for _ in points:
            row = []
            for i in idx:
                r = runs[k]
                k += 1
                if isinstance(r, Exception):
                    raise RuntimeError(f"{self.trials[i].file}: simulation failed: {r}") from r
                assert isinstance(r, TrialRun)
                row.append(on_trial(self.trials[i], r, self.range_si))
            out.append(row)
        return out

    # -- vectors --
    def scale(self, i: int) -> FloatArray:
        """The repeatability variance ``s²`` at trial i's instants (channels x n)."""
        return self.var[i]

    def model_vector(self, traces: Sequence[SimTrace], idx: Sequence[int]) -> FloatArray:
        return np.concatenate([(tr.x / np.sqrt(self.scale(i))).ravel()
                               for tr, i in zip(traces, idx, strict=True)])

    def rows(self, idx: Sequence[int], subset: Sequence[int]) -> NDArray[np.intp]:
        """Positions, in a vector stacked over ``idx``, of the trials in ``subset``."""
        out = []
        start = 0
        chosen = set(subset)
        for i in idx:
            n = self.trials[i].x.size
            if i in chosen:
                out.append(np.arange(start, start + n, dtype=np.intp))
            start += n
        return np.concatenate(out)

    def data_vector(self, idx: Sequence[int]) -> FloatArray:
        return np.concatenate([(self.trials[i].x / np.sqrt(self.scale(i))).ravel()
                               for i in idx])

    def trial_gaps(self, traces: Sequence[SimTrace], idx: Sequence[int]) -> FloatArray:
        """Normalised gap per trial and channel (len(idx) x 3)."""
        return np.array([gap.normalised_gap(self.trials[i].x, tr.x, self.scale(i))
                         for tr, i in zip(traces, idx, strict=True)])

    # -- factors --
    def factor_point(self, theta: FloatArray, effects: dict[str, float] | None = None) -> Point:
        return Point({f.name: float(v) for f, v in zip(self.factors, theta, strict=True)},
                     dict(effects or {}))

    def factor_specs(self) -> list[fit.ParamSpec]:
        return [fit.ParamSpec(f.name, f.nominal, f.nominal, float(s), f.nominal * 1e-3,
                              f.nominal * 10.0, f.nominal * self.opts.factor_step)
                for f, s in zip(self.factors, self.sigma, strict=True)]


def _summary(engine: _Engine, traces: Sequence[SimTrace], idx: Sequence[int],
             opts: Options) -> GapSummary:
    g = engine.trial_gaps(traces, idx)
    per_trial = g.mean(axis=1)
    m, lo, hi = gap.bootstrap_mean(per_trial, level=opts.level, resamples=opts.resamples,
                                   seed=opts.seed)
    per_phase: dict[str, list[float]] = {}
    for tr, i in zip(traces, idx, strict=True):
        p = engine.trials[i]
        for ph in _phases(p, tr):
            sel = (p.tau >= ph.t0) & (p.tau < ph.t1)
            if not sel.any():
                continue
            e = gap.normalised_gap(p.x[:, sel], tr.x[:, sel], engine.scale(i)[:, sel])
            per_phase.setdefault(ph.name, []).append(float(e.mean()))
    return GapSummary(m, (lo, hi), {c: float(g[:, k].mean()) for k, c in enumerate(CHANNELS)},
                      {k: float(np.mean(v)) for k, v in per_phase.items()}, len(idx),
                      {engine.trials[i].file: float(v)
                       for i, v in zip(idx, per_trial, strict=True)})


def _phases(p: Prepared, tr: SimTrace) -> list[cells.Phase]:
    ev = tr.events
    names = {"front_contact": "front_touch", "front_leave": "front_leave",
             "rear_contact": "rear_touch", "rear_leave": "rear_leave", "landing": "landing"}
    last = float(p.tau[-1]) + 1e-9
    marks = {k: ev.get(v, last) for k, v in names.items()}
    return cells.traverse_phases(marks, float(p.tau[0]), last)


def _cell_energies(engine: _Engine, traces: Sequence[SimTrace], idx: Sequence[int]
                   ) -> tuple[FloatArray, FloatArray, list[cells.Phase]]:
    """Per trial, the residual energy of each (channel, phase, band) cell in repeatability
    units and what the repeatability predicts there (trials x channels x phases x bands;
    NaN for a phase a trial lacks, lined up by name), and the longest phase list."""
    shape = (len(idx), 3, len(cells.TRAVERSE_PHASES), len(cells.BANDS_HZ))
    energy, expected = np.full(shape, np.nan), np.full(shape, np.nan)
    ref_phases: list[cells.Phase] = []
    for k, (tr, i) in enumerate(zip(traces, idx, strict=True)):
        p = engine.trials[i]
        phases = _phases(p, tr)
        if len(phases) > len(ref_phases):
            ref_phases = phases
        r = (p.x - tr.x) / np.sqrt(engine.scale(i))
        e = cells.cell_energies(r, p.tau, phases, engine.dt)
        x = _expected(engine, p, phases)
        for j, ph in enumerate(phases):
            energy[k, :, cells.TRAVERSE_PHASES.index(ph.name), :] = e[:, j, :]
            expected[k, :, cells.TRAVERSE_PHASES.index(ph.name), :] = x[:, j, :]
    return energy, expected, ref_phases


def _cell_excess(engine: _Engine, traces: Sequence[SimTrace], idx: Sequence[int]
                 ) -> tuple[FloatArray, list[cells.Phase]]:
    """Mean per-sample excess energy per (channel, phase, band) over the trials, in
    repeatability units: residual energy minus what repeatability predicts (per sample, one
    unit spread over the bands as the repeats' own spectra spread it); a phase a trial lacks
    counts 0 for it."""
    energy, expected, ref_phases = _cell_energies(engine, traces, idx)
    return np.nan_to_num(energy - expected).sum(axis=0) / len(idx), ref_phases


def _systematic(engine: _Engine, traces: Sequence[SimTrace], idx: Sequence[int]
                ) -> gap.Systematic | None:
    """:func:`gap.systematic_gap` of the residuals of ``idx`` by set (repeatability units, on
    each set's first trial's instants); None when no set has two of them."""
    by_set: dict[str, list[FloatArray]] = {}
    grids: dict[str, FloatArray] = {}
    for tr, i in zip(traces, idx, strict=True):
        p = engine.trials[i]
        r = (p.x - tr.x) / np.sqrt(engine.scale(i))
        grid = grids.setdefault(p.group, p.tau)
        by_set.setdefault(p.group, []).append(gap.on_grid(p.tau, r, grid))
    o = engine.opts
    if all(len(rs) < 2 for rs in by_set.values()):
        return None
    return gap.systematic_gap({g: np.array(rs) for g, rs in sorted(by_set.items())},
                              level=o.level, resamples=o.resamples, seed=o.seed)


def _worst_cell(engine: _Engine, traces: Sequence[SimTrace], idx: Sequence[int],
                opts: Options) -> float:
    """The largest lower confidence bound, over the cells, of a cell's residual energy over
    what the repeatability predicts there, minus 1 (0: as the repeats; Bonferroni over the
    cells)."""
    if not idx:
        return -math.inf
    energy, expected, _ = _cell_energies(engine, traces, idx)
    ratios = energy / np.maximum(expected, 1e-12)
    mean = np.nanmean(ratios, axis=0)
    flat = int(np.nanargmax(mean))
    values = ratios.reshape(ratios.shape[0], -1)[:, flat]
    values = values[np.isfinite(values)]
    if values.size < 3:
        return -math.inf
    level = 1.0 - (1.0 - opts.level) / mean.size
    _, lo, _ = gap.bootstrap_mean(values, level=2 * level - 1, resamples=opts.resamples,
                                  seed=opts.seed)
    return float(lo) - 1.0


def _expected(engine: _Engine, p: Prepared, phases: Sequence[cells.Phase]) -> FloatArray:
    """Energy a perfect model leaves per cell: the set's repeatability spectrum (unit total
    per sample) times the phase's sample count."""
    spec = engine.rep_spectrum[p.group]  # (3, bands), sums to 1 per channel
    counts = np.array([np.count_nonzero((p.tau >= ph.t0) & (p.tau < ph.t1)) for ph in phases])
    return spec[:, None, :] * counts[None, :, None]


def _flag(excess: FloatArray, phases: Sequence[cells.Phase], dt: float, opts: Options
          ) -> list[Cell]:
    pos = np.clip(excess, 0.0, None)
    total = float(pos.sum())
    if total <= 0.0:
        return []
    order = np.argsort(pos.ravel())[::-1]
    out: list[Cell] = []
    by_name = {ph.name: ph for ph in phases}
    acc = 0.0
    for flat in order[:12]:
        c, j, b = np.unravel_index(int(flat), pos.shape)
        share = float(pos[c, j, b]) / total
        if share <= 0.0:
            break
        name = cells.TRAVERSE_PHASES[j]
        ph = by_name.get(name)
        window = (ph.t0, ph.t1) if ph is not None else (math.nan, math.nan)
        lo, hi = cells.band_label(cells.BANDS_HZ[b], dt)
        out.append(Cell(CHANNELS[c], name, (round(window[0], 4), round(window[1], 4)),
                        (lo, hi), round(share, 4)))
        acc += share
    return out


def _flagged_mask(flag: Sequence[Cell], opts: Options) -> list[Cell]:
    chosen: list[Cell] = []
    acc = 0.0
    for c in flag:
        chosen.append(c)
        acc += c.share
        if acc >= opts.flag_share or len(chosen) == 3:
            break
    return chosen


def _cell_vectors(engine: _Engine, residuals: Sequence[FloatArray], idx: Sequence[int],
                  traces: Sequence[SimTrace], chosen: Sequence[Cell]
                  ) -> tuple[FloatArray, float]:
    """The band components of ``residuals`` (one channels x n array per trial, repeatability
    units) restricted to the chosen cells, stacked into one vector, and the energy a perfect
    model would leave there (:func:`_expected`)."""
    parts = []
    expected = 0.0
    labels = [cells.band_label(bb, engine.dt) for bb in cells.BANDS_HZ]
    for r, tr, i in zip(residuals, traces, idx, strict=True):
        p = engine.trials[i]
        comps = cells.band_components(r, engine.dt)
        phase_list = _phases(p, tr)
        phases = {ph.name: ph for ph in phase_list}
        x = _expected(engine, p, phase_list)
        for c in chosen:
            ph = phases.get(c.phase)
            if ph is None:
                continue
            b = labels.index(list(c.band))
            sel = (p.tau >= ph.t0) & (p.tau < ph.t1)
            parts.append(comps[b, CHANNELS.index(c.channel), sel])
            expected += float(x[CHANNELS.index(c.channel), phase_list.index(ph), b])
    return (np.concatenate(parts) if parts else np.zeros(0)), expected


# --- effect scans ----------------------------------------------------------------------------

#: Fitting trials per set on which every effect is first scanned (the refinement and the
#: held-out test use all of them).
SCREEN_PER_SET = 2


#: Multiples of the default at which a one-parameter signed effect is scanned, both signs: its
#: response may be even (a steering offset turns the robot either way, and ``ax`` and ``az``
#: see the turn, not its side), so no sign can be taken from a slope at zero.
SIGNED_SCAN = (-3.0, -1.0, -0.3, 0.3, 1.0, 3.0)


def _signed(effect: dict[str, Any]) -> bool:
    return any(float(p["min"]) < 0.0 for p in effect["params"])


def _clipped(effect: dict[str, Any], values: dict[str, float]) -> dict[str, float]:
    """``values`` clipped into the effect's parameter bounds."""
    return {p["name"]: float(np.clip(values[p["name"]], float(p["min"]), float(p["max"])))
            for p in effect["params"]}


def _scan_points(effect: dict[str, Any]) -> list[dict[str, float]]:
    """Where an effect is first evaluated: magnitudes 0.3, 1 and 3 times its default (all its
    non-negative parameters together, clipped to the bounds); a signed effect with one
    parameter at :data:`SIGNED_SCAN` times its default; one with several, each parameter alone
    at its default (the others 0: one sensitivity column each, see :func:`_linear_columns`);
    a resonance or a bandwidth (a frequency whose 0 means off) at three frequencies across
    the logger's band."""
    params = effect["params"]
    base = {p["name"]: float(p["default"]) for p in params}
    if any(p["unit"] == "Hz" for p in params):
        freq = next(p["name"] for p in params if p["unit"] == "Hz")
        return [{**base, freq: f} for f in (30.0, 55.0, 85.0)]
    if _signed(effect):
        if len(params) == 1:
            return [_clipped(effect, {k: m * v for k, v in base.items()}) for m in SIGNED_SCAN]
        return [{k: (v if k == q else 0.0) for k, v in base.items()} for q in base]
    return [_clipped(effect, {k: m * v for k, v in base.items()}) for m in (0.3, 1.0, 3.0)]


def _linear_columns(effect: dict[str, Any], scanned: Sequence[tuple[dict[str, float], FloatArray]]
                    ) -> list[FloatArray]:
    """A signed effect's sensitivity columns from its scan, one per parameter, per unit of
    the parameter's default: the change with that parameter alone at its default."""
    base = {p["name"]: float(p["default"]) for p in effect["params"]}
    cols = []
    for name, v in base.items():
        want = {k: (v if k == name else 0.0) for k in base} if len(base) > 1 else base
        cols.append(next(delta for pt, delta in scanned if pt == want))
    return cols


def _linear_fit(js: FloatArray, r0: FloatArray, cols: Sequence[FloatArray], theta0: FloatArray,
                specs: list[fit.ParamSpec], bounds: tuple[float, float]
                ) -> tuple[float, FloatArray, FloatArray]:
    """The factors and multiples (within ``bounds``) of the change columns ``cols`` fitted
    linearly to the residual ``r0``: the objective, the multiples and the factors."""
    both = np.column_stack([js, *cols])
    sp = [*specs, *[fit.ParamSpec(f"m{k}", 0.0, 0.0, None, bounds[0], bounds[1], 1.0)
                    for k in range(len(cols))]]
    start = np.concatenate([theta0, np.zeros(len(cols))])
    sol = fit.gauss_newton_step(r0, both, start, sp)
    theta = sol[:len(theta0)]
    return fit.objective(r0 - both @ (sol - start), theta, specs), sol[len(theta0):], theta


def _overrides(effect: str, values: dict[str, float]) -> dict[str, float]:
    return {f"unmodelled.{effect}.{k}": v for k, v in values.items()}


def _param_steps(effect: dict[str, Any], values: dict[str, float]) -> dict[str, float]:
    """Finite-difference steps for an effect's parameters at ``values``: 10 % of the value or
    of the default, away from the nearer bound."""
    steps = {}
    for p in effect["params"]:
        v = values[p["name"]]
        h = 0.1 * max(abs(v), abs(float(p["default"])), 1e-9)
        if v + h > float(p["max"]):
            h = -h
        steps[p["name"]] = h
    return steps


@dataclass
class _Candidate:
    effect: dict[str, Any]
    values: dict[str, float]
    theta: FloatArray
    objective: float
    fit: _Fit | None = None


def _files(files: list[str]) -> str:
    """A list of file names for a message: all of a few, else the first three and a count."""
    if len(files) <= 4:
        return ", ".join(files)
    return f"{', '.join(files[:3])} and {len(files) - 3} more"


def engine_for(folder: str | Path, opts: Options) -> _Engine:
    """The dataset in ``folder`` loaded, prepared and split, its repeatability measured, and
    the forward model of its robot."""
    data = load_dataset(folder, on_error="exclude")
    trials, left = prepare(data, opts.prepare)
    if len(trials) < 4:
        by_reason: dict[str, list[str]] = {}
        for x in left:
            by_reason.setdefault(x.reason, []).append(x.file)
        raise ValueError(f"{folder}: {len(trials)} usable trials (need at least 4); left out: "
                         + "; ".join(f"{_files(files)}: {reason}"
                                     for reason, files in by_reason.items()))
    base = data.manifest.robot_params().with_overrides(
        dict(nominal_sensor_overrides(data.manifest.sensor)))
    model = ForwardModel(base, threads=opts.threads)
    sensor = data.manifest.sensor
    range_si = sensor.range.si() if sensor.range is not None else float(
        base["accelerometer.range_g"]) * 9.80665
    eng = _Engine(trials, model, range_si, opts)
    eng.left = left
    noise_var = np.full(3, (float(base["accelerometer.noise_rms_g"]) * 9.80665) ** 2)
    w0, w1 = opts.prepare.window
    grid = np.arange(w0, w1 + 0.5 * eng.dt, eng.dt)
    for g, members in eng.sets.items():
        prof = gap.variance_profile(registered(trials, members),
                                    [trials[i].x for i in members], grid, noise_var)
        eng.profiles[g] = prof
        eng.sources[g] = prof.source
    eng.var = [eng.profiles[p.group].at(p.tau) for p in trials]
    for g, members in eng.sets.items():
        eng.rep_spectrum[g] = _repeat_spectrum(eng, members)
    return eng


def _factor_jacobian(eng: _Engine, nominal_train: Sequence[SimTrace]
                     ) -> tuple[FloatArray, FloatArray, list[fit.ParamSpec]]:
    """The factors' sensitivity columns on the fitting half, at the nominal point."""
    theta0 = np.array([f.nominal for f in eng.factors])
    return _factor_columns(eng, theta0, {}, nominal_train), theta0, eng.factor_specs()


def _factor_columns(eng: _Engine, theta: FloatArray, effects: dict[str, float],
                    base: Sequence[SimTrace]) -> FloatArray:
    """The factors' sensitivity columns on the fitting half at ``theta`` with ``effects`` in
    (``base``: the traces there): a large effect changes them (a steering offset turns the
    robot, and the factors then act on a curving path)."""
    tr = eng.train
    m0 = eng.model_vector(base, tr)
    steps = np.array([s.step for s in eng.factor_specs()])
    shifted = eng.simulate_many([eng.factor_point(theta + np.eye(len(steps))[k] * steps[k],
                                                  effects) for k in range(len(steps))], tr)
    return np.column_stack([(eng.model_vector(sh, tr) - m0) / steps[k]
                            for k, sh in enumerate(shifted)])


def _refit_factors(eng: _Engine, effects: dict[str, float], jac: FloatArray,
                   theta0: FloatArray, specs: list[fit.ParamSpec],
                   start_train: Sequence[SimTrace] | None = None, polished: bool = False,
                   resume: _Fit | None = None) -> _Fit:
    """The factors refitted with ``effects`` held: Gauss-Newton steps on fresh simulations
    (the factors' columns ``jac``), each kept only if it lowers the objective; evaluated on
    both halves. As many steps as a candidate effect gets before its acceptance test
    (``1 + iterations``: the control gets the same fitting budget), or, ``polished``, as many
    as an accepted effect gets in all (``+ polish``). ``resume``: a refit of the first budget
    to continue to the second (the same result as starting over, without its steps again)."""
    tr, te = eng.train, eng.test
    d = eng.data_vector(tr)
    steps = 1 + eng.opts.iterations + (eng.opts.polish if polished else 0)
    if resume is not None:
        theta = np.array([resume.point.factors.get(f.name, f.nominal) for f in eng.factors])
        point, train, obj = resume.point, list(resume.train), resume.objective
        steps -= 1 + eng.opts.iterations
    else:
        theta = theta0.copy()
        point = Point(effects=effects)
        train = list(start_train) if start_train is not None else eng.simulate(point, tr)
        obj = fit.objective(d - eng.model_vector(train, tr), theta, specs)
    for _ in range(steps):
        r = d - eng.model_vector(train, tr)
        new = fit.gauss_newton_step(r, jac, theta, specs)
        cand = eng.factor_point(new, effects)
        cand_train = eng.simulate(cand, tr)
        cand_obj = fit.objective(d - eng.model_vector(cand_train, tr), new, specs)
        if cand_obj >= obj:
            break
        theta, point, train, obj = new, cand, cand_train, cand_obj
    return _Fit(point, train, eng.simulate(point, te), obj)


@dataclass(frozen=True)
class KnownEffect:
    """For scoring (:func:`heldout_gap`): the held-out gaps of a model with the true effects
    and of the factors alone, both refitted, and what the true effects' gain would pass."""

    with_effect: GapSummary
    control: GapSummary
    #: Their systematic gaps (the unexplained verdict's second scale; None without a set of
    #: two held-out repeats).
    systematic_with_effect: gap.Systematic | None
    systematic_control: gap.Systematic | None
    #: The gain passes the acceptance rule's bar: its lower bound above zero at the level
    #: corrected for the library's size, and at least :attr:`Options.min_gain`.
    passes: bool


def heldout_gap(folder: str | Path, effects: dict[str, float], opts: Options, tests: int = 1
                ) -> KnownEffect:
    """For scoring: the model with ``effects`` (the factors refitted, their columns taken with
    the effects in) against the control (the factors refitted alone), held out, with the
    acceptance bar corrected for ``tests`` candidates."""
    eng = engine_for(folder, opts)
    nominal_train = eng.simulate(Point(), eng.train)
    jac, theta0, specs = _factor_jacobian(eng, nominal_train)
    effect_train = eng.simulate(Point(effects=effects), eng.train)
    with_effect = _refit_factors(eng, effects, _factor_columns(eng, theta0, effects, effect_train),
                                 theta0, specs, effect_train, polished=True)
    control = _refit_factors(eng, {}, jac, theta0, specs, nominal_train, polished=True)
    te = eng.test
    g_e = eng.trial_gaps(with_effect.test or [], te).mean(axis=1)
    g_c = eng.trial_gaps(control.test or [], te).mean(axis=1)
    adj = 1.0 - (1.0 - opts.level) / max(1, tests)
    mean, lo, _ = gap.bootstrap_mean(g_c - g_e, level=2 * adj - 1, resamples=opts.resamples,
                                     seed=opts.seed)
    return KnownEffect(_summary(eng, with_effect.test or [], te, opts),
                       _summary(eng, control.test or [], te, opts),
                       _systematic(eng, with_effect.test or [], te),
                       _systematic(eng, control.test or [], te),
                       bool(lo > 0.0 and mean >= opts.min_gain))


def diagnose(folder: str | Path, *, exclude: Iterable[str] = (),
             options: Options | None = None) -> Result:
    """Runs the diagnosis on the field dataset in ``folder`` (see the module docs)."""
    opts = options or Options()
    start = time.perf_counter()
    unknown = set(exclude) - {e["name"] for e in effect_registry()}
    if unknown:
        raise ValueError(f"--exclude: unknown effects {sorted(unknown)}")
    registry = [e for e in effect_registry() if e["name"] not in set(exclude)]
    eng = engine_for(folder, opts)
    trials, left, model = eng.trials, eng.left, eng.model
    sources = eng.sources
    every = list(range(len(trials)))

    # Nominal model on every trial.
    nominal = eng.simulate(Point(), every)
    gap_before = _summary(eng, nominal, every, opts)
    excess, phases = _cell_excess(eng, nominal, every)
    localization = _flag(excess, phases, eng.dt, opts)
    timing = _timing(eng, nominal, every)
    literature = _literature(eng, nominal, every)

    # Sensitivities of the factors on the fitting half, and the control: the factors
    # refitted alone.
    tr = eng.train
    te = eng.test
    nominal_train = [nominal[i] for i in tr]
    jac, theta0, specs = _factor_jacobian(eng, nominal_train)
    m0 = eng.model_vector(nominal_train, tr)
    d = eng.data_vector(tr)
    r0 = d - m0
    control = _refit_factors(eng, {}, jac, theta0, specs, nominal_train)
    theta_c = np.array([control.point.factors.get(f.name, f.nominal) for f in eng.factors])
    gap_control = _summary(eng, control.test or [], te, opts)
    drift = [{"factor": f.name, "symbol": f.symbol, "nominal": f.nominal,
              "fitted": float(v), "shift_sigma": float((v - f.nominal) / s)}
             for f, v, s in zip(eng.factors, theta_c, eng.sigma, strict=True)
             if abs((v - f.nominal) / s) >= 1.0]

    # Effects: scan on a screening subset of the fitting half (two trials per set), with a
    # linear fit of the factors at each scan point; then refine the best on the whole half.
    screen = sorted(i for members in eng.sets.values()
                    for i in [j for j in members if j in set(tr)][:SCREEN_PER_SET])
    rows = eng.rows(tr, screen)
    js, r0s, m0s = jac[rows], r0[rows], m0[rows]
    scan_specs = [(e, pt) for e in registry for pt in _scan_points(e)]
    scanned = eng.simulate_many([Point(effects=_overrides(e["name"], pt))
                                 for e, pt in scan_specs], screen)
    by_effect: dict[str, list[tuple[dict[str, float], FloatArray]]] = {}
    for (e, pt), traces in zip(scan_specs, scanned, strict=True):
        by_effect.setdefault(e["name"], []).append((pt, eng.model_vector(traces, screen) - m0s))
    candidates: dict[str, _Candidate] = {}
    strongest: dict[str, tuple[float, FloatArray]] = {}
    for e in registry:
        name = e["name"]
        entries = by_effect[name]
        # Each scan point with the factors fitted linearly about it.
        scan_fits: list[tuple[float, dict[str, float], FloatArray]] = []
        for pt, delta in entries:
            theta = fit.gauss_newton_step(r0s - delta, js, theta0, specs)
            obj = fit.objective(r0s - delta - js @ (theta - theta0), theta, specs)
            scan_fits.append((obj, dict(pt), theta))
        changes = [delta for _, delta in entries]
        if _signed(e):
            # Linear in small signed parameters: the best combination of the columns.
            cols = _linear_columns(e, entries)
            obj, m, theta = _linear_fit(js, r0s, cols, theta0, specs, (-20.0, 20.0))
            values = _clipped(e, {p["name"]: mk * float(p["default"])
                                  for p, mk in zip(e["params"], m, strict=True)})
            scan_fits.append((obj, values, theta))
            changes.append(np.sum(cols, axis=0))
        elif not any(p["unit"] == "Hz" for p in e["params"]):
            # Between the magnitudes: the best multiple (0 to 3) of each point's change, the
            # response taken as proportional to the magnitude there.
            for pt, delta in entries:
                obj, m, theta = _linear_fit(js, r0s, [delta], theta0, specs, (0.0, 3.0))
                scan_fits.append((obj, _clipped(e, {k: m[0] * v for k, v in pt.items()}),
                                  theta))
        obj, values, theta = min(scan_fits, key=lambda o: o[0])
        candidates[name] = _Candidate(e, values, theta, obj)
        energies = [float(c @ c) / c.size for c in changes]
        k = int(np.argmax(energies))
        strongest[name] = (energies[k], changes[k])

    # Testable: the strongest scanned change stands out of the repeatability; confounded: the
    # factors' own columns reproduce it (retuning them absorbs the effect).
    not_testable = sorted(n for n, (energy, _) in strongest.items()
                          if energy < opts.testable_energy)
    confounded = []
    for n, (_, delta) in strongest.items():
        if n in not_testable:
            continue
        r2 = fit.explained_fraction(delta, js)
        if r2 >= opts.confounded_r2:
            coef, *_ = np.linalg.lstsq(js, delta, rcond=None)
            weight = np.abs(coef) * np.linalg.norm(js, axis=0)
            confounded.append({"effect": n, "with": eng.factors[int(np.argmax(weight))].name,
                               "r2": round(r2, 4)})
    blocked = set(not_testable) | {c["effect"] for c in confounded}
    ranked = sorted((c for n, c in candidates.items() if n not in blocked),
                    key=lambda c: c.objective)
    refined = [_refine(eng, c, jac, d, specs, opts) for c in ranked[:opts.refine]]

    # Held-out test of every refined candidate, and of its own factors without the effect
    # (the ablation), then acceptance.
    tested = [c for c in refined if c.fit is not None]
    points = [c.fit.point for c in tested if c.fit is not None]
    test_traces = eng.simulate_many(points + [Point(p.factors) for p in points], te)
    ablation_gaps: dict[str, FloatArray] = {}
    for k, c in enumerate(tested):
        assert c.fit is not None
        c.fit.test = test_traces[k]
        ablation_gaps[c.effect["name"]] = eng.trial_gaps(test_traces[len(tested) + k],
                                                         te).mean(axis=1)
    control_resid = [(trials[i].x - t.x) / np.sqrt(eng.scale(i))
                     for t, i in zip(control.test or [], te, strict=True)]
    c_excess, c_phases = _cell_excess(eng, control.test or [], te)
    flagged = _flagged_mask(_flag(c_excess, c_phases, eng.dt, opts), opts)
    # Every screened candidate counts as a test: the refined ones were picked from them.
    k_tests = max(1, len(ranked))
    adj = 1.0 - (1.0 - opts.level) / k_tests
    control_gaps = eng.trial_gaps(control.test or [], te).mean(axis=1)
    attributions: list[Attribution] = []
    gains: dict[str, FloatArray] = {}
    for c in refined:
        assert c.fit is not None and c.fit.test is not None
        g = eng.trial_gaps(c.fit.test, te).mean(axis=1)
        # Against the better factor-only model: the control, or the candidate's own factors
        # with the effect removed (so that a better factor fit is never credited to it).
        ablation = ablation_gaps[c.effect["name"]]
        baseline = ablation if ablation.mean() < control_gaps.mean() else control_gaps
        gain = baseline - g
        gains[c.effect["name"]] = gain
        mean, lo, hi = gap.bootstrap_mean(gain, level=2 * adj - 1, resamples=opts.resamples,
                                          seed=opts.seed)
        change = [(t.x - ct.x) / np.sqrt(eng.scale(i))
                  for t, ct, i in zip(c.fit.test, control.test or [], te, strict=True)]
        sig = _signature(eng, change, control_resid, te, control.test or [], flagged)
        rel = mean / max(float(np.mean(baseline)), 1e-9)
        significant = lo > 0.0
        ok_sig = (opts.signature_coefficient[0] <= sig["coefficient"]
                  <= opts.signature_coefficient[1] and sig["cell_drop"] >= opts.signature_drop)
        accepted = significant and mean >= opts.min_gain and rel >= opts.min_relative_gain \
            and ok_sig
        reason = ("accepted" if accepted else
                  "held-out gain not significant" if not significant else
                  "held-out gain too small" if mean < opts.min_gain or
                  rel < opts.min_relative_gain else
                  "does not reproduce the residual's signature in the flagged cells")
        attributions.append(Attribution(c.effect["name"], c.values, round(mean, 5),
                                        (round(lo, 5), round(hi, 5)), significant, sig,
                                        accepted, reason))
    attributions.sort(key=lambda a: -a.gap_reduction)

    # Greedy: the best accepted effect, then others while they still help held out.
    accepted_names: list[str] = []
    reported_control = control
    final = control
    final_theta = theta_c
    best_first = next((a for a in attributions if a.accepted), None)
    if best_first is not None:
        first = next(c for c in refined if c.effect["name"] == best_first.effect)
        assert first.fit is not None
        accepted_names.append(best_first.effect)
        final = first.fit
        final_theta = first.theta
        effects_so_far = dict(first.fit.point.effects)
        for _ in range(opts.max_effects - 1):
            nxt = _greedy_step(eng, final, final_theta, effects_so_far, refined, accepted_names,
                               jac, d, specs, opts)
            if nxt is None:
                break
            name, fitted, theta = nxt
            accepted_names.append(name)
            final = fitted
            final_theta = theta
            effects_so_far = dict(fitted.point.effects)
        final, final_theta, polished = _polish(eng, final, final_theta, accepted_names,
                                               registry, d, specs, opts)
        attributions = [replace(a, params=polished[a.effect]) if a.effect in polished else a
                        for a in attributions]
        # The gap the effects close is reported against a control with the same budget.
        reported_control = _refit_factors(eng, {}, jac, theta0, specs, polished=True,
                                          resume=control)
        gap_control = _summary(eng, reported_control.test or [], te, opts)
    gap_after = _summary(eng, final.test or [], te, opts)
    # In the final model or not: a candidate that passes alone but is not needed once the
    # accepted ones are in says so.
    attributions = [
        a if a.effect in accepted_names or not a.accepted else
        Attribution(a.effect, a.params, a.gap_reduction, a.interval, a.significant,
                    a.signature, False, "passes alone, but adds nothing held out to "
                    + " + ".join(accepted_names))
        for a in attributions]

    # Ambiguity: candidates not distinguishable from the best held out, with alike changes.
    ambiguous: list[list[str]] = []
    if accepted_names:
        best = accepted_names[0]
        same = [best]
        best_gain = gains[best]
        for a in attributions:
            if a.effect == best or not a.significant:
                continue
            diff = best_gain - gains[a.effect]
            _, lo, hi = gap.bootstrap_mean(diff, level=opts.level, resamples=opts.resamples,
                                           seed=opts.seed)
            if lo <= 0.0 <= hi:
                same.append(a.effect)
        if len(same) > 1:
            ambiguous.append(same)

    # Unexplained: the held-out gap stays above the repeatability, or the part of it the
    # repeats share does, or one cell does (a departure confined to a phase and a band is
    # diluted in the total).
    worst_cell = _worst_cell(eng, final.test or [], te, opts)
    systematic = _systematic(eng, final.test or [], te)
    unexplained = (gap_after.interval[0] > opts.unexplained_gap
                   or (systematic is not None
                       and systematic.interval[0] > opts.unexplained_systematic)
                   or worst_cell > opts.unexplained_cell)
    unexplained_cells: list[Cell] = []
    if unexplained:
        # Where the factors alone cannot follow the trials: partial effects are stand-ins as
        # often as parts of the cause, and what they absorb moves the cells off the cause's.
        f_excess, f_phases = _cell_excess(eng, reported_control.test or [], te)
        unexplained_cells = _flag(f_excess, f_phases, eng.dt, opts)[:5]
    # Effects that pass but leave the gap unexplained are partial: substitutes for the cause
    # as often as parts of it (a drive latency and a battery sag stand in for a constant
    # throttle the library lacks), so they are named as such and not as the attribution.
    partial: list[str] = []
    if unexplained and accepted_names:
        partial, accepted_names = accepted_names, []
        attributions = [
            Attribution(a.effect, a.params, a.gap_reduction, a.interval, a.significant,
                        a.signature, False, "partial: passes, but leaves the gap unexplained")
            if a.effect in partial else a for a in attributions]

    after_by_trial = dict(zip(te, final.test or [], strict=False))
    records = [TraceRecord(p.file, p.group, p.tau, p.x, nominal[i].x,
                           after_by_trial[i].x if i in after_by_trial else None)
               for i, p in enumerate(trials)]
    return Result(
        dataset=str(folder), trials=len(trials), left_out=left,
        corrections=[{"file": p.file, "clock_error": p.clock_error} for p in trials
                     if p.clock_error],
        repeatability={g: {c: {"median": float(np.sqrt(np.median(p.variance[k]))),
                               "peak": float(np.sqrt(np.max(p.variance[k])))}
                           for k, c in enumerate(CHANNELS)}
                       for g, p in eng.profiles.items()},
        repeatability_source=sources, gap_before=gap_before, gap_control=gap_control,
        gap_after=gap_after, timing_error_ms=timing, localization=localization[:8],
        attribution=attributions, accepted=accepted_names, partial=partial,
        ambiguous=ambiguous,
        not_testable=not_testable, confounded=confounded, parameter_drift=drift,
        unexplained=unexplained, unexplained_cells=unexplained_cells,
        systematic_gap=systematic, literature=literature,
        runs=model.runs, wall_time=time.perf_counter() - start,
        options=_options_dict(opts), excluded_effects=sorted(set(exclude)), traces=records)


def _repeat_spectrum(eng: _Engine, members: Sequence[int]) -> FloatArray:
    """How the repeats' differences (in repeatability units) spread over the bands, per
    channel (sums to 1)."""
    trials = eng.trials
    if len(members) < 2:
        return np.full((3, len(cells.BANDS_HZ)), 1.0 / len(cells.BANDS_HZ))
    acc = np.zeros((3, len(cells.BANDS_HZ)))
    for a, b in zip(members[:-1], members[1:], strict=True):
        other = gap.on_grid(trials[b].tau, trials[b].x, trials[a].tau)
        diff = (trials[a].x - other) / np.sqrt(eng.scale(a))
        comps = cells.band_components(diff, eng.dt)
        acc += np.einsum("bct->cb", comps ** 2)
    total = acc.sum(axis=1, keepdims=True)
    total[total == 0.0] = 1.0
    result: FloatArray = acc / total
    return result


def _signature(eng: _Engine, change: Sequence[FloatArray], resid: Sequence[FloatArray],
               idx: Sequence[int], traces: Sequence[SimTrace], flagged: Sequence[Cell]
               ) -> dict[str, float]:
    if not flagged:
        return {"coefficient": 0.0, "correlation": 0.0, "cell_drop": 0.0}
    dv, _ = _cell_vectors(eng, change, idx, traces, flagged)
    rv, expected = _cell_vectors(eng, resid, idx, traces, flagged)
    coef, corr = fit.projection(dv, rv)
    # The drop of the cells' excess (their energy beyond what the repeats leave there): a
    # perfect model removes the excess, not the trials' own scatter.
    excess = float(rv @ rv) - expected
    after_v = rv - dv
    drop = (float(rv @ rv) - float(after_v @ after_v)) / excess if excess > 0.0 else 0.0
    return {"coefficient": round(coef, 4), "correlation": round(corr, 4),
            "cell_drop": round(drop, 4)}


def _gauss_newton(eng: _Engine, effects: Sequence[tuple[dict[str, Any], dict[str, float]]],
                  theta: FloatArray, start: _Fit, jac: FloatArray, d: FloatArray,
                  specs: list[fit.ParamSpec], iterations: int
                  ) -> tuple[_Fit, FloatArray, list[dict[str, float]]]:
    """Gauss-Newton on the effects' own parameters (their columns from fresh simulations)
    jointly with the factors (their columns ``jac``) on the fitting half, from ``start``;
    each step kept only if it lowers the objective. Returns the fit, the factors and each
    effect's values."""
    tr = eng.train
    values = [dict(v) for _, v in effects]
    best = start
    keys = [(k, p) for k, (e, _) in enumerate(effects) for p in e["params"]]

    def point_of(th: FloatArray, vals: Sequence[dict[str, float]]) -> Point:
        merged: dict[str, float] = {}
        for (e, _), v in zip(effects, vals, strict=True):
            merged.update(_overrides(e["name"], v))
        return eng.factor_point(th, merged)

    for _ in range(iterations):
        probes = []
        steps = [_param_steps(e, v) for (e, _), v in zip(effects, values, strict=True)]
        for k, p in keys:
            moved = [dict(v) for v in values]
            moved[k][p["name"]] += steps[k][p["name"]]
            probes.append(point_of(theta, moved))
        shifted = eng.simulate_many(probes, tr)
        mc = eng.model_vector(best.train, tr)
        cols = [(eng.model_vector(sh, tr) - mc) / steps[k][p["name"]]
                for sh, (k, p) in zip(shifted, keys, strict=True)]
        joint = np.column_stack([jac, *cols])
        starts = [_clipped(e, v) for (e, _), v in zip(effects, values, strict=True)]
        allspecs = [*specs, *[fit.ParamSpec(p["name"], starts[k][p["name"]], 0.0, None,
                                            float(p["min"]), float(p["max"]), 1.0)
                              for k, p in keys]]
        start_v = np.concatenate([theta, [starts[k][p["name"]] for k, p in keys]])
        new = fit.gauss_newton_step(d - mc, joint, start_v, allspecs)
        new_theta = new[:len(theta)]
        new_values = [dict(v) for v in values]
        for (k, p), v in zip(keys, new[len(theta):], strict=True):
            new_values[k][p["name"]] = float(v)
        point = point_of(new_theta, new_values)
        traces = eng.simulate(point, tr)
        obj = fit.objective(d - eng.model_vector(traces, tr), new_theta, specs)
        if obj >= best.objective:
            break
        best = _Fit(point, traces, None, obj)
        theta, values = new_theta, new_values
    return best, theta, values


def _refine(eng: _Engine, c: _Candidate, jac: FloatArray, d: FloatArray,
            specs: list[fit.ParamSpec], opts: Options) -> _Candidate:
    """:func:`_gauss_newton` on one candidate from the scan's best, ``opts.iterations``
    steps."""
    e = c.effect
    values = _clipped(e, c.values)
    point = eng.factor_point(c.theta, _overrides(e["name"], values))
    current = eng.simulate(point, eng.train)
    start = _Fit(point, current, None, fit.objective(d - eng.model_vector(current, eng.train),
                                                     c.theta, specs))
    best, theta, (values,) = _gauss_newton(eng, [(e, values)], c.theta.copy(), start, jac, d,
                                           specs, opts.iterations)
    c.fit = best
    c.theta = theta
    c.values = {k: float(v) for k, v in values.items()}
    c.objective = best.objective
    return c


def _polish(eng: _Engine, current: _Fit, theta: FloatArray, names: Sequence[str],
            registry: Sequence[dict[str, Any]], d: FloatArray,
            specs: list[fit.ParamSpec], opts: Options
            ) -> tuple[_Fit, FloatArray, dict[str, dict[str, float]]]:
    """The accepted effects (``names``) and the factors refined together from ``current``
    (:attr:`Options.polish` steps, the factors' columns taken there): the fit with its
    held-out traces, the factors and each effect's values."""
    by_name = {e["name"]: e for e in registry}
    effects = [(by_name[n], {p["name"]: float(current.point.effects[f"unmodelled.{n}.{p['name']}"])
                             for p in by_name[n]["params"]}) for n in names]
    # The factors' columns where the effects have taken the model.
    here = _factor_columns(eng, theta, dict(current.point.effects), current.train)
    best, theta, values = _gauss_newton(eng, effects, theta, current, here, d, specs,
                                        opts.polish)
    fitted = dict(zip(names, values, strict=True))
    if best is current:
        return current, theta, fitted
    return (_Fit(best.point, best.train, eng.simulate(best.point, eng.test), best.objective),
            theta, fitted)


def _greedy_step(eng: _Engine, current: _Fit, theta: FloatArray, effects: dict[str, float],
                 refined: Sequence[_Candidate], taken: Sequence[str], jac: FloatArray,
                 d: FloatArray, specs: list[fit.ParamSpec], opts: Options
                 ) -> tuple[str, _Fit, FloatArray] | None:
    """The next effect to add on top of ``current``, if one still helps held out."""
    tr, te = eng.train, eng.test
    options = [c for c in refined if c.effect["name"] not in taken]
    if not options or current.test is None:
        return None
    points = [Point(current.point.factors, {**effects, **_overrides(c.effect["name"],
                                                                    c.values)})
              for c in options]
    trains = eng.simulate_many(points, tr)
    objs = [fit.objective(d - eng.model_vector(t, tr), theta, specs) for t in trains]
    k = int(np.argmin(objs))
    if objs[k] >= current.objective:
        return None
    tests = eng.simulate(points[k], te)
    base = eng.trial_gaps(current.test, te).mean(axis=1)
    new = eng.trial_gaps(tests, te).mean(axis=1)
    mean, lo, _ = gap.bootstrap_mean(base - new, level=opts.level, resamples=opts.resamples,
                                     seed=opts.seed)
    rel = mean / max(float(np.mean(base)), 1e-9)
    if lo <= 0.0 or mean < opts.min_gain or rel < opts.min_relative_gain:
        return None
    del jac
    return options[k].effect["name"], _Fit(points[k], trains[k], tests, objs[k]), theta


def _timing(eng: _Engine, traces: Sequence[SimTrace], idx: Sequence[int]) -> dict[str, float]:
    """Shift of the rear wheels' contact between the data and the simulation (ms): median
    and spread over the trials."""
    from rough_terrain_env.sim2real.events import local_lag

    lags = []
    for tr, i in zip(traces, idx, strict=True):
        p = eng.trials[i]
        t_rear = tr.events.get("rear_touch")
        if t_rear is None:
            continue
        sel = (p.tau >= t_rear - 0.06) & (p.tau <= t_rear + 0.09)
        if np.count_nonzero(sel) < 12:
            continue
        lags.append(local_lag(tr.x[2, sel], p.x[2, sel], eng.dt, max_lag=0.03))
    if not lags:
        return {}
    a = np.asarray(lags) * 1e3
    return {"median": float(np.median(a)), "iqr": float(np.subtract(*np.percentile(a, [75, 25]))),
            "trials": len(lags)}


def _literature(eng: _Engine, traces: Sequence[SimTrace], idx: Sequence[int]
                ) -> dict[str, Any]:
    """ISO/TS 18571 and Sprague-Geers of the first trial of each set against its simulation
    (the data as the reference), gravity removed from the vertical channel, averaged over the
    sets; with the same of the set's second trial against its first for scale (noise and
    speed scatter alone lower the ratings). One trial per set: the ISO rating's time warping
    on its 10 kHz grid costs about a second per record, as much as a hundred simulations."""
    by_trial = dict(zip(idx, traces, strict=True))
    firsts = [m for m in eng.sets.values() if m[0] in by_trial]
    out: dict[str, Any] = {}
    for c, name in ((0, "ax"), (2, "az")):
        g = 9.80665 if c == 2 else 0.0
        rows: dict[str, list[float]] = {k: [] for k in (
            "iso18571_rating", "sprague_geers_magnitude", "sprague_geers_phase",
            "repeat_iso18571_rating", "repeat_sprague_geers_magnitude",
            "repeat_sprague_geers_phase")}
        for members in firsts:
            ref = eng.trials[members[0]].x[c] - g
            pairs = [("", by_trial[members[0]].x[c] - g)]
            if len(members) > 1:
                # The repeat on the first trial's instants (its own grid may start a sample
                # later or hold one sample fewer).
                first, second = eng.trials[members[0]], eng.trials[members[1]]
                pairs.append(("repeat_", np.interp(first.tau, second.tau, second.x[c]) - g))
            for prefix, cand in pairs:
                r = metrics.iso18571(ref, cand, eng.dt)
                f = metrics.sprague_geers(ref, cand)
                rows[prefix + "iso18571_rating"].append(r.rating)
                rows[prefix + "sprague_geers_magnitude"].append(f.magnitude)
                rows[prefix + "sprague_geers_phase"].append(f.phase)
        out[name] = {k: float(np.mean(v)) for k, v in rows.items() if v}
        out[name]["sets"] = len(firsts)
    return out


def _options_dict(opts: Options) -> dict[str, Any]:
    d = asdict(opts)
    d["prepare"] = asdict(opts.prepare)
    return d
