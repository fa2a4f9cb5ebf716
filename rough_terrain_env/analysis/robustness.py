"""Robustness of controllers: how their success rate, score and metrics degrade with the
thesis's input uncertainty u (section 4.4: every factor of Table 4.1 normal about its nominal
with sigma = u mean / 3), and which factor hurts a controller most (Sobol total indices of its
score over the factors, as the thesis's section 4.3 does for the maneuvers).

* :func:`uncertainty_bands`: for each u, every controller's episodes on the same seeds, with
  the success rate (Wilson 95 % interval), the score (95 % interval) and metric bands (5th,
  50th and 95th percentiles); :func:`bands_figure` draws them on one figure.
* :func:`sobol_indices`: first and total indices of one controller's score over the eleven
  factors (uniform over nominal ±10 %, the Sobol study's range) and any further
  ``{"group.field": (lo, hi)}`` parameters (the effect library's magnitudes, once it is in the
  core). Each factor sample is scored on the same ``repeats`` episodes (their seeds fixed:
  common random numbers), so the score is a function of the factors alone.

``rough-terrain robustness`` runs both from the command line.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rough_terrain_env.analysis import controllers as ctl
from rough_terrain_env.analysis.benchmark import Level, apply_overrides, level

#: The metrics whose bands are reported, by task (see :data:`controllers.METRICS`).
BAND_METRICS: dict[str, tuple[str, ...]] = {
    "braking": ("peak_longitudinal_accel", "max_roll", "max_pitch"),
    "turning": ("path_error", "max_roll", "peak_vertical_accel"),
    "bump": ("mean_speed", "peak_vertical_accel", "max_pitch"),
    "ramp": ("mean_speed", "peak_vertical_accel", "max_pitch"),
    "ditch": ("mean_speed", "peak_vertical_accel", "max_pitch"),
}


@dataclass
class Band:
    """One controller at one uncertainty level."""

    controller: str
    uncertainty: float
    episodes: int
    success_rate: float
    success_interval: tuple[float, float]
    score: float
    score_interval: tuple[float, float]
    end_reasons: dict[str, int]
    #: Per metric, its 5th, 50th and 95th percentiles over the episodes that have it.
    metrics: dict[str, dict[str, float] | None]

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass
class BandsResult:
    """Every controller at every u, on one base level."""

    env_id: str
    base: Level
    levels: list[float]
    controllers: list[str]
    bands: list[Band]
    wall_time: float

    def of(self, controller: str) -> list[Band]:
        return [b for b in self.bands if b.controller == controller]

    def to_dict(self) -> dict[str, Any]:
        return {"env_id": self.env_id, "base_level": self.base.to_dict(),
                "uncertainty_levels": self.levels, "controllers": self.controllers,
                "bands": [b.to_dict() for b in self.bands], "wall_time": self.wall_time}


def _percentiles(values: Sequence[float | None]) -> dict[str, float] | None:
    v = np.asarray([x for x in values if x is not None], dtype=np.float64)
    if len(v) == 0:
        return None
    p5, p50, p95 = np.percentile(v, [5, 50, 95])
    return {"p5": float(p5), "p50": float(p50), "p95": float(p95)}


def uncertainty_bands(
    env_id: str,
    controllers: Sequence[ctl.Controller],
    levels: Sequence[float] | None = None,
    *,
    base: str | int = "nominal",
    episodes: int | None = None,
    seed: int | None = None,
    num_envs: int = 32,
    threads: int | None = None,
    progress: Callable[[str], None] | None = None,
) -> BandsResult:
    """Every controller at every uncertainty level u (default: the thesis's six) on the
    benchmark level ``base`` (its settings and seed; its own randomisation replaced by u; 0
    is nominal parameters), ``episodes`` each (default: the level's)."""
    from rough_terrain_env.envs import UNCERTAINTY_LEVELS

    us = [float(u) for u in (levels if levels is not None else UNCERTAINTY_LEVELS)]
    for u in us:
        if not 0.0 <= u <= 1.0:
            raise ValueError(f"uncertainty levels must lie in [0, 1], got {u}")
    task = ctl._task_of(env_id)
    base_level = level(env_id, base)
    overrides: dict[str, Any] = {}
    if episodes is not None:
        overrides["episodes"] = episodes
    if seed is not None:
        overrides["seed"] = seed
    base_level = apply_overrides(base_level, overrides)
    start = time.perf_counter()
    bands = []
    for u in us:
        lv = apply_overrides(base_level, {"uncertainty": u})
        for c in controllers:
            if progress is not None:
                progress(f"u = {u:g}: {c.name}")
            s = ctl.evaluate(env_id, c, cases=lv.cases(), num_envs=num_envs, threads=threads,
                             **lv.env_kwargs())
            metrics = {m: _percentiles([getattr(ep, m) for ep in s.episode_list])
                       for m in BAND_METRICS[task]}
            bands.append(Band(c.name, u, s.episodes, s.success_rate, s.success_interval,
                              s.score, s.score_interval, s.end_reasons, metrics))
    return BandsResult(env_id, base_level, us, [c.name for c in controllers], bands,
                       time.perf_counter() - start)


def bands_figure(result: BandsResult, path: str | Path) -> Path:
    """Success rate (with its 95 % interval) and each band metric (median, 5-95 % band)
    against u, every controller on the same axes."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    from rough_terrain_env.analysis._files import replace_atomically

    task = ctl._task_of(result.env_id)
    names = BAND_METRICS[task]
    fig = Figure(figsize=(4.0 * (1 + len(names)), 3.6), dpi=110)
    axes = fig.subplots(1, 1 + len(names))
    u = np.asarray(result.levels)
    for name in result.controllers:
        bands = result.of(name)
        rate = np.array([b.success_rate for b in bands])
        lo = np.array([b.success_interval[0] for b in bands])
        hi = np.array([b.success_interval[1] for b in bands])
        (line,) = axes[0].plot(u, rate, "o-", label=name)
        axes[0].fill_between(u, lo, hi, color=line.get_color(), alpha=0.2)
        for ax, metric in zip(axes[1:], names, strict=True):
            rows = [b.metrics.get(metric) for b in bands]
            ok = [i for i, r in enumerate(rows) if r is not None]
            if not ok:
                continue
            x = u[ok]
            ax.plot(x, [rows[i]["p50"] for i in ok], "o-",  # type: ignore[index]
                    color=line.get_color())
            ax.fill_between(x, [rows[i]["p5"] for i in ok],  # type: ignore[index]
                            [rows[i]["p95"] for i in ok],  # type: ignore[index]
                            color=line.get_color(), alpha=0.15)
    axes[0].set_ylim(-0.02, 1.02)
    axes[0].set_ylabel("success rate (95 % interval)")
    axes[0].legend(fontsize=7)
    for ax, metric in zip(axes[1:], names, strict=True):
        ax.set_ylabel(f"{ctl.METRICS[metric].split(',')[0]} (median, 5-95 %)", fontsize=8)
        ax.set_title(metric, fontsize=9)
    for ax in axes:
        ax.set_xlabel("input uncertainty u = 3 sigma / mean")
        ax.set_xscale("symlog", linthresh=0.02)
        ax.set_xlim(left=min(0.0, float(u.min())))
    fig.suptitle(f"{result.env_id.split('/')[-1]}, level {result.base.name}", fontsize=10)
    fig.tight_layout()
    return replace_atomically(path, lambda tmp: fig.savefig(tmp, format=Path(path).suffix[1:]))


@dataclass
class SobolIndices:
    """First-order and total Sobol indices of a controller's score."""

    env_id: str
    controller: str
    base: Level
    names: list[str]
    bounds: list[tuple[float, float]]
    first: list[float]
    first_conf: list[float]
    total: list[float]
    total_conf: list[float]
    n: int
    repeats: int
    episodes: int
    mean_score: float
    score_variance: float
    wall_time: float
    extra: dict[str, Any] = field(default_factory=dict)

    def ranking(self) -> list[tuple[str, float]]:
        """Factors by total index, largest first: what hurts this controller most."""
        return sorted(zip(self.names, self.total, strict=True), key=lambda kv: -kv[1])

    def to_dict(self) -> dict[str, Any]:
        return {**{k: v for k, v in self.__dict__.items() if k != "base"},
                "base_level": self.base.to_dict(), "ranking": self.ranking()}


def sobol_indices(
    env_id: str,
    controller: ctl.Controller,
    *,
    n: int = 64,
    repeats: int = 8,
    base: str | int = "nominal",
    seed: int = 0,
    params: Mapping[str, tuple[float, float]] | None = None,
    num_envs: int = 32,
    threads: int | None = None,
    progress: Callable[[str], None] | None = None,
) -> SobolIndices:
    """Sobol indices of ``controller``'s score over the eleven factors of Table 4.1 (uniform
    over nominal ±10 %) and the parameters in ``params`` (``{"group.field": (lo, hi)}``, e.g.
    the effect library's ``unmodelled.*`` magnitudes), on the benchmark level ``base``.

    Saltelli's scheme with base sample ``n`` gives ``n (k + 2)`` factor samples; each is
    scored as the mean score of ``repeats`` episodes whose seeds (terrain, speed, obstacle)
    are the same for every sample, so the indices split the variance the factors cause. The
    level's own randomisation is off (the factors are set per episode)."""
    import json

    from rough_terrain_env import _core
    from rough_terrain_env.analysis import sobol
    from rough_terrain_env.analysis.study_engine import factor_table
    from rough_terrain_env.envs._config import build_config
    from rough_terrain_env.params import Params

    if repeats < 1:
        raise ValueError(f"repeats must be >= 1, got {repeats}")
    lv = apply_overrides(level(env_id, base), {"uncertainty": 0.0})
    kwargs = lv.env_kwargs()
    cfg = build_config(ctl._task_of(env_id), kwargs)
    full = json.loads(_core.Env(json.dumps(cfg)).config_json())
    factors = factor_table(Params.from_dict(full["params"]), float(full["terrain"]["roughness"]))
    prob = sobol.problem(factors)
    extra = dict(params or {})
    for name, (lo, hi) in extra.items():
        if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
            raise ValueError(f"parameter {name}: range must be lo < hi, got ({lo}, {hi})")
        prob["names"].append(name)
        prob["bounds"].append([float(lo), float(hi)])
        prob["num_vars"] += 1
    x = sobol.sample(prob, n, seed)
    k_factors = len(factors)
    cases = []
    for row in x:
        opts: dict[str, Any] = {"factors": {f.name: float(v) for f, v in
                                            zip(factors, row[:k_factors], strict=True)}}
        if extra:
            opts["params"] = {name: float(v) for name, v in zip(extra, row[k_factors:],
                                                                strict=True)}
        for r in range(repeats):
            cases.append(ctl.Case(seed=lv.seed + seed + r, options=opts))
    start = time.perf_counter()
    if progress is not None:
        progress(f"{len(x)} factor samples x {repeats} episodes = {len(cases)} episodes")
    eps = ctl.run_episodes(env_id, controller, cases=cases, num_envs=num_envs, threads=threads,
                           **kwargs)
    y = np.array([ep.score for ep in eps]).reshape(len(x), repeats).mean(axis=1)
    if float(np.var(y)) == 0.0:
        raise ValueError(f"{controller.name} scores {y[0]:g} on every factor sample: no "
                         f"variance to split (try another level or more repeats)")
    idx = sobol.analyze(prob, y, seed + 1)
    return SobolIndices(
        env_id, controller.name, lv, list(prob["names"]),
        [(float(a), float(b)) for a, b in prob["bounds"]], idx["S1"].tolist(),
        idx["S1_conf"].tolist(), idx["ST"].tolist(), idx["ST_conf"].tolist(), n, repeats,
        len(cases), float(np.mean(y)), float(np.var(y)), time.perf_counter() - start)


def sobol_figure(results: Sequence[SobolIndices], path: str | Path) -> Path:
    """Total (and first-order) indices per factor, one group of bars per controller."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    from rough_terrain_env.analysis._files import replace_atomically

    names = results[0].names
    fig = Figure(figsize=(max(7.0, 0.6 * len(names) + 2), 4.0), dpi=110)
    ax = fig.add_subplot()
    width = 0.8 / len(results)
    xs = np.arange(len(names))
    for j, r in enumerate(results):
        off = (j - (len(results) - 1) / 2) * width
        ax.bar(xs + off, r.total, width, yerr=r.total_conf, capsize=2,
               label=f"{r.controller}: total")
        ax.bar(xs + off, np.clip(r.first, 0, None), width * 0.5, color="k", alpha=0.4,
               label="first order" if j == 0 else None)
    ax.set_xticks(xs, names, rotation=45, ha="right", fontsize=8)
    ax.set_ylabel("Sobol index of the score")
    ax.set_title(f"{results[0].env_id.split('/')[-1]}, level {results[0].base.name}: "
                 f"which uncertainty hurts most", fontsize=10)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return replace_atomically(path, lambda tmp: fig.savefig(tmp, format=Path(path).suffix[1:]))
