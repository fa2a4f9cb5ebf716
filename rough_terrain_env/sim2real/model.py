"""The diagnosis's forward model: a logged trial simulated under a parameter point.

A parameter point is the ten physical factors of Table 4.1 (their values: scales of nominal 1
or parameters in SI units, as :func:`rough_terrain_env.envs.thesis_factors` defines them) plus
any unmodelled effects' parameters (dotted names ``unmodelled.<effect>.<param>``), applied to
the robot the manifest describes. A trial is simulated by the core's field-trial maneuver: the
robot placed at the trial's logged approach speed :data:`LEAD_TIME` before the obstacle, held at
that speed by its drive law, the accelerometer chain evaluated without noise, saturation or
quantisation at :data:`SIM_RATE` (these act on the logged samples, and the diagnosis applies
the declared range itself after evaluating the trace at the trial's own instants).

Every batch of (trial, point) runs goes through one :func:`rough_terrain_env.maneuvers.run_batch`
call (all cores, bit-identical to one by one), and every call is counted.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from rough_terrain_env import _core, maneuvers
from rough_terrain_env.params import Params

FloatArray = NDArray[np.float64]

#: Time the simulated robot runs at the approach speed before the front wheels touch, s: the
#: placement's transient (the speed controller settling) leaves 0.1-0.2 m/s² in the traces
#: after the contact with 0.6 s, under 1e-3 m/s² with 1.2 s (against 2 s).
LEAD_TIME = 1.2

#: Integrator step of the field trials, s, for the twin and the diagnosis alike: the bump's
#: filtered peak is within 1.2 % of the converged value at 0.5 ms (against 0.25 ms,
#: `maneuvers::traverse::TRAVERSE_DT`) at half the cost, and the diagnosis runs thousands.
FIELD_DT = 5.0e-4

#: Rate at which the simulated chain is sampled, Hz: every integrator step, so evaluating it
#: at a trial's own instants interpolates exactly as the logger does.
SIM_RATE = 1.0 / FIELD_DT

#: The factors of Table 4.1 that describe the robot (the validation runs are on flat ground, so
#: the terrain's roughness is not one of them).
ROBOT_FACTORS: tuple[str, ...] = tuple(
    f["name"] for f in _core.thesis_factors() if f["kind"] != "roughness")


@dataclass(frozen=True)
class Factor:
    """A Table 4.1 factor as the fit sees it: its nominal value (1 for a scale) and prior."""

    name: str
    symbol: str
    nominal: float
    kind: str


def robot_factors(params: Params) -> list[Factor]:
    """The robot factors with their nominal values for ``params``."""
    out = []
    for f in _core.thesis_factors():
        if f["name"] not in ROBOT_FACTORS:
            continue
        nominal = 1.0 if f["kind"] == "scale" else float(params[f["paths"][0]])
        out.append(Factor(f["name"], f["symbol"], nominal, f["kind"]))
    return out


@dataclass(frozen=True)
class Point:
    """A parameter point: factor values by name (missing: nominal) and effect overrides."""

    factors: Mapping[str, float] = field(default_factory=dict)
    effects: Mapping[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class TrialRun:
    """What one simulated trial gives: the chain's three axes at :data:`SIM_RATE` (time s
    after placement) and the ideal events (s after placement; None where one did not happen)."""

    t: FloatArray
    accel: FloatArray  # (n, 3)
    events: dict[str, float | None]


class ForwardModel:
    """Simulates trials at parameter points (see the module docs)."""

    def __init__(self, base: Params, *, threads: int | None = None) -> None:
        self.base = base
        self.threads = threads
        self.factors = robot_factors(base)
        self._table = {f["name"]: f for f in _core.thesis_factors()}
        self._base_json = base.to_json()
        self.runs = 0
        self.batches = 0

    def params(self, point: Point) -> Params:
        """The robot of ``point``."""
        unknown = set(point.factors) - set(ROBOT_FACTORS)
        if unknown:
            raise ValueError(f"unknown factors {sorted(unknown)}; expected {ROBOT_FACTORS}")
        values = []
        for f in _core.thesis_factors():
            if f["name"] in point.factors:
                values.append(float(point.factors[f["name"]]))
            elif f["kind"] == "scale":
                values.append(1.0)
            elif f["kind"] == "roughness":
                values.append(float(_core.NOMINAL_ROUGHNESS))
            else:
                values.append(float(self.base[f["paths"][0]]))
        text, _ = _core.apply_factors(self._base_json, float(_core.NOMINAL_ROUGHNESS), values)
        p = Params(text)
        return p.with_overrides(dict(point.effects)) if point.effects else p

    def simulate(self, requests: Sequence[tuple[str, float, Point]],
                 *, after_contact: float) -> list[TrialRun | Exception]:
        """One run per ``(obstacle, approach speed, point)``, in order; a failed run gives its
        exception in its place."""
        cases = []
        for obstacle, speed, point in requests:
            cfg = {"speed": float(speed), "lead_time": LEAD_TIME, "dt": FIELD_DT,
                   "after_contact": float(after_contact),
                   "logger": {"start": 0.0, "sample_rate_hz": SIM_RATE, "noise": False,
                              "saturation": False, "quantisation": False}}
            cases.append(maneuvers.case("field_trial", cfg,  # type: ignore[arg-type]
                                        params=self.params(point),
                                        terrain=maneuvers.obstacle(obstacle, 0.0)))  # type: ignore[arg-type]
        self.runs += len(cases)
        self.batches += 1
        out: list[TrialRun | Exception] = []
        for res in maneuvers.run_batch(cases, self.threads):
            if isinstance(res, BaseException):
                out.append(res if isinstance(res, Exception) else RuntimeError(str(res)))
                continue
            accel = np.column_stack([res.ax, res.ay, res.az]).astype(np.float64)
            out.append(TrialRun(np.asarray(res.t, dtype=np.float64), accel, dict(res.events)))
        return out
