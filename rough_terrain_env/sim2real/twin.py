"""The field twin: field data written from the nominal model plus chosen unmodelled effects,
with the nuisances real logs have, for checking the diagnosis on data whose cause it is not told.

An experiment is a list of planned trials (:class:`PlannedTrial`). The default, ``thesis``,
is the thesis's validation experiment: the bump and ramp traversals of sections 3.5.2-3.5.3,
ten trials at each of the three speed sets of Tables 3.3 and 3.4. ``braking`` and ``turning``
are the maneuvers of section 4.2 on flat ground (ten trials at each of :data:`FLAT_SETS`): a
braked trial has no command log (its maneuver says the rear wheels lock), a turn logs its
speed and steering commands. For each trial the twin draws, from one seeded stream and in a
fixed order:

- the robot's own small departures from the nominal parameters (the ten physical factors of
  Table 4.1 normal about nominal with u = 3 sigma / mean = :attr:`Nuisances.param_uncertainty`,
  the same for every trial of a dataset: one robot);
- the trial's true approach speed: the table's speed plus a uniform jitter of
  +-:attr:`Nuisances.speed_jitter` (the tables give speeds to 0.1 m/s);
- the logged speed: the true speed plus normal measurement error of
  :attr:`Nuisances.speed_error` (the manifest says how it was measured);
- when the logger starts before the front wheels' contact, the brake application or the steer
  step (uniform in :attr:`Nuisances.logger_lead`): the log is not synchronised with the run;
- the seed of the sensor's noise (Table A.6's 10 mg, the 12-bit converter of Table A.7 and the
  +-4 g range act on every sample, in the core's chain).

Faults outside every model (a sensor scale error, a vibration, a logger clock that runs fast)
are applied to the logged samples after the simulation. Nothing in the dataset says how it was
made; the truth (effects, faults, parameters, per-trial draws) goes to a separate file.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from rough_terrain_env import _core, maneuvers
from rough_terrain_env.analysis.obstacle_runs import BUMP_TRIALS, RAMP_TRIALS
from rough_terrain_env.field import (
    FORMAT_ID,
    AccelerationValue,
    ChannelSpec,
    CommandLog,
    CommandSpec,
    Dataset,
    FilterSpec,
    Orientation,
    RosSpec,
    SensorSpec,
    Series,
    TopicSpec,
    Trial,
    TrialSpec,
    write_dataset,
)
from rough_terrain_env.params import Params
from rough_terrain_env.sim2real.model import FIELD_DT, LEAD_TIME

#: Run length after the front wheels' contact, s.
AFTER_CONTACT = 1.6


@dataclass(frozen=True)
class Nuisances:
    """What varies from trial to trial, or from the nominal robot, in a real experiment.
    Each value is an **ASSUMPTION** argued in its field's comment."""

    #: Half-width of the uniform jitter on a table speed, m/s: Tables 3.3-3.4 round to 0.1.
    speed_jitter: float = 0.05
    #: Standard deviation of the logged approach speed's error, m/s: timing gates over the
    #: last metre before the obstacle resolve a few milliseconds at ~3 m/s.
    speed_error: float = 0.03
    #: Range of the logger's start before the front wheels' contact, s: an operator starting
    #: the logger by hand as the robot nears the obstacle.
    logger_lead: tuple[float, float] = (0.45, 0.95)
    #: Length of each traverse's log, s.
    record_length: float = 2.2
    #: Logging after a stop or the end of a turn's steer command, s: the operator stops the
    #: logger once the maneuver is over.
    maneuver_tail: float = 0.5
    #: u = 3 sigma / mean of the robot's own departure from its nominal parameters (eq. 4.11):
    #: the owner's measurements of Appendix A are good to a few percent.
    param_uncertainty: float = 0.05

    def check(self) -> None:
        """Raises ValueError naming a value outside its domain."""
        for name in ("speed_jitter", "speed_error", "param_uncertainty", "maneuver_tail"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"nuisances.{name} must be finite and >= 0, got {v}")
        lo, hi = self.logger_lead
        if not (0.0 < lo <= hi < LEAD_TIME):
            raise ValueError(f"nuisances.logger_lead must satisfy 0 < lo <= hi < {LEAD_TIME}, "
                             f"got {self.logger_lead}")
        if not self.record_length > hi:
            raise ValueError("nuisances.record_length must exceed the largest logger lead, got "
                             f"{self.record_length}")


