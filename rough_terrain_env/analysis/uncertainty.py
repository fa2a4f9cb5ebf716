"""Uncertainty propagation through braking and turning (thesis section 4.4).

Every Table 4.1 factor is normal about its nominal value with σ = u·mean/3 (eq. 4.11), at the
levels u = 0.02, 0.05, 0.1, 0.2, 0.3, 0.5, truncated to the factor's physical domain by
rejection, as ``env::randomization::Distribution::Normal`` defines it in the core (the factor
table, nominal values and domains come from the core). Each sample runs on a new fractal
terrain realisation, as in the thesis.

Per level: the output's 99 % interval, empirical and from a fitted distribution (normal for the
stopping distance, beta on [0, 1] for the eq. 4.1 path error, both by maximum likelihood in
scipy), with Kolmogorov-Smirnov statistics of each fit.

The asymptote: as u -> 0 the width does not vanish (figures 4.11, 4.14) because the terrain
realisation changes from run to run. Variances of independent causes add, so the widths are
fitted by w(u)² = w₀² + c² u² and w₀ is the extrapolated width at u = 0. With
``terrain_runs`` the nominal robot also runs on that many realisations, which measures the
terrain's share directly; with ``decompose`` every level also runs on one fixed realisation,
which measures the parameters' share at that level; what remains of the variance is their
interaction.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from rough_terrain_env import _core
from rough_terrain_env.analysis.study_engine import (
    FactorInfo,
    ManeuverModel,
    StudyOutputs,
    evaluate,
    factor_table,
    resume_summary,
)
from rough_terrain_env.params import Params

__all__ = [
    "LEVELS",
    "LevelResult",
    "UncertaintyResult",
    "fit_interval",
    "sample_inputs",
    "study",
    "turn_paths",
]

#: The thesis's input uncertainty levels u = 3σ/mean (the core's ``UNCERTAINTY_LEVELS``).
LEVELS: tuple[float, ...] = tuple(_core.UNCERTAINTY_LEVELS)

#: Two-sided level of the intervals.
CONFIDENCE = 0.99

Fit = Literal["normal", "beta"]


def sample_inputs(n: int, u: float, rng: np.random.Generator,
                  factors: Sequence[FactorInfo] | None = None) -> np.ndarray:
    """``n`` draws of every factor: normal with σ = u·|nominal|/3, redrawn until inside the
    factor's physical domain."""
    if not 0 < u <= 1:
        raise ValueError(f"u must lie in (0, 1] (u = 3 sigma / mean, eq. 4.11), got {u}")
    infos = list(factors) if factors is not None else factor_table()
    out = np.empty((n, len(infos)))
    for j, f in enumerate(infos):
        sigma = u * abs(f.nominal) / 3
        col = f.nominal + sigma * rng.standard_normal(n)
        for _ in range(10_000):
            bad = ~np.array([f.contains(v) for v in col])
            if not bad.any():
                break
            col[bad] = f.nominal + sigma * rng.standard_normal(int(bad.sum()))
        else:  # pragma: no cover - needs a domain the normal almost never reaches
            raise ValueError(f"factor {f.name}: no draws inside its domain at u = {u}")
        out[:, j] = col
    return out


def fit_interval(values: np.ndarray, kind: Fit,
                 confidence: float = CONFIDENCE) -> tuple[dict[str, float], tuple[float, float],
                                                          dict[str, float]]:
    """Maximum-likelihood fit of ``kind`` to ``values``; returns its parameters, its central
    ``confidence`` interval and the Kolmogorov-Smirnov statistic and p-value of the fit.

    The beta lives on [0, 1] (loc 0, scale 1): the path error is a non-negative error per metre
    travelled, far below 1 for any path that resembles the nominal one.
    """
    # scipy.stats takes about half a second to import; only the fits need it (the predict
    # command, which samples inputs through this module, does not).
    from scipy import stats  # type: ignore[import-untyped]

    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if len(v) < 3 or np.ptp(v) == 0:
        raise ValueError(f"need at least 3 distinct finite values to fit, got {len(v)}")
    lo_q, hi_q = (1 - confidence) / 2, (1 + confidence) / 2
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        if kind == "normal":
            loc, scale = stats.norm.fit(v)
            dist = stats.norm(loc, scale)
            params = {"mean": float(loc), "std": float(scale)}
        elif kind == "beta":
            if np.any(v <= 0) or np.any(v >= 1):
                raise ValueError("beta fit needs values inside (0, 1)")
            a, b, _, _ = stats.beta.fit(v, floc=0.0, fscale=1.0)
            dist = stats.beta(a, b)
            params = {"a": float(a), "b": float(b)}
        else:
            raise ValueError(f"fit must be normal or beta, got {kind!r}")
        ks = stats.kstest(v, dist.cdf)
    interval = (float(dist.ppf(lo_q)), float(dist.ppf(hi_q)))
    return params, interval, {"ks_statistic": float(ks.statistic), "ks_pvalue": float(ks.pvalue)}


