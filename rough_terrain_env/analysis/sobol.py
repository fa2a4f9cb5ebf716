"""Sobol sensitivity of the braking and turning maneuvers (thesis section 4.3, Appendix B.1).

Sampling (Saltelli's scheme over a scrambled Sobol' sequence) and estimators (Saltelli 2010 for
first-order, Jansen for total indices, with bootstrap confidence intervals) come from SALib.
Inputs are uniform over the factor's nominal value ±10 % (section 4.3.2: "the range for each
factor was set to 20 % of the mean"; the core's ``SOBOL_RANGE``).

Run counts: SALib's estimators need two base matrices and one mixed matrix per factor, so a
study with base sample ``n`` and ``k`` factors takes ``n (k + 2)`` runs; the thesis's
``N = n (k + 1)`` (eq. 4.2) counts one base matrix only, since its Appendix B.12 estimator gives
total indices but no first-order ones. ``n`` should be a power of two (the balance of the
Sobol' points); ``n = 1024`` is the nearest to the thesis's 1000.

Confidence intervals are SALib's bootstrap over the sample's rows, which treats the scrambled
Sobol' points as independent draws: for a smooth model they overstate the spread of the
estimates over independent scramblings by an order of magnitude (at n = 1024 the closed-form
check's mu index has a bootstrap half-width of 0.06 against a 5-95 % range of 0.001 over 100
scramblings, see :func:`convergence`), so read them as conservative.

Studies:

* :func:`closed_form_study` and :func:`stiff_simulation_study`: the check of section 4.3.2
  (figure 4.5) with the factors m_v, m_t, I_t and mu, on the analytic stopping distance and on
  the simulation with near-rigid springs;
* :func:`convergence`: the indices of the analytic model over repeated runs at growing sample
  sizes (figure 4.6), against exact values from Gauss-Legendre quadrature
  (:func:`reference_indices`);
* :func:`maneuver_study`: the eleven factors of Table 4.1 for braking (stopping distance) and
  turning (eq. 4.1 path error) on fractal terrain (figures 4.7, 4.8), with the terrain
  realisation random per run (the thesis), held fixed, or given its own factor, and the share
  of the output variance that the terrain realisation alone carries.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from SALib.analyze import sobol as salib_analyze  # type: ignore[import-untyped]
from SALib.sample import sobol as salib_sample  # type: ignore[import-untyped]

from rough_terrain_env import _core
from rough_terrain_env.analysis.study_engine import (
    FactorInfo,
    ManeuverModel,
    evaluate,
    factor_table,
    resume_summary,
)
from rough_terrain_env.params import Params

__all__ = [
    "CLOSED_FORM_FACTORS",
    "ConvergenceResult",
    "SobolResult",
    "closed_form_study",
    "convergence",
    "fast_closed_form",
    "maneuver_study",
    "problem",
    "reference_indices",
    "sample",
    "stiff_simulation_study",
    "terrain_seeds",
]

#: The factors of the closed-form check (section 4.3.2): m_v, m_t, I_t, mu.
CLOSED_FORM_FACTORS = ("body_mass", "wheel_mass", "wheel_inertia", "ground_friction")

#: Name of the pseudo-factor that carries the terrain realisation in ``terrain="factor"``.
TERRAIN_FACTOR = "terrain_realisation"

TerrainMode = Literal["random", "fixed", "factor"]


@dataclass
class SobolResult:
    """Indices of one study; ``*_conf`` are the half-widths of the bootstrap confidence
    intervals at ``conf_level``."""

    maneuver: str
    model: str
    names: list[str]
    symbols: list[str]
    bounds: np.ndarray
    first: np.ndarray
    first_conf: np.ndarray
    total: np.ndarray
    total_conf: np.ndarray
    n: int
    runs: int
    wall_time: float
    conf_level: float
    failures: int = 0
    extra: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: per factor ``name``, ``bounds``, ``first``, ``total`` and their
        confidence half-widths, plus sizes and the wall time."""
        return {
            "maneuver": self.maneuver,
            "model": self.model,
            "n": self.n,
            "runs": self.runs,
            "wall_time": self.wall_time,
            "runs_per_second": self.runs / self.wall_time if self.wall_time > 0 else None,
            "conf_level": self.conf_level,
            "failures": self.failures,
            "factors": [
                {"name": nm, "symbol": sy, "bounds": [float(b[0]), float(b[1])],
                 "first": float(f), "first_conf": float(fc), "total": float(t),
                 "total_conf": float(tc)}
                for nm, sy, b, f, fc, t, tc in zip(self.names, self.symbols, self.bounds,
                                                   self.first, self.first_conf, self.total,
                                                   self.total_conf, strict=True)
            ],
            **self.extra,
        }