@dataclass(frozen=True)
class PlannedTrial:
    """One trial of an experiment: what is driven, over what, how fast, and its set."""

    maneuver: Literal["traverse", "braking", "turning"]
    obstacle: Literal["bump", "ramp", "none"]
    speed: float
    group: str


#: The speed sets of the flat-ground experiments, m/s. **ASSUMPTION**: the thesis brakes and
#: turns at 4 m/s only (section 4.3.3); two slower sets give the speed dependence a
#: diagnosis needs, as Tables 3.3-3.4's three sets do for the traversals.
FLAT_SETS = {"slow": 2.0, "medium": 3.0, "fast": 4.0}
#: Trials per set of the flat-ground experiments (Tables 3.3-3.4's ten).
FLAT_TRIALS = 10
#: Longest run after the brake application or the steer step's start, s: a stop from the
#: fastest set takes 1.7 s on the nominal robot (``maneuvers.braking(4.0)``), a turn 1.6 s.
FLAT_RUN = 4.0


def thesis_experiment() -> list[PlannedTrial]:
    """Sections 3.5.2-3.5.3: ten bump and ten ramp traversals at each speed set of Tables
    3.3 and 3.4."""
    out: list[PlannedTrial] = []
    for obstacle, table in (("bump", BUMP_TRIALS), ("ramp", RAMP_TRIALS)):
        for group, speeds in table.items():
            out += [PlannedTrial("traverse", obstacle, s, f"{obstacle}-{group}")  # type: ignore[arg-type]
                    for s in speeds]
    return out


def bump_experiment() -> list[PlannedTrial]:
    """The thesis's bump traversals alone (section 3.5.2, Table 3.3)."""
    return [p for p in thesis_experiment() if p.obstacle == "bump"]


def small_experiment() -> list[PlannedTrial]:
    """Four bump traversals at each speed set of Table 3.3 (the first four of each): enough
    repeats for a repeatability profile, for quick checks (the blind check's test in CI)."""
    out: list[PlannedTrial] = []
    for group, speeds in BUMP_TRIALS.items():
        out += [PlannedTrial("traverse", "bump", s, f"bump-{group}") for s in speeds[:4]]
    return out


def flat_experiment(maneuver: Literal["braking", "turning"]) -> list[PlannedTrial]:
    """Section 4.2's emergency stop or turn on flat ground, :data:`FLAT_TRIALS` at each of
    :data:`FLAT_SETS`."""
    return [PlannedTrial(maneuver, "none", v, f"{maneuver}-{group}")
            for group, v in FLAT_SETS.items() for _ in range(FLAT_TRIALS)]


#: Named experiments: ``--experiment NAME``.
EXPERIMENTS = {"thesis": thesis_experiment, "bump": bump_experiment,
               "small": small_experiment, "braking": lambda: flat_experiment("braking"),
               "turning": lambda: flat_experiment("turning")}
#: What a planned trial may drive over, by maneuver.
PLANNED_OBSTACLES = {"traverse": ("bump", "ramp"), "braking": ("none",), "turning": ("none",)}


def load_experiment(name_or_file: str) -> list[PlannedTrial]:
    """A named experiment (:data:`EXPERIMENTS`) or a JSON file holding
    ``{"trials": [{"maneuver": ..., "obstacle": ..., "speed": ..., "group": ...}]}`` (see
    :data:`PLANNED_OBSTACLES`)."""
    if name_or_file in EXPERIMENTS:
        return EXPERIMENTS[name_or_file]()
    path = Path(name_or_file)
    if not path.is_file():
        raise ValueError(f"--experiment: `{name_or_file}` is neither a named experiment "
                         f"({', '.join(EXPERIMENTS)}) nor a file")
    try:
        doc = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"--experiment: cannot read `{path}`: {exc}") from exc
    trials = doc.get("trials") if isinstance(doc, dict) else None
    if not isinstance(trials, list) or not trials:
        raise ValueError(f"--experiment: `{path}` must hold a non-empty list `trials`")
    out = []
    for i, t in enumerate(trials):
        where = f"{path}: trials[{i}]"
        if not isinstance(t, dict) or set(t) != {"maneuver", "obstacle", "speed", "group"}:
            raise ValueError(f"{where}: needs exactly maneuver, obstacle, speed, group")
        allowed = PLANNED_OBSTACLES.get(t["maneuver"])
        if allowed is None or t["obstacle"] not in allowed:
            raise ValueError(f"{where}: planned trials are traverses over a bump or a ramp, or "
                             f"braking or turning over none; got {t['maneuver']!r} over "
                             f"{t['obstacle']!r}")
        speed = t["speed"]
        if not isinstance(speed, (int, float)) or not 0.5 <= speed <= 8.0:
            raise ValueError(f"{where}.speed must be a number in [0.5, 8] m/s, got {speed!r}")
        if not isinstance(t["group"], str) or not t["group"]:
            raise ValueError(f"{where}.group must be a non-empty string")
        out.append(PlannedTrial(t["maneuver"], t["obstacle"], float(speed), t["group"]))
    return out


