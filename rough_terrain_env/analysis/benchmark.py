"""The controller benchmark suite: levels per task from easy to hard, each a fixed set of
episodes (its own seed, count and settings), and every controller's score on each.

A level changes what the task's episodes draw (approach speeds, obstacle ranges and widths,
terrain roughness D, ground), adds sensor noise and the thesis's parameter randomisation
(u = 3 sigma / mean of eq. 4.11), and, once the effect library is in the core, unmodelled
effects (``Level.unmodelled``: ``{"unmodelled.<effect>.<param>": value}`` overrides). The
levels of a task get harder in order; the hardest is meant to be unsaturated by the baseline
and by a quickly trained policy (the docs list what each scores).

The suite is versioned (:data:`SUITE_VERSION`): a level's settings, seed and episode count
never change within a version, so scores of one version compare across runs, machines and
controllers; a deterministic controller gets the same score every run. ::

    from rough_terrain_env.analysis import benchmark, controllers

    result = benchmark.run("RoughTerrain/Braking-v0",
                           [controllers.baseline("RoughTerrain/Braking-v0")])
    print(benchmark.markdown(result))

``rough-terrain benchmark`` runs it from the command line (JSON, Markdown, a figure, videos).
"""

from __future__ import annotations

import copy
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from rough_terrain_env.analysis import controllers as ctl

#: Name of the suite in results.
SUITE = "rough-terrain-bench"
#: Version of the levels' definitions; bump it whenever any level changes.
SUITE_VERSION = 1
#: Episodes per level.
DEFAULT_EPISODES = 200


@dataclass(frozen=True)
class Level:
    """One level of a task: ``config`` is merged into the environment's configuration
    (``task_settings``, ``terrain``, ...), ``uncertainty`` is u of the thesis's normal
    randomisation (0: nominal parameters), ``unmodelled`` the effect library's parameter
    overrides (a level with any runs only where the core has the effect library)."""

    name: str
    title: str
    description: str
    seed: int
    config: Mapping[str, Any] = field(default_factory=dict)
    uncertainty: float = 0.0
    sensor_noise: bool = False
    unmodelled: Mapping[str, float] = field(default_factory=dict)
    episodes: int = DEFAULT_EPISODES

    def env_kwargs(self) -> dict[str, Any]:
        """The environment's keyword arguments for this level."""
        from rough_terrain_env.envs import normal_randomization

        kwargs: dict[str, Any] = {"sensor_noise": self.sensor_noise}
        config = copy.deepcopy(dict(self.config))
        if config:
            kwargs["config"] = config
        if self.uncertainty > 0:
            kwargs["randomization"] = normal_randomization(self.uncertainty)
        if self.unmodelled:
            kwargs["params"] = dict(self.unmodelled)
        return kwargs

    def cases(self) -> list[ctl.Case]:
        """The level's episodes: episode j is reset with seed ``seed + j`` (terrain, speed,
        obstacle, parameter draws), whatever the number of sub-environments."""
        return [ctl.Case(self.seed + j) for j in range(self.episodes)]

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name, "title": self.title, "description": self.description,
            "seed": self.seed, "episodes": self.episodes, "config": copy.deepcopy(
                dict(self.config)), "uncertainty": self.uncertainty,
            "sensor_noise": self.sensor_noise, "unmodelled": dict(self.unmodelled),
        }


def _ts(**settings: Any) -> dict[str, Any]:
    return {"task_settings": settings}