def problem(factors: Sequence[FactorInfo],
            range_: float | Mapping[str, float] = _core.SOBOL_RANGE) -> dict[str, Any]:
    """SALib problem: each factor uniform over nominal·(1 ± range/2); ``range_`` is one width
    for all, or widths by factor name (the others at the thesis's 20 %)."""
    def width(name: str) -> float:
        if isinstance(range_, Mapping):
            return float(range_.get(name, _core.SOBOL_RANGE))
        return float(range_)
    unknown = sorted(set(range_) - {f.name for f in factors}) if isinstance(range_, Mapping) \
        else []
    if unknown:
        raise ValueError(f"factor ranges name unknown factors {unknown}")
    bounds = [[f.nominal * (1 - width(f.name) / 2), f.nominal * (1 + width(f.name) / 2)]
              for f in factors]
    for f, (lo, hi) in zip(factors, bounds, strict=True):
        if not (f.contains(lo) and f.contains(hi)):
            raise ValueError(f"factor {f.name}: range [{lo}, {hi}] leaves its physical domain")
    return {"num_vars": len(factors), "names": [f.name for f in factors], "bounds": bounds}


def _check_n(n: int) -> None:
    if n < 2:
        raise ValueError(f"n must be >= 2, got {n}")


Sampler = Literal["sobol", "random"]


def sample(prob: dict[str, Any], n: int, seed: int, sampler: Sampler = "sobol") -> np.ndarray:
    """Saltelli's matrix (``n (k + 2)`` rows) for first and total indices: from scrambled
    Sobol' points (SALib), or with ``sampler="random"`` from independent uniform matrices A and
    B (plain Monte Carlo, as the thesis's estimates were), in SALib's row layout."""
    _check_n(n)
    if sampler == "random":
        k = prob["num_vars"]
        bounds = np.asarray(prob["bounds"], dtype=float)
        rng = np.random.default_rng([seed, 5])
        a, b = rng.random((n, k)), rng.random((n, k))
        rows = np.empty((n, k + 2, k))
        rows[:, 0], rows[:, -1] = a, b
        for i in range(k):
            rows[:, 1 + i] = a
            rows[:, 1 + i, i] = b[:, i]
        unit = rows.reshape(n * (k + 2), k)
        out: np.ndarray = bounds[:, 0] + unit * (bounds[:, 1] - bounds[:, 0])
        return out
    if sampler != "sobol":
        raise ValueError(f"sampler must be sobol or random, got {sampler!r}")
    with warnings.catch_warnings():
        # A base size that is not a power of two only loosens the Sobol' points' balance.
        warnings.filterwarnings("ignore", message=".*balance properties.*")
        x: np.ndarray = salib_sample.sample(prob, n, calc_second_order=False, scramble=True,
                                            seed=seed)
    return x


def analyze(prob: dict[str, Any], y: np.ndarray, seed: int, *, resamples: int = 200,
            conf_level: float = 0.95) -> dict[str, np.ndarray]:
    """First and total indices with bootstrap half-widths (SALib)."""
    if not np.all(np.isfinite(y)):
        raise ValueError(f"{int(np.sum(~np.isfinite(y)))} model outputs are not finite")
    with np.errstate(divide="ignore", invalid="ignore"):
        r = salib_analyze.analyze(prob, y, calc_second_order=False, num_resamples=resamples,
                                  conf_level=conf_level, seed=seed, print_to_console=False)
    return {k: np.asarray(r[k], dtype=float) for k in ("S1", "S1_conf", "ST", "ST_conf")}