# --- effects and faults --------------------------------------------------------------------

def effect_registry() -> list[dict[str, Any]]:
    """The core's library of unmodelled effects (name, kind, description, params with unit,
    default, min, max)."""
    registry: dict[str, Any] = _core.unmodelled_effects()
    return list(registry["effects"])


@dataclass(frozen=True)
class EffectChoice:
    """An effect with its parameter values (the registry's defaults where not given)."""

    name: str
    params: dict[str, float]

    def overrides(self) -> dict[str, float]:
        """The dotted robot-parameter overrides that switch the effect on."""
        return {f"unmodelled.{self.name}.{k}": v for k, v in self.params.items()}


def parse_effect(text: str, registry: Sequence[Mapping[str, Any]] | None = None) -> EffectChoice:
    """``NAME`` or ``NAME:PARAM=VALUE,...``, checked against the registry (names, bounds)."""
    reg = {e["name"]: e for e in (registry if registry is not None else effect_registry())}
    name, _, rest = text.partition(":")
    if name not in reg:
        raise ValueError(f"--effect: unknown effect {name!r}; expected one of "
                         f"{', '.join(sorted(reg))}")
    spec = {p["name"]: p for p in reg[name]["params"]}
    values = {k: float(p["default"]) for k, p in spec.items()}
    for item in filter(None, rest.split(",")):
        key, eq, raw = item.partition("=")
        if not eq or key not in spec:
            raise ValueError(f"--effect {name}: expected PARAM=VALUE with PARAM one of "
                             f"{', '.join(spec)}, got {item!r}")
        try:
            v = float(raw)
        except ValueError as exc:
            raise ValueError(f"--effect {name}: {key} must be a number, got {raw!r}") from exc
        lo, hi = float(spec[key]["min"]), float(spec[key]["max"])
        if not (math.isfinite(v) and lo <= v <= hi):
            raise ValueError(f"--effect {name}: {key} = {v} outside [{lo}, {hi}] "
                             f"({spec[key]['unit']})")
        values[key] = v
    return EffectChoice(name, values)


#: Faults outside every model of the library, with their parameters' defaults.
FAULTS: dict[str, dict[str, Any]] = {
    # A channel's gain off by a factor (a miscalibrated axis).
    "scale": {"channel": "az", "factor": 1.08},
    # A steady vibration on every axis (a motor or gear whine the chassis transmits), m/s².
    "vibration": {"frequency": 47.0, "amplitude": 0.6},
    # The logger's clock runs fast by a fraction (its time stamps stretch).
    "clock": {"rate_error": 0.02},
}


@dataclass(frozen=True)
class FaultChoice:
    """A fault and its parameters."""

    name: str
    params: dict[str, Any]


def parse_fault(text: str) -> FaultChoice:
    """``NAME`` or ``NAME:KEY=VALUE,...`` for one of :data:`FAULTS`."""
    name, _, rest = text.partition(":")
    if name not in FAULTS:
        raise ValueError(f"--fault: unknown fault {name!r}; expected one of {', '.join(FAULTS)}")
    values = dict(FAULTS[name])
    for item in filter(None, rest.split(",")):
        key, eq, raw = item.partition("=")
        if not eq or key not in values:
            raise ValueError(f"--fault {name}: expected KEY=VALUE with KEY one of "
                             f"{', '.join(values)}, got {item!r}")
        if key == "channel":
            if raw not in ("ax", "ay", "az"):
                raise ValueError(f"--fault {name}: channel must be ax, ay or az, got {raw!r}")
            values[key] = raw
        else:
            try:
                values[key] = float(raw)
            except ValueError as exc:
                raise ValueError(f"--fault {name}: {key} must be a number, got {raw!r}") from exc
    return FaultChoice(name, values)