def _merge(*parts: Mapping[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for part in parts:
        for key, value in part.items():
            if isinstance(value, Mapping) and isinstance(out.get(key), dict):
                out[key] = _merge(out[key], value)
            else:
                out[key] = copy.deepcopy(value)
    return out


_ROUGH = {"terrain": {"roughness": 2.7}}
_FRACTAL = {"terrain": {"ground": "fractal"}}
_FRACTAL_ROUGH = {"terrain": {"ground": "fractal", "roughness": 2.7}}
#: An obstacle wider than the allowed area (|y| <= 2.5 m on Braking-v0): only a stop succeeds.
_FULL_LANE = _ts(obstacle_width=[6.0, 6.0], obstacle_offset=[0.0, 0.0])


def _braking() -> tuple[Level, ...]:
    return (
        Level("nominal", "Nominal",
              "the task's defaults: 3-5 m/s, obstacle 2-6 m ahead, 0.4-1 m wide, D = 2.5",
              seed=1_000),
        Level("rough-fast", "Rough and fast",
              "rougher ground (D = 2.7) and approaches at 4-7.4 m/s (Table 3.2's top speed)",
              seed=2_000, config=_merge(_ROUGH, _ts(speed=[4.0, 7.4]))),
        Level("full-lane", "Obstacle across the lane",
              "the obstacle spans the allowed area, so only a stop succeeds; 3-5 m/s, 3-6 m",
              seed=3_000, config=_merge(_FULL_LANE, _ts(obstacle_range=[3.0, 6.0]))),
        Level("short-range", "Short warning, full lane",
              "the lane-wide obstacle 2-4.5 m ahead at 3-5.5 m/s, sensor noise",
              seed=4_000, sensor_noise=True,
              config=_merge(_FULL_LANE, _ts(obstacle_range=[2.0, 4.5], speed=[3.0, 5.5]))),
        Level("hardest", "Everything",
              "full lane, D = 2.7, 4-7.4 m/s, 2.5-6 m, sensor noise, parameters at u = 0.3",
              seed=5_000, sensor_noise=True, uncertainty=0.3,
              config=_merge(_FULL_LANE, _ROUGH, _ts(obstacle_range=[2.5, 6.0],
                                                    speed=[4.0, 7.4]))),
    )


def _turning() -> tuple[Level, ...]:
    return (
        Level("nominal", "Nominal",
              "the thesis's turn: 4 m/s, obstacle 3 m ahead, D = 2.5, left or right",
              seed=1_000),
        Level("rough", "Rough ground", "D = 2.7", seed=2_000, config=_ROUGH),
        Level("fast", "Faster", "approaches at 4-5.5 m/s on D = 2.5", seed=3_000,
              config=_ts(speed=[4.0, 5.5])),
        Level("uncertain", "Uncertain robot",
              "parameters at u = 0.3 (Table 4.1's eleven factors), sensor noise",
              seed=4_000, uncertainty=0.3, sensor_noise=True),
        Level("hardest", "Everything",
              "D = 2.7, 4-5.5 m/s, obstacle 2.5-3 m ahead, sensor noise, u = 0.3",
              seed=5_000, uncertainty=0.3, sensor_noise=True,
              config=_merge(_ROUGH, _ts(speed=[4.0, 5.5], obstacle_range=[2.5, 3.0]))),
    )


#: The larger obstacle of each traverse task's two hardest levels (Table 3.2's are 25 mm, 100 mm
#: and 300 x 35 mm), and the speeds it is met at.
_BIGGER: dict[str, tuple[dict[str, Any], str, list[float]]] = {
    "bump": ({"bump": {"height": 0.035, "length": 0.089}}, "a 35 mm bump", [1.5, 4.0]),
    "ramp": ({"ramp": {"length": 0.61, "height": 0.18}}, "a 180 mm ramp and drop", [4.0, 7.4]),
    "ditch": ({"ditch": {"width": 0.4, "depth": 0.05}}, "a 400 x 50 mm ditch", [4.0, 7.4]),
}


def _traverse(task: str) -> tuple[Level, ...]:
    fast = {"bump": [4.0, 7.4], "ramp": [4.0, 7.4], "ditch": [2.0, 9.0]}[task]
    bigger, what, speeds = _BIGGER[task]
    hard_speeds = [min(speeds[0], fast[0]), max(speeds[1], fast[1])]
    return (
        Level("nominal", "Nominal",
              "the task's defaults: flat ground, the validation runs' speeds", seed=1_000),
        Level("fast", "Fast", f"approaches at {fast[0]:g}-{fast[1]:g} m/s", seed=2_000,
              config=_ts(speed=fast)),
        Level("fractal", "On fractal ground", "the obstacle on fractal ground, D = 2.5",
              seed=3_000, config=_FRACTAL),
        Level("bigger", "Bigger obstacle", f"{what} at {speeds[0]:g}-{speeds[1]:g} m/s",
              seed=4_000, config=_ts(obstacles=bigger, speed=speeds)),
        Level("hardest", "Everything",
              f"{what} on fractal ground (D = 2.7) at {hard_speeds[0]:g}-{hard_speeds[1]:g} "
              f"m/s, 0.5-1.5 m ahead, sensor noise, parameters at u = 0.3",
              seed=5_000, sensor_noise=True, uncertainty=0.3,
              config=_merge(_FRACTAL_ROUGH, _ts(obstacles=bigger, speed=hard_speeds,
                                                obstacle_range=[0.5, 1.5]))),
    )


#: The suite's levels by task, easiest first.
LEVELS: dict[str, tuple[Level, ...]] = {
    "braking": _braking(),
    "turning": _turning(),
    "bump": _traverse("bump"),
    "ramp": _traverse("ramp"),
    "ditch": _traverse("ditch"),
}


def has_unmodelled_effects() -> bool:
    """Whether the core has the effect library (``_core.unmodelled_effects``)."""
    from rough_terrain_env import _core

    return hasattr(_core, "unmodelled_effects")


def levels(env_id: str) -> tuple[Level, ...]:
    """The levels of ``env_id``'s task that this build can run, easiest first (levels with
    unmodelled effects need the effect library)."""
    task = ctl._task_of(env_id)
    return tuple(lv for lv in LEVELS[task] if not lv.unmodelled or has_unmodelled_effects())


def level(env_id: str, name: str | int) -> Level:
    """A level of ``env_id`` by name or by position (0: the easiest)."""
    options = levels(env_id)
    if isinstance(name, int) or (isinstance(name, str) and name.isdigit()):
        i = int(name)
        if not 0 <= i < len(options):
            raise ValueError(f"level {name}: {env_id} has levels 0 to {len(options) - 1}")
        return options[i]
    for lv in options:
        if lv.name == name:
            return lv
    raise ValueError(f"unknown level {name!r} of {env_id}; expected one of "
                     f"{', '.join(lv.name for lv in options)} (or 0-{len(options) - 1})")


@dataclass
class LevelResult:
    """A controller's :class:`~rough_terrain_env.analysis.controllers.Score` on a level."""

    level: Level
    score: ctl.Score

    def to_dict(self) -> dict[str, Any]:
        return {"level": self.level.name, **self.score.to_dict()}


@dataclass
class SuiteResult:
    """Every controller on every level run, and what was changed from the suite's
    definitions (``overrides``: then the scores are not the suite's)."""

    env_id: str
    levels: list[Level]
    results: list[LevelResult]
    controllers: list[str]
    overrides: dict[str, Any] = field(default_factory=dict)

    def score_of(self, controller: str, level: str) -> ctl.Score:
        for r in self.results:
            if r.score.controller == controller and r.level.name == level:
                return r.score
        raise KeyError(f"no result for {controller!r} on {level!r}")

    def overall(self) -> list[dict[str, Any]]:
        """Each controller's mean score over the levels run."""
        rows = []
        for name in self.controllers:
            scores = [r.score.score for r in self.results if r.score.controller == name]
            rows.append({"controller": name, "score": float(np.mean(scores)),
                         "levels": len(scores)})
        return rows

    def to_dict(self) -> dict[str, Any]:
        return {
            "suite": SUITE,
            "suite_version": SUITE_VERSION,
            "env_id": self.env_id,
            "level": self.levels[0].name if len(self.levels) == 1 else None,
            "levels": [lv.to_dict() for lv in self.levels],
            "overrides": dict(self.overrides),
            "canonical": not self.overrides,
            "results": [r.to_dict() for r in self.results],
            "overall": self.overall(),
        }


def run(
    env_id: str,
    controllers: Sequence[ctl.Controller],
    *,
    level_names: Sequence[str | int] | None = None,
    episodes: int | None = None,
    seed: int | None = None,
    uncertainty: float | None = None,
    sensor_noise: bool | None = None,
    num_envs: int = 32,
    threads: int | None = None,
    progress: Callable[[str], None] | None = None,
    on_score: Callable[[Level, ctl.Controller, ctl.Score], None] | None = None,
) -> SuiteResult:
    """Runs every controller on the levels (all of ``env_id``'s by default).

    ``episodes``, ``seed``, ``uncertainty`` and ``sensor_noise`` replace the levels' own
    (``seed`` is then added to each level's: other episodes, the same settings); the result
    records them in ``overrides``, and its scores are no longer the suite's."""
    chosen = (list(levels(env_id)) if level_names is None
              else [level(env_id, n) for n in level_names])
    overrides: dict[str, Any] = {}
    if episodes is not None:
        overrides["episodes"] = episodes
    if seed is not None:
        overrides["seed"] = seed
    if uncertainty is not None:
        overrides["uncertainty"] = uncertainty
    if sensor_noise is not None:
        overrides["sensor_noise"] = sensor_noise
    run_levels = [apply_overrides(lv, overrides) for lv in chosen]
    names = [c.name for c in controllers]
    if len(set(names)) != len(names):
        raise ValueError(f"controllers must have distinct names, got {names}")
    results = []
    for lv in run_levels:
        for c in controllers:
            if progress is not None:
                progress(f"{env_id.split('/')[-1]} {lv.name}: {c.name}")
            score = ctl.evaluate(env_id, c, cases=lv.cases(), num_envs=num_envs,
                                 threads=threads, **lv.env_kwargs())
            if on_score is not None:
                on_score(lv, c, score)
            results.append(LevelResult(lv, score))
    return SuiteResult(env_id, run_levels, results, names, overrides)


def apply_overrides(lv: Level, overrides: Mapping[str, Any]) -> Level:
    """``lv`` with the overrides of :func:`run`; a wrong override raises ``ValueError``
    naming it (rather than, say, a NaN u silently running the nominal parameters)."""
    changes: dict[str, Any] = {}
    unknown = sorted(set(overrides) - {"episodes", "seed", "uncertainty", "sensor_noise"})
    if unknown:
        raise ValueError(f"unknown override {unknown[0]!r}; expected episodes, seed, "
                         f"uncertainty or sensor_noise")
    for key in ("episodes", "seed"):
        if key in overrides:
            v = overrides[key]
            low = 1 if key == "episodes" else 0
            if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < low:
                raise ValueError(f"{key} must be an integer >= {low}, got {v!r}")
    if "episodes" in overrides:
        changes["episodes"] = int(overrides["episodes"])
    if "seed" in overrides:
        changes["seed"] = lv.seed + int(overrides["seed"])
    if "uncertainty" in overrides:
        u = overrides["uncertainty"]
        if isinstance(u, bool) or not isinstance(u, int | float) or not 0.0 <= u <= 1.0:
            raise ValueError(f"uncertainty must be a number in [0, 1], got {u!r}")
        changes["uncertainty"] = float(u)
    if "sensor_noise" in overrides:
        changes["sensor_noise"] = bool(overrides["sensor_noise"])
    return replace(lv, **changes) if changes else lv


def _pct(x: float) -> str:
    return f"{100 * x:.0f}"


def markdown(result: SuiteResult) -> str:
    """The scores as a Markdown table (controllers by levels: score with its 95 % interval,
    then the success rate), followed by the failures by cause."""
    lines = [f"### {result.env_id.split('/')[-1]}: {SUITE} v{SUITE_VERSION}"
             + (" (modified: " + ", ".join(f"{k} {v}" for k, v in result.overrides.items())
                + ")" if result.overrides else ""), ""]
    head = "| controller | " + " | ".join(lv.name for lv in result.levels) + " | mean |"
    lines += [head, "|---" * (len(result.levels) + 2) + "|"]
    for row in result.overall():
        name = row["controller"]
        cells = []
        for lv in result.levels:
            s = result.score_of(name, lv.name)
            lo, hi = s.score_interval
            cells.append(f"{_pct(s.score)} [{_pct(lo)}, {_pct(hi)}] ({_pct(s.success_rate)} %)")
        lines.append(f"| {name} | " + " | ".join(cells) + f" | {_pct(row['score'])} |")
    lines += ["", "Score ×100 with its 95 % interval, success rate in parentheses; "
              "levels:", ""]
    for lv in result.levels:
        lines.append(f"- `{lv.name}` ({lv.episodes} episodes, seed {lv.seed}): "
                     f"{lv.description}")
    lines += ["", "| controller | level | failures by cause | traversal time (s) | "
              "peak a_x (m/s²) | peak a_z - g (m/s²) | max roll (deg) | max pitch (deg) |",
              "|---|---|---|---|---|---|---|---|"]
    for r in result.results:
        s = r.score
        m = s.metrics
        fails = ", ".join(f"{k} {v}" for k, v in s.failures_by_cause.items()) or "none"

        def mean(key: str, metrics: Mapping[str, Any] = m) -> str:
            v = metrics.get(key)
            return "-" if v is None else f"{v['mean']:.2f}"

        lines.append(f"| {s.controller} | {r.level.name} | {fails} | {mean('traversal_time')} "
                     f"| {mean('peak_longitudinal_accel')} | {mean('peak_vertical_accel')} | "
                     f"{mean('max_roll')} | {mean('max_pitch')} |")
    return "\n".join(lines) + "\n"


def figure(result: SuiteResult, path: str | Path) -> Path:
    """Bars of each controller's score per level with their 95 % intervals (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    from rough_terrain_env.analysis._files import replace_atomically

    fig = Figure(figsize=(max(6.0, 1.4 * len(result.levels) + 2), 4.0), dpi=120)
    ax = fig.add_subplot()
    k = len(result.controllers)
    width = 0.8 / max(k, 1)
    x = np.arange(len(result.levels))
    for j, name in enumerate(result.controllers):
        scores = [result.score_of(name, lv.name) for lv in result.levels]
        y = np.array([s.score for s in scores])
        lo = y - np.array([s.score_interval[0] for s in scores])
        hi = np.array([s.score_interval[1] for s in scores]) - y
        ax.bar(x + (j - (k - 1) / 2) * width, y, width, yerr=[lo, hi], capsize=3, label=name)
    ax.set_xticks(x, [lv.name for lv in result.levels])
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("score (95 % interval)")
    ax.set_title(f"{result.env_id.split('/')[-1]}: {SUITE} v{SUITE_VERSION}")
    ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    return replace_atomically(path, lambda tmp: fig.savefig(tmp, format=Path(path).suffix[1:]))


def slug(text: str) -> str:
    """A file-name-safe form of a controller or level name."""
    return re.sub(r"[^A-Za-z0-9]+", "-", text).strip("-").lower() or "controller"


def record_videos(
    env_id: str,
    controller: ctl.Controller,
    lv: Level,
    score: ctl.Score,
    episodes: Iterable[int],
    folder: str | Path,
    *,
    num_envs: int = 32,
    threads: int | None = None,
    suffix: str | None = None,
) -> list[Path]:
    """Videos of the chosen episodes (indices into ``score``'s episodes) of a level's run
    (:meth:`Level.cases`): the run is made again with the same cases and sub-environments (so
    a policy sees the same batches), and the rows that play those episodes are rendered at the
    control rate. Needs a deterministic controller; a replay that ends otherwise raises
    ``RuntimeError``."""
    from rough_terrain_env.envs.rendering import Renderer, write_video

    chosen = sorted(set(int(e) for e in episodes))
    eps = score.episode_list
    for e in chosen:
        if not 0 <= e < len(eps):
            raise ValueError(f"episode {e}: the run has episodes 0 to {len(eps) - 1}")
    wanted = {eps[e].index: e for e in chosen}
    frames: dict[int, list[Any]] = {e: [] for e in chosen}
    trails: dict[int, list[tuple[float, float]]] = {e: [] for e in chosen}
    renderers: dict[int, Renderer] = {}

    def on_step(venv: Any, live: Any, case_of: Any) -> None:
        core = venv.unwrapped.core
        for row in map(int, np.flatnonzero(live)):
            e = wanted.get(int(case_of[row]))
            if e is None:
                continue
            state = core.render_state(row)
            if state is None:
                continue
            if e not in renderers:
                renderers[e] = Renderer(_heights_of(core, row))
            trails[e].append((state["position"][0], state["position"][1]))
            frames[e].append(renderers[e].frame(state, trails[e]))

    replay = ctl.run_episodes(env_id, controller, cases=lv.cases(), num_envs=num_envs,
                              threads=threads, on_step=on_step, **lv.env_kwargs())
    out_dir = Path(folder)
    out = []
    for e in chosen:
        if (replay[e].end_reason, replay[e].duration) != (eps[e].end_reason, eps[e].duration):
            raise RuntimeError(f"episode {e} of {controller.name} ended otherwise in the replay "
                               f"({replay[e].end_reason} after {replay[e].duration:.2f} s, "
                               f"not {eps[e].end_reason} after {eps[e].duration:.2f} s): "
                               f"is the controller deterministic?")
        name = f"{ctl._task_of(env_id)}_{slug(lv.name)}_{slug(controller.name)}_ep{e}"
        out.append(write_video(out_dir / name, frames[e], fps=round(1 / _control_dt(env_id)),
                               suffix=suffix))
    return out


def _heights_of(core: Any, row: int) -> Callable[[Any, Any], Any]:
    return lambda x, y: core.terrain_heights(row, x, y)


def _control_dt(env_id: str) -> float:
    from rough_terrain_env.envs import default_config

    cfg = default_config(ctl._task_of(env_id))
    return 1.0 / float(cfg["control_hz"])


def beats(a: ctl.Score, b: ctl.Score) -> bool:
    """Whether ``a`` beats ``b`` with non-overlapping 95 % score intervals."""
    return a.score_interval[0] > b.score_interval[1]


def headroom(result: SuiteResult) -> dict[str, float]:
    """Per level, the best score any controller reached (1 - it is the room left)."""
    return {lv.name: max(r.score.score for r in result.results if r.level.name == lv.name)
            for lv in result.levels}


__all__ = [
    "DEFAULT_EPISODES", "LEVELS", "Level", "LevelResult", "SUITE", "SUITE_VERSION",
    "SuiteResult", "apply_overrides", "beats", "figure", "has_unmodelled_effects",
    "headroom", "level", "levels", "markdown", "record_videos", "run", "slug",
]