def _result(maneuver: str, model: str, prob: dict[str, Any], symbols: list[str], y: np.ndarray,
            n: int, wall: float, seed: int, conf_level: float, failures: int = 0,
            **extra: Any) -> SobolResult:
    idx = analyze(prob, y, seed + 1, conf_level=conf_level)
    return SobolResult(maneuver, model, list(prob["names"]), symbols, np.asarray(prob["bounds"]),
                       idx["S1"], idx["S1_conf"], idx["ST"], idx["ST_conf"], n, len(y), wall,
                       conf_level, failures, extra)


def _factors(names: Sequence[str], params: Params | None,
             roughness: float | None = None) -> list[FactorInfo]:
    table = {f.name: f for f in factor_table(params, roughness)}
    missing = [nm for nm in names if nm not in table]
    if missing:
        raise ValueError(f"unknown factor(s) {missing}; expected some of {list(table)}")
    return [table[nm] for nm in names]


def fast_closed_form(x: np.ndarray, *, model: Literal["exact", "thesis"] = "exact",
                     speed: float = 4.0, params: Params | None = None) -> np.ndarray:
    """The closed form on columns (m_v, m_t, I_t scale, peak mu), vectorised: eq. 4.10's
    setting, where mu is a plain input.

    The sliding friction is the peak friction times the ratio the Magic Formula realises for
    the *nominal* robot (``realised_sliding_friction``). :func:`closed_form_study` instead
    finds each sample's own ratio at its own rear load; the two differ by up to 2 % in
    distance over the ±10 % ranges, and so slightly in the small indices (m_t: 0.005 here
    against 0.003 there). This form is the analytic model of the convergence study
    (figure 4.6), which evaluates it millions of times, with its own exact reference values.
    """
    p = params if params is not None else Params.defaults()
    x = np.asarray(x, dtype=float).reshape(-1, 4)
    ratio = _core.realised_sliding_friction_of(p.to_json(), speed) / p["tire.friction"]
    n = len(x)
    cols = np.column_stack([
        x[:, 0], x[:, 1], x[:, 2] * p["wheel.spin_inertia"],
        np.full(n, p["wheel.radius"]), np.full(n, p["body.cg_h"]),
        np.full(n, p["geometry.wheelbase"]), np.full(n, p["body.cg_b"]),
        x[:, 3] * ratio, np.full(n, speed)])
    out: np.ndarray = _core.braking_closed_form(np.ascontiguousarray(cols), model)
    return out


def closed_form_study(n: int = 1024, *, model: Literal["exact", "thesis"] = "exact",
                      seed: int = 0, speed: float = 4.0, params: Params | None = None,
                      conf_level: float = 0.95) -> SobolResult:
    """Section 4.3.2 on the analytic stopping distance: m_v, m_t, I_t, mu.

    ``model="exact"`` is the rigid car derived again in ``closed_form.rs``; ``"thesis"`` is
    the thesis's B.15-B.18 with its slips corrected. Each sample's sliding friction is what the
    Magic Formula realises at its rear load, so the friction factor is the peak friction, as in
    the simulation.
    """
    start = time.perf_counter()
    factors = _factors(CLOSED_FORM_FACTORS, params)
    prob = problem(factors)
    x = sample(prob, n, seed)
    p = params if params is not None else Params.defaults()
    y = _core.braking_closed_form_from_factors(p.to_json(), list(CLOSED_FORM_FACTORS), x, speed,
                                               model)
    return _result("braking", f"closed-form ({model})", prob, [f.symbol for f in factors], y, n,
                   time.perf_counter() - start, seed, conf_level)