def apply_faults(t: np.ndarray, accel: np.ndarray, faults: Sequence[FaultChoice]
                 ) -> tuple[np.ndarray, np.ndarray]:
    """The logged time stamps and samples (n x 3) with the faults applied, in order."""
    t = t.copy()
    a = accel.copy()
    for f in faults:
        if f.name == "scale":
            a[:, "xyz".index(f.params["channel"][1])] *= f.params["factor"]
        elif f.name == "vibration":
            a += f.params["amplitude"] * np.sin(2 * np.pi * f.params["frequency"] * t)[:, None]
        elif f.name == "clock":
            t = t * (1.0 + f.params["rate_error"])
    return t, a


# --- the twin --------------------------------------------------------------------------------

#: Table 4.1's factors that describe the robot (the terrain roughness does not: the validation
#: runs are on flat ground).
ROBOT_FACTORS = tuple(f["name"] for f in _core.thesis_factors()
                      if f["name"] != "terrain_roughness")


@dataclass(frozen=True)
class TrialTruth:
    """What the twin drew for one trial."""

    file: str
    group: str
    maneuver: str
    obstacle: str
    true_speed: float
    logged_speed: float
    logger_lead: float
    noise_seed: int


@dataclass(frozen=True)
class Truth:
    """How a dataset was made (never written inside it)."""

    seed: int
    experiment: str
    effects: list[EffectChoice]
    faults: list[FaultChoice]
    factors: dict[str, float]
    nuisances: Nuisances
    trials: list[TrialTruth] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {"seed": self.seed, "experiment": self.experiment,
                "effects": [asdict(e) for e in self.effects],
                "faults": [asdict(f) for f in self.faults],
                "factors": self.factors, "nuisances": asdict(self.nuisances),
                "trials": [asdict(t) for t in self.trials]}


def _robot(rng: np.random.Generator, u: float) -> tuple[dict[str, float], Params]:
    """The robot's own factor values (normal about nominal, sigma = u mean / 3, redrawn until
    physical) and its parameter set."""
    table = _core.thesis_factors()
    nominal = Params.defaults()
    values = []
    drawn: dict[str, float] = {}
    for f in table:
        if f["kind"] == "scale":
            mean = 1.0
        elif f["kind"] == "roughness":
            mean = float(_core.NOMINAL_ROUGHNESS)
        else:
            mean = float(nominal[f["paths"][0]])
        v = mean
        if f["name"] in ROBOT_FACTORS and u > 0.0:
            while True:
                v = mean * (1.0 + u / 3.0 * float(rng.standard_normal()))
                if v > 0.0:
                    break
            drawn[f["name"]] = v
        values.append(v)
    params_json, _ = _core.apply_factors(nominal.to_json(), float(_core.NOMINAL_ROUGHNESS),
                                         values)
    return drawn, Params(params_json)


def sensor_spec(params: Params) -> SensorSpec:
    """The thesis's accelerometer and logger as a manifest declares them (Tables A.6-A.7)."""
    return SensorSpec(
        position=tuple(float(v) for v in params["accelerometer.mount"]),  # type: ignore[arg-type]
        orientation=Orientation(rpy=(0.0, 0.0, 0.0), unit="rad"),
        range=AccelerationValue(float(params["accelerometer.range_g"]), "g"),
        sample_rate_hz=float(params["accelerometer.sample_rate_hz"]),
        filter=FilterSpec(kind="butterworth", cutoff_hz=float(params["accelerometer.bandwidth_hz"]),
                          order=2),
    )


CHANNELS = (ChannelSpec("t", "s", "none"), ChannelSpec("ax", "m/s^2", "sensor"),
            ChannelSpec("ay", "m/s^2", "sensor"), ChannelSpec("az", "m/s^2", "sensor"))
#: The command channels of a turn's log.
COMMAND_CHANNELS = (ChannelSpec("speed_cmd", "m/s", "none"), ChannelSpec("steering", "rad", "none"))
#: The command topic of the twin's rosbag2 turns (ackermann_msgs AckermannDriveStamped).
DRIVE_TOPIC = "/drive"


#: The IMU topic of the twin's rosbag2 trials.
IMU_TOPIC = "/imu/data"


def _log_samples(maneuver: str, res: maneuvers.FieldTrialResult, nz: Nuisances,
                 rate: float) -> int:
    """How many of a trial's samples the logger kept: a traverse's record length; a stop's
    or a turn's samples up to :attr:`Nuisances.maneuver_tail` after its end (the stop, or
    the steer command's return to zero; the whole run if the robot never stops)."""
    t = np.asarray(res.t)
    if maneuver == "traverse":
        return min(t.size, int(nz.record_length * rate))
    if maneuver == "braking":
        end = res.events["stop"]
    else:
        steering = np.flatnonzero(np.asarray(res.steer) != 0.0)
        end = float(t[steering[-1]]) if steering.size else None
    if end is None:
        return t.size
    return int(np.searchsorted(t, end + nz.maneuver_tail, side="right"))