@dataclass
class LevelResult:
    """The output distribution at one input uncertainty level."""

    u: float
    values: np.ndarray
    fit: dict[str, float]
    fit_interval: tuple[float, float]
    empirical_interval: tuple[float, float]
    goodness: dict[str, float]
    fixed_terrain_values: np.ndarray | None = None

    @property
    def width(self) -> float:
        """Width of the fitted 99 % interval."""
        return self.fit_interval[1] - self.fit_interval[0]

    @property
    def std(self) -> float:
        """Sample standard deviation."""
        return float(np.nanstd(self.values, ddof=1))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (no raw values)."""
        d: dict[str, Any] = {
            "u": self.u, "n": int(np.sum(np.isfinite(self.values))),
            "mean": float(np.nanmean(self.values)), "std": self.std,
            "three_sigma": 3 * self.std, "fit": self.fit,
            "fit_interval_99": list(self.fit_interval), "width_99": self.width,
            "empirical_interval_99": list(self.empirical_interval), **self.goodness,
        }
        if self.fixed_terrain_values is not None:
            d["fixed_terrain_std"] = float(np.nanstd(self.fixed_terrain_values, ddof=1))
        return d


@dataclass
class UncertaintyResult:
    """Per level distributions, the u -> 0 asymptote and its decomposition."""

    maneuver: str
    output: str
    fit_kind: Fit
    levels: list[LevelResult]
    asymptote: dict[str, Any]
    terrain_values: np.ndarray | None
    runs: int
    wall_time: float
    extra: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {"maneuver": self.maneuver, "output": self.output, "fit": self.fit_kind,
                "levels": [lv.to_dict() for lv in self.levels], "asymptote": self.asymptote,
                "runs": self.runs, "wall_time": self.wall_time,
                "runs_per_second": self.runs / self.wall_time if self.wall_time > 0 else None,
                **self.extra}


def _asymptote(levels: list[LevelResult], terrain: np.ndarray | None, kind: Fit
               ) -> dict[str, Any]:
    u = np.array([lv.u for lv in levels])
    w = np.array([lv.width for lv in levels])
    var = np.array([lv.std**2 for lv in levels])
    # w² = w0² + c² u²: a straight line in (u², w²), intercept clipped at 0; it needs two
    # distinct levels (NaN otherwise).
    if len(np.unique(u)) >= 2:
        slope, intercept = np.polyfit(u**2, w**2, 1)
    else:
        slope = intercept = float("nan")
    out: dict[str, Any] = {
        "model": "width^2 = w0^2 + c^2 u^2",
        "w0": float(np.sqrt(max(intercept, 0.0))) if np.isfinite(intercept) else float("nan"),
        "c": float(np.sqrt(max(slope, 0.0))) if np.isfinite(slope) else float("nan"),
    }
    if terrain is not None:
        t = terrain[np.isfinite(terrain)]
        var_t = float(np.var(t, ddof=1))
        out["terrain_std"] = float(np.sqrt(var_t))
        try:
            _, iv, _ = fit_interval(t, kind)
            out["terrain_width_99"] = iv[1] - iv[0]
        except ValueError:
            out["terrain_width_99"] = float("nan")
        out["terrain_share"] = [float(min(var_t / v, 1.0)) for v in var]
        out["parameter_share"] = [float(max(1 - var_t / v, 0.0)) for v in var]
    fixed = [lv.fixed_terrain_values for lv in levels]
    if all(f is not None for f in fixed):
        var_p = np.array([np.nanvar(f, ddof=1) for f in fixed if f is not None])
        out["parameter_share_fixed_terrain"] = (var_p / var).tolist()
        if terrain is not None:
            out["interaction_share"] = (1 - np.asarray(out["terrain_share"])
                                        - var_p / var).tolist()
    return out


def study(maneuver: Literal["braking", "turning"], *, levels: Sequence[float] = LEVELS,
          n: int = 1000, seed: int = 0, terrain_runs: int = 0, decompose: bool = False,
          terrain_seed: int = 0, speed: float = 4.0, params: Params | None = None,
          fit: Fit | None = None, effects: Mapping[str, bool] | None = None,
          terrain_settings: Mapping[str, Any] | None = None,
          **engine: Any) -> UncertaintyResult:
    """Section 4.4: ``n`` runs at each level of ``levels``.

    Args:
        terrain_runs: Also run the nominal robot on this many terrain realisations (the
            terrain-only spread; 0: skip).
        decompose: Also run each level's samples on the one realisation ``terrain_seed`` (the
            parameters-only spread; doubles the runs).
        fit: ``"normal"`` or ``"beta"`` (default: normal for braking, beta for turning).
        effects: Model effects switched by name (``{"combined_slip": False}``).
        terrain_settings: The study terrain's midpoint-displacement settings to change
            (``iterations``, ``size``, ``amplitude``, ``pivot_pass``; default the core's
            ``STUDY_TERRAIN_*`` and :data:`~rough_terrain_env.analysis.study_engine.PIVOT_PASS`).
        engine: Options of :func:`~rough_terrain_env.analysis.study_engine.evaluate`; with
            ``out_dir`` each batch gets its own subfolder.
    """
    if n < 3:
        raise ValueError(f"n must be >= 3, got {n}")
    if not levels:
        raise ValueError("need at least one level")
    tags = [f"u{u:g}" for u in levels]
    if len(set(tags)) != len(tags):
        raise ValueError(f"levels must differ (each level's chunks get a folder named after "
                         f"it, {tags}), got {list(levels)}")
    kind: Fit = fit or ("normal" if maneuver == "braking" else "beta")
    start = time.perf_counter()
    infos = factor_table(params)
    build = ManeuverModel.braking if maneuver == "braking" else ManeuverModel.turning
    model = build(factors=[f.name for f in infos], params=params, speed=speed, effects=effects,
                  terrain_settings=dict(terrain_settings or {}))
    rng = np.random.default_rng([seed, 4, 4])
    base_dir = engine.pop("out_dir", None)

    batches: list[StudyOutputs] = []

    def run(x: np.ndarray, seeds: np.ndarray, tag: str) -> np.ndarray:
        sub = None if base_dir is None else f"{base_dir}/{tag}"
        r = evaluate(model, x, seeds, out_dir=sub, **engine)
        batches.append(r)
        return r.metric

    results = []
    runs = 0
    for u in levels:
        x = sample_inputs(n, u, rng, infos)
        seeds = rng.integers(0, 2**63, size=n, dtype=np.uint64)
        y = run(x, seeds, f"u{u:g}")
        runs += n
        fixed = None
        if decompose:
            fixed = run(x, np.full(n, terrain_seed, dtype=np.uint64), f"u{u:g}_fixed")
            runs += n
        params_fit, interval, good = fit_interval(y, kind)
        finite = y[np.isfinite(y)]
        emp = tuple(float(q) for q in np.quantile(finite, [(1 - CONFIDENCE) / 2,
                                                           (1 + CONFIDENCE) / 2]))
        results.append(LevelResult(float(u), y, params_fit, interval, (emp[0], emp[1]), good,
                                   fixed))
    terrain = None
    if terrain_runs > 0:
        nominal = np.array([[f.nominal for f in infos]] * terrain_runs)
        tseeds = rng.integers(0, 2**63, size=terrain_runs, dtype=np.uint64)
        terrain = run(nominal, tseeds, "terrain")
        runs += terrain_runs
    failures = int(sum(np.sum(~np.isfinite(lv.values)) for lv in results))
    extra: dict[str, Any] = {"n": n, "failures": failures}
    if base_dir is not None:
        extra["chunks"] = resume_summary(batches)
    return UncertaintyResult(maneuver, model.outputs[0], kind, results,
                             _asymptote(results, terrain, kind), terrain, runs,
                             time.perf_counter() - start, extra)


def turn_paths(n: int, u: float, *, seed: int = 0, speed: float = 4.0,
               params: Params | None = None, threads: int | None = None
               ) -> tuple[list[tuple[np.ndarray, np.ndarray]], tuple[np.ndarray, np.ndarray]]:
    """The paths of ``n`` turns at input uncertainty ``u`` on new terrain realisations, and the
    nominal path (figure 4.12)."""
    from rough_terrain_env import maneuvers

    infos = factor_table(params)
    model = ManeuverModel.turning(factors=[f.name for f in infos], params=params, speed=speed)
    rng = np.random.default_rng([seed, 12])
    x = sample_inputs(n, u, rng, infos)
    seeds = rng.integers(0, 2**63, size=n, dtype=np.uint64)
    paths = []
    for r in maneuvers.run_batch(model.cases(x, seeds.tolist()), threads):
        if not isinstance(r, BaseException):
            paths.append((np.asarray(r.path_x), np.asarray(r.path_y)))
    return paths, (np.asarray(model.nominal_x), np.asarray(model.nominal_y))