def stiff_simulation_study(n: int = 1024, *, seed: int = 0, speed: float = 4.0,
                           params: Params | None = None, conf_level: float = 0.95,
                           **engine: Any) -> SobolResult:
    """Section 4.3.2 on the simulation: near-rigid springs (``validation::stiff_robot``), flat
    ground, rear wheels locked, same factors and ranges as :func:`closed_form_study`.

    ``engine`` goes to :func:`~rough_terrain_env.analysis.study_engine.evaluate` (``out_dir``,
    ``backend``, ``threads``, ``chunk_size``, ``progress``).
    """
    start = time.perf_counter()
    factors = _factors(CLOSED_FORM_FACTORS, params)
    prob = problem(factors)
    x = sample(prob, n, seed)
    m = ManeuverModel.braking(factors=CLOSED_FORM_FACTORS, params=params, speed=speed,
                              terrain="flat", stiff=True)
    r = evaluate(m, x, **engine)
    chunks = {"chunks": resume_summary([r])} if engine.get("out_dir") is not None else {}
    return _result("braking", "simulation (stiff)", prob, [f.symbol for f in factors], r.metric,
                   n, time.perf_counter() - start, seed, conf_level, r.failures,
                   runs_per_second=r.runs_per_second, **chunks)


def _gauss_grid(bounds: np.ndarray, nodes: int) -> tuple[list[np.ndarray], list[np.ndarray]]:
    t, w = np.polynomial.legendre.leggauss(nodes)
    pts = [lo + (hi - lo) * (t + 1) / 2 for lo, hi in bounds]
    return pts, [w / 2 for _ in bounds]