def make(out: str | Path, *, seed: int, experiment: str = "thesis",
         effects: Sequence[EffectChoice] = (), faults: Sequence[FaultChoice] = (),
         nuisances: Nuisances | None = None, storage: Literal["csv", "rosbag2"] = "csv",
         threads: int | None = None) -> Truth:
    """Writes a field dataset into the new folder ``out`` and returns its truth."""
    nz = nuisances or Nuisances()
    nz.check()
    plan = load_experiment(experiment)
    rng = np.random.default_rng([seed, 0x7115])
    drawn, robot = _robot(rng, nz.param_uncertainty)
    overrides: dict[str, float] = {}
    for e in effects:
        overrides.update(e.overrides())
    true_params = robot.with_overrides(overrides) if overrides else robot
    truths: list[TrialTruth] = []
    cases: list[str] = []
    specs: list[TrialSpec] = []
    for k, p in enumerate(plan):
        true_speed = p.speed + float(rng.uniform(-nz.speed_jitter, nz.speed_jitter))
        logged = true_speed + nz.speed_error * float(rng.standard_normal())
        lead = float(rng.uniform(*nz.logger_lead))
        noise_seed = int(rng.integers(0, 2**63))
        file = f"trial_{k + 1:03d}.csv" if storage == "csv" else f"trial_{k + 1:03d}"
        truths.append(TrialTruth(file, p.group, p.maneuver, p.obstacle, true_speed, logged, lead,
                                 noise_seed))
        cfg: dict[str, Any] = {"speed": true_speed, "dt": FIELD_DT,
                               "logger": {"start": LEAD_TIME - lead, "seed": noise_seed}}
        if p.maneuver == "traverse":
            cfg.update(lead_time=LEAD_TIME, after_contact=AFTER_CONTACT)
            terrain = maneuvers.obstacle(p.obstacle, 0.0)  # type: ignore[arg-type]
        else:
            # The maneuver starts LEAD_TIME after placement, as a traverse's contact does.
            kind = "brake" if p.maneuver == "braking" else "turn"
            cfg.update(duration=LEAD_TIME + FLAT_RUN, drive={"kind": kind, "at": LEAD_TIME})
            terrain = maneuvers.flat()
        cases.append(maneuvers.case("field_trial", cfg, params=true_params, terrain=terrain))
        specs.append(TrialSpec(
            file=file, maneuver=p.maneuver, obstacle=p.obstacle,
            approach_speed=round(logged, 3), speed_source="timing_gates", group=p.group,
            command=CommandSpec(drive="speed") if p.maneuver == "turning" else None))
    results = maneuvers.run_batch(cases, threads)
    rate = float(robot["accelerometer.sample_rate_hz"])
    trials = []
    for spec, truth, res in zip(specs, truths, results, strict=True):
        if isinstance(res, BaseException):
            raise RuntimeError(f"the twin's trial {spec.file} failed: {res}") from res
        n = _log_samples(spec.maneuver, res, nz, rate)
        # The logger's own clock: sample k at k / rate from its start.
        t = np.arange(n) / rate
        accel = np.column_stack([res.ax, res.ay, res.az])[:n]
        t, accel = apply_faults(t, accel, faults)
        command = None
        if spec.command is not None:
            # The commands are logged on the logger's clock with the samples.
            speed_cmd = np.full(n, round(truth.true_speed, 2))
            command = CommandLog("speed", Series.of(t, speed_cmd, "speed_cmd"),
                                 Series.of(t, res.steer[:n], "steering"))
        trials.append(Trial.from_arrays(spec, t, accel, command=command))
    commands = any(s.command is not None for s in specs)
    ros = None
    if storage == "rosbag2":
        topics = ({c.name: TopicSpec(DRIVE_TOPIC) for c in COMMAND_CHANNELS} if commands
                  else {})
        ros = RosSpec(imu=IMU_TOPIC, stamps="header", topics=topics)
    dataset = Dataset(format=FORMAT_ID, robot={}, sensor=sensor_spec(Params.defaults()),
                      channels=CHANNELS + (COMMAND_CHANNELS if commands else ()),
                      trials=tuple(specs), ros=ros)
    write_dataset(out, dataset, trials,
                  bag_storage="sqlite3")  # the CSV/rosbag2 choice is the trial file names
    return Truth(seed, experiment, list(effects), list(faults), drawn, nz, truths)
