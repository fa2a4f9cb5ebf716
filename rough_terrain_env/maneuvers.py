"""The thesis's maneuvers: emergency braking, constant-speed turning, obstacle traversal.

Each function builds one simulation case (robot parameters, switchable effects, terrain and
maneuver settings), runs it in Rust with the GIL released, and returns the metrics with time
histories as NumPy arrays that own the simulator's buffers (no copies). :func:`run_batch`
runs many cases over all cores; the results are bit-identical to running them one by one.

Terrains are described, not built, so that worker threads build them deterministically:

>>> flat()
{'kind': 'flat'}
>>> fractal(2.3, seed=7)["fractal_dimension"]
2.3
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from rough_terrain_env import _core
from rough_terrain_env.params import Params

TerrainSpec = dict[str, Any]

#: The study terrain of sections 4.3-4.4 (defined, with its reasons, in ``params.rs``).
STUDY_TERRAIN_ITERATIONS: int = _core.STUDY_TERRAIN_ITERATIONS
STUDY_TERRAIN_SIZE: float = _core.STUDY_TERRAIN_SIZE
STUDY_TERRAIN_AMPLITUDE: float = _core.STUDY_TERRAIN_AMPLITUDE


def flat() -> TerrainSpec:
    """Flat ground at z = 0."""
    return {"kind": "flat"}


def fractal(
    fractal_dimension: float,
    seed: int,
    *,
    iterations: int = STUDY_TERRAIN_ITERATIONS,
    size: float = STUDY_TERRAIN_SIZE,
    amplitude: float = STUDY_TERRAIN_AMPLITUDE,
    origin: tuple[float, float] = (-1.0, -STUDY_TERRAIN_SIZE / 2),
) -> TerrainSpec:
    """Fractal midpoint-displacement terrain (thesis section 2.3.2) over a square.

    Args:
        fractal_dimension: D in (2, 3).
        seed: seed of the ChaCha stream.
        iterations: passes N; (2^N + 1)^2 points with spacing size / 2^N.
        size: side length, m.
        amplitude: full width of the first pass's uniform noise, m.
        origin: lower-left corner, m (the maneuvers start at the world origin).
    """
    return {
        "kind": "midpoint",
        "iterations": iterations,
        "fractal_dimension": fractal_dimension,
        "size": size,
        "amplitude": amplitude,
        "seed": seed,
        "origin": list(origin),
    }


def obstacle(kind: Literal["bump", "ramp", "ditch"], x: float = 0.0,
             sizes: Mapping[str, Any] | None = None) -> TerrainSpec:
    """Flat ground with one validation obstacle whose leading edge is at ``x``.

    ``sizes`` overrides the default obstacle dimensions (``{"ditch": {"width": ..., ...}}``);
    the defaults and where they come from are in the core's parameter file.
    """
    base = json.loads(_core.default_obstacle_params_json())
    for group, values in (sizes or {}).items():
        if group not in base:
            raise _core.UnknownParameterError(f"unknown obstacle `{group}`")
        base[group].update(values)
    return {"kind": "obstacle", "obstacle": kind, "x": x, "sizes": base}


def _params_tree(params: Params | None, overrides: Mapping[str, Any] | None) -> dict[str, Any]:
    p = params if params is not None else Params.defaults()
    if overrides:
        p = p.with_overrides(overrides)
    return p.to_dict()


def case(
    maneuver: Literal["braking", "turning", "traverse", "field_trial"],
    config: Mapping[str, Any] | None = None,
    *,
    params: Params | None = None,
    overrides: Mapping[str, Any] | None = None,
    terrain: TerrainSpec | None = None,
    effects: Mapping[str, bool] | None = None,
) -> str:
    """One simulation case as JSON text, the format :func:`run_batch` takes.

    ``config`` holds the maneuver's settings (see the core's ``BrakingConfig``,
    ``TurningConfig``, ``TraverseConfig`` and ``FieldTrialConfig``); unknown keys raise an
    error naming them.
    """
    body = {
        "params": _params_tree(params, overrides),
        "effects": dict(effects or {}),
        "terrain": terrain if terrain is not None else flat(),
        "maneuver": {"maneuver": maneuver, "config": dict(config or {})},
    }
    return json.dumps(body)


@dataclass(frozen=True)
class BrakingResult:
    """Outcome of an emergency stop."""

    stopping_distance: float
    stopping_time: float
    stopped: bool
    chassis_strike: bool
    history: dict[str, np.ndarray]


@dataclass(frozen=True)
class TurningResult:
    """Outcome of a constant-speed turn; ``path_error`` is eq. 4.1 against ``nominal``."""

    path_x: np.ndarray
    path_y: np.ndarray
    heading_change: float
    max_roll: float
    rollover: bool
    path_error: float
    history: dict[str, np.ndarray]


@dataclass(frozen=True)
class TraverseResult:
    """Outcome of an obstacle traverse; traces are aligned so first contact is at 0.5 s."""

    success: bool
    failure: str | None
    contact_speed: float
    contact_time: float
    accel_t: np.ndarray
    accel_x: np.ndarray
    accel_z: np.ndarray
    history: dict[str, np.ndarray]


@dataclass(frozen=True)
class FieldTrialResult:
    """A field trial as its logger recorded it (times in s after placement).

    ``t`` and ``ax``, ``ay``, ``az`` are the logged samples (m/s^2, sensor axes); ``gx``,
    ``gy``, ``gz`` the gyro's (rad/s; empty without the gyro); ``steer`` the steer command
    in force at each sample (rad; empty unless the drive steers). ``events`` holds the ideal
    times ``front_touch``, ``front_leave``, ``rear_touch``, ``rear_leave`` and ``landing``
    (None when they do not happen, and for free driving) and a braked trial's ``stop``;
    ``approach_speed`` is the mean forward speed over the last 0.5 s before contact.
    """

    t: np.ndarray
    ax: np.ndarray
    ay: np.ndarray
    az: np.ndarray
    gx: np.ndarray
    gy: np.ndarray
    gz: np.ndarray
    steer: np.ndarray
    events: dict[str, float | None]
    contact_speed: float | None
    approach_speed: float | None
    end_time: float
    rolled_over: bool
    chassis_strike: float | None
    history: dict[str, np.ndarray]


Result = BrakingResult | TurningResult | TraverseResult | FieldTrialResult


def _as_result(raw: dict[str, Any]) -> Result:
    kind = raw.pop("maneuver")
    if kind == "braking":
        return BrakingResult(**raw)
    if kind == "traverse":
        return TraverseResult(**raw)
    if kind == "field_trial":
        return FieldTrialResult(**raw)
    return TurningResult(path_error=float("nan"), **raw)


def run_batch(cases: Sequence[str], threads: int | None = None) -> list[Any]:
    """Runs cases (from :func:`case`) in parallel; returns, per case and in order, its result
    or the exception its run raised (one failure loses nothing else)."""
    out: list[Any] = []
    for raw in _core.run_batch_json(list(cases), threads):
        out.append(raw if isinstance(raw, BaseException) else _as_result(raw))
    return out


def braking(
    speed: float = 4.0,
    *,
    params: Params | None = None,
    overrides: Mapping[str, Any] | None = None,
    terrain: TerrainSpec | None = None,
    effects: Mapping[str, bool] | None = None,
    **config: Any,
) -> BrakingResult:
    """Emergency braking (section 4.2.1): rear wheels locked from ``speed`` (m/s).

    Extra keyword arguments go to ``BrakingConfig`` (``settle_time``, ``stop_speed``,
    ``max_time``, ``dt``, ``record_every``, ``start``, ``heading``, ``integrator``:
    ``"adams_bashforth2"``, the default, ``"midpoint"`` or ``"runge_kutta4"``;
    ``contact_update``: ``"per_step"``,
    the default, or ``"every_evaluation"``). The stop is the end of the forward motion.
    """
    text = case("braking", {"speed": speed, **config}, params=params, overrides=overrides,
                terrain=terrain, effects=effects)
    result = _as_result(_core.run_case_json(text))
    assert isinstance(result, BrakingResult)
    return result


def turning(
    speed: float = 4.0,
    *,
    params: Params | None = None,
    overrides: Mapping[str, Any] | None = None,
    terrain: TerrainSpec | None = None,
    effects: Mapping[str, bool] | None = None,
    nominal: TurningResult | None = None,
    **config: Any,
) -> TurningResult:
    """Constant-speed turn (section 4.2.2) with the eq. 4.1 path error.

    The path error is measured against ``nominal``; by default the same command with the
    default parameters on flat ground (the thesis's "nominal path"). Extra keyword arguments
    go to ``TurningConfig`` (``theta_max``, ``rise_time``, ``hold_time``, ``samples``,
    ``integrator``, ...).
    """
    cfg = {"speed": speed, **config}
    text = case("turning", cfg, params=params, overrides=overrides, terrain=terrain,
                effects=effects)
    raw = _core.run_case_json(text)
    raw.pop("maneuver")
    if nominal is None:
        nominal_raw = _core.run_case_json(case("turning", cfg))
        nx, ny = nominal_raw["path_x"], nominal_raw["path_y"]
    else:
        nx, ny = nominal.path_x, nominal.path_y
    error = _core.path_error(raw["path_x"], raw["path_y"], nx, ny)
    return TurningResult(path_error=error, **raw)


def traverse(
    obstacle_kind: Literal["bump", "ramp", "ditch"],
    speed: float,
    *,
    drive: Literal["speed_control", "constant_throttle"] = "speed_control",
    params: Params | None = None,
    overrides: Mapping[str, Any] | None = None,
    sizes: Mapping[str, Any] | None = None,
    effects: Mapping[str, bool] | None = None,
    seed: int = 0,
    **config: Any,
) -> TraverseResult:
    """Obstacle traversal (sections 3.2-3.5) from rest at approach ``speed`` (m/s).

    Extra keyword arguments go to ``TraverseConfig`` (sensor stages, windows, ``dt``,
    ``integrator``, ``contact_update``, ...).
    """
    cfg = {"speed": speed, "drive": drive, "seed": seed, "obstacle_x": 0.0, **config}
    text = case("traverse", cfg, params=params, overrides=overrides,
                terrain=obstacle(obstacle_kind, float(cfg["obstacle_x"]), sizes),
                effects=effects)
    result = _as_result(_core.run_case_json(text))
    assert isinstance(result, TraverseResult)
    return result


def field_trial(
    obstacle_kind: Literal["bump", "ramp", "ditch"] | None,
    speed: float = 2.9,
    *,
    params: Params | None = None,
    overrides: Mapping[str, Any] | None = None,
    sizes: Mapping[str, Any] | None = None,
    effects: Mapping[str, bool] | None = None,
    logger: Mapping[str, Any] | None = None,
    drive: Mapping[str, Any] | None = None,
    **config: Any,
) -> FieldTrialResult:
    """A field trial: placed at ``speed`` (m/s) ``lead_time`` (0.6 s) before the obstacle's
    first touch, run to ``after_contact`` (1.5 s) after it, and logged; ``obstacle_kind``
    None drives freely on flat ground for ``duration`` s.

    ``logger`` goes to ``LoggerConfig`` (``start``, ``sample_rate_hz``, ``filter``, ``noise``,
    ``saturation``, ``quantisation``, ``seed``, ``gyro``, ``gyro_noise_rms``); ``drive`` is
    ``{"kind": "speed_hold"}`` (the default: eq. 3.2, or the constant throttle of
    ``unmodelled.constant_throttle``), ``{"kind": "replay", "throttle" | "target_speed":
    {"t": [...], "value": [...]}, "steer": {...}}`` (zero-order hold), ``{"kind": "brake",
    "at": s}`` (the rear wheels locked from ``at``: section 4.2.1) or ``{"kind": "turn", "at":
    s}`` (the turning maneuver's steer step from ``at``; ``theta_max``, ``rise_time``,
    ``hold_time`` override it). Unmodelled effects are
    parameters: ``overrides={"unmodelled.drive_latency.delay": 0.02}``. Extra keyword
    arguments go to ``FieldTrialConfig`` (``dt``, ``integrator``, ``record_every``, ...).
    """
    cfg: dict[str, Any] = {"speed": speed, **config}
    if logger is not None:
        cfg["logger"] = dict(logger)
    if drive is not None:
        cfg["drive"] = dict(drive)
    terrain = flat() if obstacle_kind is None else obstacle(obstacle_kind, 0.0, sizes)
    text = case("field_trial", cfg, params=params, overrides=overrides, terrain=terrain,
                effects=effects)
    result = _as_result(_core.run_case_json(text))
    assert isinstance(result, FieldTrialResult)
    return result