def reference_indices(*, model: Literal["exact", "thesis"] = "exact", nodes: int = 12,
                      speed: float = 4.0, params: Params | None = None,
                      per_sample_friction: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Exact first and total indices of the analytic model over the study's ranges, by tensor
    Gauss-Legendre quadrature (``nodes`` per factor): the solid lines of figure 4.6.

    The model is :func:`fast_closed_form`, or with ``per_sample_friction`` the model of
    :func:`closed_form_study` (each sample's own sliding friction; ``nodes**4`` parameter sets,
    about 0.1 ms each). The stopping distance is smooth in its four inputs, so a few nodes are
    exact to far below the Monte Carlo error (6 and 12 nodes agree to 9 digits).
    """
    prob = problem(_factors(CLOSED_FORM_FACTORS, params))
    pts, wts = _gauss_grid(np.asarray(prob["bounds"]), nodes)
    grid = np.stack(np.meshgrid(*pts, indexing="ij"), axis=-1).reshape(-1, 4)
    if per_sample_friction:
        p = params if params is not None else Params.defaults()
        f = _core.braking_closed_form_from_factors(p.to_json(), list(CLOSED_FORM_FACTORS),
                                                   np.ascontiguousarray(grid), speed, model)
    else:
        f = fast_closed_form(grid, model=model, speed=speed, params=params)
    f = f.reshape([nodes] * 4)
    w = wts[0][:, None, None, None] * wts[1][None, :, None, None] \
        * wts[2][None, None, :, None] * wts[3][None, None, None, :]
    mean = np.sum(w * f)
    var = np.sum(w * (f - mean) ** 2)
    first, total = np.empty(4), np.empty(4)
    for i in range(4):
        others = tuple(j for j in range(4) if j != i)
        wi = wts[i]
        w_others = w.sum(axis=i, keepdims=True)
        cond_mean_i = np.sum(w * f, axis=others, keepdims=True) / np.sum(w, axis=others,
                                                                         keepdims=True)
        first[i] = np.sum(wi * (cond_mean_i.reshape(-1) - mean) ** 2) / var
        mean_over_i = np.sum(w * f, axis=i, keepdims=True) / w_others
        total[i] = np.sum(w * (f - mean_over_i) ** 2) / var
    return first, total


@dataclass
class ConvergenceResult:
    """Indices of the analytic model over ``repeats`` independent runs per base size."""

    sizes: list[int]
    names: list[str]
    symbols: list[str]
    first: np.ndarray
    total: np.ndarray
    reference_first: np.ndarray
    reference_total: np.ndarray
    wall_time: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary: per size and factor the median and the 5-95 % range."""
        rows = []
        for s, tot in zip(self.sizes, self.total, strict=True):
            q = np.quantile(tot, [0.05, 0.5, 0.95], axis=0)
            rows.append({"n": s, "total_p05": q[0].tolist(), "total_median": q[1].tolist(),
                         "total_p95": q[2].tolist(),
                         "total_rmse": np.sqrt(np.mean((tot - self.reference_total) ** 2,
                                                       axis=0)).tolist()})
        return {"names": self.names, "repeats": int(self.total.shape[1]),
                "reference_first": self.reference_first.tolist(),
                "reference_total": self.reference_total.tolist(), "sizes": rows,
                "wall_time": self.wall_time}


def convergence(sizes: Sequence[int] = (32, 64, 128, 256, 512, 1024, 2048, 4096), *,
                repeats: int = 100, seed: int = 0, model: Literal["exact", "thesis"] = "exact",
                speed: float = 4.0, params: Params | None = None,
                sampler: Sampler = "sobol") -> ConvergenceResult:
    """Figure 4.6: the closed-form check run ``repeats`` times at each base size (independent
    scramblings, or independent Monte Carlo draws with ``sampler="random"``), against the
    quadrature values."""
    if repeats < 1:
        raise ValueError(f"repeats must be >= 1, got {repeats}")
    start = time.perf_counter()
    factors = _factors(CLOSED_FORM_FACTORS, params)
    prob = problem(factors)
    first = np.empty((len(sizes), repeats, 4))
    total = np.empty((len(sizes), repeats, 4))
    for a, n in enumerate(sizes):
        for r in range(repeats):
            s = seed + 1000 * a + r
            x = sample(prob, n, s, sampler)
            y = fast_closed_form(x, model=model, speed=speed, params=params)
            # The bootstrap is not needed here: the spread over repeats is the point.
            idx = analyze(prob, y, s, resamples=2)
            first[a, r], total[a, r] = idx["S1"], idx["ST"]
    ref_first, ref_total = reference_indices(model=model, speed=speed, params=params)
    return ConvergenceResult(list(sizes), list(prob["names"]), [f.symbol for f in factors],
                             first, total, ref_first, ref_total, time.perf_counter() - start)


def terrain_seeds(x: np.ndarray, terrain: TerrainMode, *, seed: int = 0,
                  terrain_seed: int = 0) -> np.ndarray:
    """Terrain seed of every row of a Saltelli matrix ``x``.

    ``random``: independent seeds drawn from ``seed``; ``fixed``: ``terrain_seed`` everywhere;
    ``factor``: the last column of ``x`` (in [0, 1]) scaled to 53-bit seeds, so rows that share
    the column's value (a base row and the mixed rows of the other factors) share the
    realisation, as a Sobol factor must.
    """
    if terrain == "random":
        return np.random.default_rng([seed, 7]).integers(0, 2**63, size=len(x), dtype=np.uint64)
    if terrain == "fixed":
        return np.full(len(x), terrain_seed, dtype=np.uint64)
    if terrain == "factor":
        u = np.minimum(x[:, -1], np.nextafter(1.0, 0.0))
        return (u * float(2**53)).astype(np.uint64)
    raise ValueError(f"terrain must be random, fixed or factor, got {terrain!r}")


def maneuver_study(maneuver: Literal["braking", "turning"], n: int = 1024, *, seed: int = 0,
                   terrain: TerrainMode = "random", terrain_seed: int = 0,
                   terrain_runs: int = 0, speed: float = 4.0, params: Params | None = None,
                   factors: Sequence[str] | None = None, conf_level: float = 0.95,
                   effects: Mapping[str, bool] | None = None,
                   terrain_settings: Mapping[str, Any] | None = None,
                   factor_range: float | Mapping[str, float] = _core.SOBOL_RANGE,
                   **engine: Any) -> SobolResult:
    """Section 4.3.3: total (and first-order) indices of the Table 4.1 factors for braking
    (stopping distance) or turning (eq. 4.1 path error) on fractal terrain.

    Args:
        terrain: ``"random"``: a new terrain realisation for every run (the thesis; its
            variance then adds to every factor's total index); ``"fixed"``: one realisation
            (seed ``terrain_seed``) for all runs, so the indices are those of the parameters at
            that realisation; ``"factor"``: the realisation is an extra factor
            ``terrain_realisation`` (uniform on [0, 1) mapped to the seed), whose first-order
            index is the share of the variance the realisation alone carries.
        terrain_runs: If > 0, also run the nominal robot on that many realisations and report
            ``terrain_share``: their variance over the study's output variance.
        effects: Model effects switched by name (``{"combined_slip": False}``).
        terrain_settings: The study terrain's midpoint-displacement settings to change
            (``iterations``, ``size``, ``amplitude``, ``pivot_pass``; default the core's
            ``STUDY_TERRAIN_*`` and :data:`~rough_terrain_env.analysis.study_engine.PIVOT_PASS`).
        factor_range: Width of each factor's uniform range over its nominal value (the
            thesis's "20 % of the mean"), or widths by factor name.
        engine: Options of :func:`~rough_terrain_env.analysis.study_engine.evaluate`; with
            ``out_dir`` the study's batch and the terrain runs get subfolders of it.
    """
    if terrain not in ("random", "fixed", "factor"):
        raise ValueError(f"terrain must be random, fixed or factor, got {terrain!r}")
    start = time.perf_counter()
    names = [f.name for f in factor_table()] if factors is None else list(factors)
    infos = _factors(names, params)
    prob = problem(infos, factor_range)
    symbols = [f.symbol for f in infos]
    if terrain == "factor":
        prob = {"num_vars": prob["num_vars"] + 1, "names": [*prob["names"], TERRAIN_FACTOR],
                "bounds": [*prob["bounds"], [0.0, 1.0]]}
        symbols.append("terrain")
    x = sample(prob, n, seed)
    k = len(names)
    seeds = terrain_seeds(x, terrain, seed=seed, terrain_seed=terrain_seed)
    build = ManeuverModel.braking if maneuver == "braking" else ManeuverModel.turning
    m = build(factors=names, params=params, speed=speed, terrain="fractal", effects=effects,
              terrain_settings=dict(terrain_settings or {}))
    base_dir = engine.pop("out_dir", None)

    def sub(tag: str) -> str | None:
        return None if base_dir is None else f"{base_dir}/{tag}"

    r = evaluate(m, x[:, :k], seeds, out_dir=sub("sobol"), **engine)
    y = r.metric
    extra: dict[str, Any] = {"terrain_mode": terrain, "runs_per_second": r.runs_per_second,
                             "output": m.outputs[0], "output_mean": float(np.nanmean(y)),
                             "output_std": float(np.nanstd(y))}
    if maneuver == "turning":
        extra["rollovers"] = int(np.nansum(r.values[:, 1]))
    if terrain_runs > 0:
        nominal = np.array([[f.nominal for f in infos]] * terrain_runs)
        tseeds = np.random.default_rng([seed, 11]).integers(0, 2**63, size=terrain_runs,
                                                            dtype=np.uint64)
        t = evaluate(m, nominal, tseeds, out_dir=sub("terrain"), **engine)
        extra["terrain_runs"] = terrain_runs
        extra["terrain_std"] = float(np.nanstd(t.metric, ddof=1))
        extra["terrain_share"] = float(np.nanvar(t.metric, ddof=1) / np.nanvar(y, ddof=1))
    if base_dir is not None:
        extra["chunks"] = resume_summary([r] + ([t] if terrain_runs > 0 else []))
    if r.failures:
        bad = ~np.isfinite(y)
        raise ValueError(f"{int(bad.sum())} of {len(y)} runs failed (first: "
                         f"{next(e for e in r.errors if e)}); Sobol estimates need every run")
    return _result(maneuver, f"simulation (terrain {terrain})", prob, symbols, y, n,
                   time.perf_counter() - start, seed, conf_level, r.failures, **extra)
