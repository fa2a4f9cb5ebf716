"""Controllers on the environments: scripted baselines and trained policies, run for a number
of episodes with fixed seeds and scored by how their episodes end and what the robot went
through on the way.

A controller maps a batch of observations (one row per sub-environment, in the order of
``env.observation_names``) to a batch of actions in [-1, 1]² (drive/brake, steering). The
baselines are the controls of the thesis's experiments: constant throttle, the saturated
proportional speed controller of eq. 3.2 (here on the normalised drive command) at a set speed
or at the speed of the hand-over, braking at the stopping distance for the emergency stop, and
the open-loop nominal turn for the hard turn; :func:`baseline` gives each task's.
:func:`load_policy` turns a saved stable-baselines3 model (with its observation statistics)
into a controller.

:func:`evaluate` runs one controller through the native vector environment (all cores, one
Rust call per step) for a number of episodes with fixed seeds, so two controllers see the same
terrains, parameter samples and start states, and scores them (:class:`Score`): the success
rate with its Wilson interval, the task's score (:func:`episode_score`) with its interval, and
the episodes' metrics (:data:`METRICS`). ::

    from rough_terrain_env.analysis import controllers
    from rough_terrain_env.envs import normal_randomization

    score = controllers.evaluate("RoughTerrain/Bump-v0", controllers.SpeedHold(2.9),
                                 episodes=200, randomization=normal_randomization(0.1))
    score.success_rate, score.success_interval, score.score, score.metrics

``rough-terrain benchmark`` runs the benchmark suite (:mod:`.benchmark`) from the command line.
"""

from __future__ import annotations

import collections
import json
import math
import pickle
import time
import zipfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Protocol

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from rough_terrain_env import _core

#: Standard gravity, m/s² (the accelerometer reads +g on body z at rest).
_G = 9.80665
#: The file inside a policy's zip that holds its observation statistics (see
#: :func:`embed_normalization`).
NORMALIZATION_ENTRY = "rough_terrain_env.json"
_Z95 = 1.959963984540054


def end_reason_table() -> dict[str, dict[str, Any]]:
    """The core's end reasons by name (``info["end_reason"]``), each with its ``code`` and
    whether it counts as a ``success``, a ``failure`` or a ``truncation``
    (``_core.end_reasons()``: the classification lives in the core, once)."""
    return {str(r["name"]): r for r in _core.end_reasons()}


class Controller(Protocol):
    """Anything that maps a batch of observations to a batch of actions."""

    name: str

    def bind(self, names: Sequence[str]) -> None:
        """Called once with the environment's observation names before the first action."""

    def __call__(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        """Actions, shape (N, 2), for observations of shape (N, obs_dim)."""


def _columns(names: Sequence[str], wanted: Sequence[str]) -> list[int]:
    missing = [w for w in wanted if w not in names]
    if missing:
        raise ValueError(f"the observation has no {', '.join(missing)} entry")
    return [list(names).index(w) for w in wanted]


class _ApproachSpeed:
    """The speed at each row's hand-over: ``vel_x`` of the first observation of an episode
    (``time_fraction`` 0), kept until the row's next episode starts."""

    def __init__(self) -> None:
        self.cols: list[int] = []
        self.value: NDArray[np.float64] | None = None

    def bind(self, names: Sequence[str]) -> None:
        self.cols = _columns(names, ["vel_x", "time_fraction"])
        self.value = None

    def __call__(self, obs: NDArray[np.float32]) -> NDArray[np.float64]:
        vx, frac = obs[:, self.cols[0]].astype(np.float64), obs[:, self.cols[1]]
        if self.value is None or self.value.shape != vx.shape:
            self.value = vx.copy()
        start = frac <= 0.0
        self.value[start] = vx[start]
        return self.value


@dataclass
class ConstantThrottle:
    """A fixed drive command ``throttle`` in [-1, 1], wheels straight (the constant-throttle
    trials of section 3.5)."""

    throttle: float
    name: str = ""

    def __post_init__(self) -> None:
        if not -1.0 <= self.throttle <= 1.0:
            raise ValueError(f"throttle must lie in [-1, 1], got {self.throttle}")
        self.name = self.name or f"throttle {self.throttle:g}"

    def bind(self, names: Sequence[str]) -> None:
        pass

    def __call__(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        out = np.zeros((obs.shape[0], 2), dtype=np.float32)
        out[:, 0] = self.throttle
        return out


@dataclass
class SpeedHold:
    """The saturated proportional speed controller of eq. 3.2 on the drive command:
    clip(gain · (speed - v_x), -1, 1), wheels straight. ``speed`` in m/s (None: the speed at
    the hand-over, the thesis's validation runs), ``gain`` per m/s."""

    speed: float | None
    gain: float = 1.0
    name: str = ""
    _vx: int = field(default=-1, init=False, repr=False)
    _approach: _ApproachSpeed = field(default_factory=_ApproachSpeed, init=False, repr=False)

    def __post_init__(self) -> None:
        if self.speed is not None and not (math.isfinite(self.speed) and self.speed > 0):
            raise ValueError(f"speed must be finite and > 0, got {self.speed}")
        if not (math.isfinite(self.gain) and self.gain > 0):
            raise ValueError(f"gain must be finite and > 0, got {self.gain}")
        target = "approach speed" if self.speed is None else f"{self.speed:g} m/s"
        self.name = self.name or f"speed hold {target}"

    def bind(self, names: Sequence[str]) -> None:
        (self._vx,) = _columns(names, ["vel_x"])
        if self.speed is None:
            self._approach.bind(names)

    def __call__(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        target = self._approach(obs) if self.speed is None else self.speed
        out = np.zeros((obs.shape[0], 2), dtype=np.float32)
        out[:, 0] = np.clip(self.gain * (target - obs[:, self._vx]), -1.0, 1.0)
        return out


@dataclass
class BrakeAtRange:
    """Holds ``speed`` (eq. 3.2; None: the speed at the hand-over) until the obstacle is
    nearer than the stopping distance at deceleration ``deceleration`` (m/s²) from the current
    speed plus ``margin`` (m), then brakes fully (on ``Braking-v0`` a negative drive command
    brakes through the motor, or locks the rear wheels with ``drive="lock_brake"``)."""

    speed: float | None
    deceleration: float = 2.0
    margin: float = 0.2
    gain: float = 1.0
    name: str = ""
    _cols: list[int] = field(default_factory=list, init=False, repr=False)
    _approach: _ApproachSpeed = field(default_factory=_ApproachSpeed, init=False, repr=False)

    def __post_init__(self) -> None:
        values = [("deceleration", self.deceleration), ("gain", self.gain)]
        if self.speed is not None:
            values.insert(0, ("speed", self.speed))
        for label, v in values:
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{label} must be finite and > 0, got {v}")
        if not (math.isfinite(self.margin) and self.margin >= 0):
            raise ValueError(f"margin must be finite and >= 0, got {self.margin}")
        target = "approach speed" if self.speed is None else f"{self.speed:g} m/s"
        self.name = self.name or (f"brake at range ({target}, "
                                  f"{self.deceleration:g} m/s², +{self.margin:g} m)")

    def bind(self, names: Sequence[str]) -> None:
        self._cols = _columns(names, ["vel_x", "obstacle_range"])
        if self.speed is None:
            self._approach.bind(names)

    def __call__(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        vx, rng = obs[:, self._cols[0]], obs[:, self._cols[1]]
        target = self._approach(obs) if self.speed is None else self.speed
        stop = np.maximum(vx, 0.0) ** 2 / (2.0 * self.deceleration) + self.margin
        out = np.zeros((obs.shape[0], 2), dtype=np.float32)
        out[:, 0] = np.where(rng <= stop, -1.0, np.clip(self.gain * (target - vx), -1, 1))
        return out


def _smooth_step(t: NDArray[np.float64], t0: float, rise: float) -> NDArray[np.float64]:
    if rise <= 0:
        return (t >= t0).astype(np.float64)
    x = np.clip((t - t0) / rise, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


@dataclass
class NominalTurn:
    """The thesis's hard turn, open loop (section 4.2.2, figure 4.3): the cubic steer step to
    ``theta_max`` (rad) rising in ``rise_time`` (s), held ``hold_time`` (s), under eq. 3.2 at
    ``speed`` (None: the speed at the hand-over). The time since the hand-over comes from
    ``time_fraction`` · ``time_limit``; the turn goes the way the nominal path does (the sign
    of ``path_dy``, latched once it is non-zero; left until then)."""

    theta_max: float
    rise_time: float
    hold_time: float
    time_limit: float
    max_steer: float
    speed: float | None = None
    gain: float = 1.0
    name: str = ""
    _cols: list[int] = field(default_factory=list, init=False, repr=False)
    _sign: NDArray[np.float64] | None = field(default=None, init=False, repr=False)
    _approach: _ApproachSpeed = field(default_factory=_ApproachSpeed, init=False, repr=False)

    def __post_init__(self) -> None:
        for label, v in (("time_limit", self.time_limit), ("max_steer", self.max_steer),
                         ("gain", self.gain), ("speed", self.speed or 1.0)):
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{label} must be finite and > 0, got {v}")
        target = "approach speed" if self.speed is None else f"{self.speed:g} m/s"
        self.name = self.name or f"nominal turn, open loop ({target})"

    def bind(self, names: Sequence[str]) -> None:
        self._cols = _columns(names, ["vel_x", "time_fraction", "path_dy"])
        self._sign = None
        self._approach.bind(names)

    def __call__(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        vx, frac, dy = (obs[:, c].astype(np.float64) for c in self._cols)
        approach = self._approach(obs)
        target = approach if self.speed is None else self.speed
        if self._sign is None or self._sign.shape != vx.shape:
            self._sign = np.ones_like(vx)
        self._sign[frac <= 0.0] = 1.0
        fresh = (np.abs(dy) > 1e-6) & (frac < 0.1)
        self._sign[fresh] = np.sign(dy[fresh])
        t = frac * self.time_limit
        theta = self.theta_max * (_smooth_step(t, 0.0, self.rise_time)
                                  - _smooth_step(t, self.rise_time + self.hold_time,
                                                 self.rise_time))
        out = np.zeros((obs.shape[0], 2), dtype=np.float32)
        out[:, 0] = np.clip(self.gain * (target - vx), -1.0, 1.0)
        out[:, 1] = np.clip(self._sign * theta / self.max_steer, -1.0, 1.0)
        return out


@dataclass
class RandomActions:
    """Uniform random actions in [-1, 1]², from a generator seeded with ``seed`` at every
    :meth:`bind` (the same actions every run): the floor a learnt policy must beat."""

    seed: int = 0
    name: str = ""
    _rng: np.random.Generator = field(default_factory=lambda: np.random.default_rng(0),
                                      init=False, repr=False)

    def __post_init__(self) -> None:
        self.name = self.name or f"random (seed {self.seed})"

    def bind(self, names: Sequence[str]) -> None:
        self._rng = np.random.default_rng(self.seed)

    def __call__(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        out: NDArray[np.float32] = self._rng.uniform(-1.0, 1.0, (obs.shape[0], 2)).astype(
            np.float32)
        return out


def baseline(env_id: str) -> Controller:
    """The task's built-in baseline (``--controller baseline``): on ``Braking-v0`` holding the
    approach speed and braking at the stopping distance of the task's reference deceleration
    (its ``braking_deceleration``); on ``Turning-v0`` the thesis's nominal turn, open loop, at
    the approach speed; on the obstacles, eq. 3.2 at the approach speed (the validation runs)."""
    from rough_terrain_env.envs import default_config

    task = _task_of(env_id)
    cfg = default_config(task)
    if task == "braking":
        decel = float(cfg["task_settings"]["braking_deceleration"])
        return BrakeAtRange(None, deceleration=decel, margin=0.2, name="baseline: brake at range")
    if task == "turning":
        return nominal_turn(env_id, name="baseline: nominal turn")
    return SpeedHold(None, name="baseline: hold approach speed")


def nominal_turn(env_id: str = "RoughTerrain/Turning-v0", name: str = "",
                 **env_kwargs: Any) -> NominalTurn:
    """:class:`NominalTurn` with the turn, time limit and servo of ``env_id``'s configuration
    (its defaults, or those ``env_kwargs`` such as ``config`` give)."""
    from rough_terrain_env.envs._config import build_config

    cfg = json.loads(_core.Env(json.dumps(build_config(_task_of(env_id), env_kwargs)))
                     .config_json())
    ts = cfg["task_settings"]
    return NominalTurn(float(ts["theta_max"]), float(ts["rise_time"]), float(ts["hold_time"]),
                       float(cfg["time_limit"]), float(cfg["params"]["steering"]["max_angle"]),
                       name=name)


def _task_of(env_id: str) -> str:
    from rough_terrain_env.envs._config import TASKS

    name = env_id.split("/")[-1]
    if name not in TASKS:
        raise ValueError(f"unknown environment {env_id!r}; expected one of "
                         f"{', '.join(TASKS)}")
    return TASKS[name]


@dataclass
class Policy:
    """Any batch policy, e.g. a trained model: ``act`` maps observations (N, obs_dim) to
    actions (N, 2). :func:`load_policy` makes one from a saved stable-baselines3 model."""

    act: Callable[[NDArray[np.float32]], Any]
    name: str = "policy"

    def bind(self, names: Sequence[str]) -> None:
        pass

    def __call__(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        return np.asarray(self.act(obs), dtype=np.float32)


@dataclass(frozen=True)
class ObsNormalization:
    """VecNormalize's observation statistics: ``clip((obs - mean) / sqrt(var + epsilon),
    -clip, clip)``."""

    mean: NDArray[np.float64]
    var: NDArray[np.float64]
    clip: float
    epsilon: float

    def __call__(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        z = (obs - self.mean) / np.sqrt(self.var + self.epsilon)
        out: NDArray[np.float32] = np.clip(z, -self.clip, self.clip).astype(np.float32)
        return out

    @classmethod
    def from_vecnormalize(cls, venv: Any) -> ObsNormalization:
        """The statistics of a stable-baselines3 ``VecNormalize`` (or its pickle's object)."""
        return cls(np.asarray(venv.obs_rms.mean, np.float64), np.asarray(venv.obs_rms.var,
                   np.float64), float(venv.clip_obs), float(venv.epsilon))


def embed_normalization(path: str | Path, normalization: ObsNormalization | None,
                        meta: Mapping[str, Any]) -> None:
    """Adds :data:`NORMALIZATION_ENTRY` to a stable-baselines3 model's zip: the observation
    statistics and ``meta`` (``algo``, ``env_id``, the environment's arguments, ...), so that
    the zip alone is the policy (stable-baselines3 ignores the entry when it loads)."""
    payload: dict[str, Any] = dict(meta)
    if normalization is not None:
        payload["obs_normalization"] = {
            "mean": normalization.mean.tolist(), "var": normalization.var.tolist(),
            "clip": normalization.clip, "epsilon": normalization.epsilon,
        }
    with zipfile.ZipFile(path, "a") as z:
        if NORMALIZATION_ENTRY in z.namelist():
            raise ValueError(f"{path}: already holds {NORMALIZATION_ENTRY}")
        z.writestr(NORMALIZATION_ENTRY, json.dumps(payload))


def policy_metadata(path: str | Path) -> dict[str, Any]:
    """What :func:`embed_normalization` stored in a policy's zip ({} if nothing)."""
    with zipfile.ZipFile(path) as z:
        if NORMALIZATION_ENTRY not in z.namelist():
            return {}
        meta: dict[str, Any] = json.loads(z.read(NORMALIZATION_ENTRY))
    return meta


#: The stable-baselines3 algorithms :func:`load_policy` knows, tried in this order when the
#: zip does not name its own.
ALGORITHMS = ("PPO", "SAC", "TD3", "A2C", "DDPG")


def load_policy(path: str | Path, name: str | None = None, device: str = "cpu") -> Policy:
    """A saved stable-baselines3 policy as a deterministic controller.

    ``path`` is a model zip; its observation statistics come from the zip itself (written by
    :func:`embed_normalization`, as ``training/train.py`` saves) or from a ``vecnormalize.pkl``
    beside it (stable-baselines3's own layout); without either the observations go in raw."""
    import stable_baselines3

    target = Path(path)
    if not target.is_file():
        raise OSError(f"policy `{target}` does not exist or is not a file")
    try:
        meta = policy_metadata(target)
    except zipfile.BadZipFile as exc:
        raise ValueError(f"policy `{target}` is not a stable-baselines3 zip: {exc}") from exc
    algos = [meta["algo"]] if "algo" in meta else list(ALGORITHMS)
    model: Any = None
    errors = []
    for algo in algos:
        cls = getattr(stable_baselines3, str(algo).upper(), None)
        if cls is None:
            raise ValueError(f"policy `{target}`: unknown algorithm {algo!r}")
        try:
            model = cls.load(str(target), device=device)
            break
        except (KeyError, ValueError, TypeError, RuntimeError, AssertionError) as exc:
            errors.append(f"{algo}: {exc}")
    if model is None:
        raise ValueError(f"policy `{target}` does not load as {', '.join(algos)} "
                         f"({'; '.join(errors)})")
    norm: ObsNormalization | None = None
    if "obs_normalization" in meta:
        n = meta["obs_normalization"]
        norm = ObsNormalization(np.asarray(n["mean"]), np.asarray(n["var"]), float(n["clip"]),
                                float(n["epsilon"]))
    elif (target.parent / "vecnormalize.pkl").exists():
        # VecNormalize's pickle holds the observation statistics; normalising needs no VecEnv.
        norm = ObsNormalization.from_vecnormalize(
            pickle.loads((target.parent / "vecnormalize.pkl").read_bytes()))

    def act(obs: NDArray[np.float32]) -> Any:
        return model.predict(norm(obs) if norm is not None else obs, deterministic=True)[0]

    label = name or meta.get("name") or f"{type(model).__name__} {target.name}"
    policy = Policy(act, name=str(label))
    policy.model = model  # type: ignore[attr-defined]
    policy.normalization = norm  # type: ignore[attr-defined]
    policy.meta = meta  # type: ignore[attr-defined]
    return policy


#: The metrics of an episode (:class:`Episode`) that a :class:`Score` summarises, with units.
METRICS: dict[str, str] = {
    "traversal_time": "s from the hand-over to a successful end (successes only)",
    "mean_speed": "m/s, path length over episode time",
    "peak_longitudinal_accel": "m/s², largest |accel_x| the accelerometer read (±4 g range)",
    "peak_vertical_accel": "m/s², largest |accel_z - g| the accelerometer read (±4 g range)",
    "peak_g": "g, largest specific force at the CG (every physics step, unfiltered)",
    "max_roll": "deg, largest |roll|",
    "max_pitch": "deg, largest |pitch|",
    "path_error": "normalised RMS path error of eq. 4.1 (Turning-v0)",
}


@dataclass
class Episode:
    """One episode: how it ended and what the robot went through."""

    index: int
    #: The sub-environment that ran it, and which of its episodes it was (0: the first).
    env: int
    ordinal: int
    seed: int | None
    end_reason: str
    success: bool
    failure: bool
    duration: float
    ret: float
    approach_speed: float
    distance: float
    peak_longitudinal_accel: float
    peak_vertical_accel: float
    peak_g: float
    max_roll: float
    max_pitch: float
    path_error: float | None
    score: float = 0.0

    @property
    def traversal_time(self) -> float | None:
        return self.duration if self.success else None

    @property
    def mean_speed(self) -> float:
        return self.distance / self.duration if self.duration > 0 else 0.0


def episode_score(task: str, ep: Episode) -> float:
    """The task's score of one episode, in [0, 1], higher is better:

    * ``braking``: 1 for a success (stopped before the obstacle or passed it), else 0;
    * ``turning``: for a completed turn, 1 - e (e the normalised RMS path error of eq. 4.1,
      floored at 0), else 0: on the nominal path 1;
    * ``bump``, ``ramp``, ``ditch``: for a crossing, the mean speed over the approach speed
      (capped at 1), else 0: crossing without slowing scores 1, crawling across little.
    """
    if not ep.success:
        return 0.0
    if task == "braking":
        return 1.0
    if task == "turning":
        return max(0.0, 1.0 - (ep.path_error or 0.0))
    if ep.approach_speed <= 0:
        return 1.0
    return min(1.0, ep.mean_speed / ep.approach_speed)


def wilson_interval(successes: int, n: int, z: float = _Z95) -> tuple[float, float]:
    """The Wilson score interval for a binomial proportion (95 % by default)."""
    if n <= 0:
        raise ValueError(f"n must be >= 1, got {n}")
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    # At 0 or n successes an end is the estimate itself (rounding would put it past).
    lo = 0.0 if successes == 0 else max(0.0, centre - half)
    hi = 1.0 if successes == n else min(1.0, centre + half)
    return lo, hi


def score_interval(scores: Sequence[float]) -> tuple[float, float]:
    """A 95 % interval of the mean of per-episode scores in [0, 1]: the Wilson interval when
    every score is 0 or 1 (then the mean is a success rate), else the normal interval of the
    mean, clipped to [0, 1]."""
    x = np.asarray(scores, dtype=np.float64)
    if len(x) == 0:
        raise ValueError("no episodes to score")
    if np.all((x == 0.0) | (x == 1.0)):
        return wilson_interval(int(x.sum()), len(x))
    half = _Z95 * float(x.std(ddof=1)) / math.sqrt(len(x)) if len(x) > 1 else 1.0
    m = float(x.mean())
    return max(0.0, m - half), min(1.0, m + half)


@dataclass
class Score:
    """How a controller's episodes ended and what they measured."""

    controller: str
    env_id: str
    episodes: int
    successes: int
    success_rate: float
    #: Wilson score interval of the success rate at 95 % confidence.
    success_interval: tuple[float, float]
    #: Mean of the task's per-episode score (:func:`episode_score`), and its 95 % interval.
    score: float
    score_interval: tuple[float, float]
    #: Episodes that ended in a failure (collision, rollover, ...) and that were cut short
    #: (time limit, divergence), by the core's classification of their end reasons.
    failures: int
    truncations: int
    end_reasons: dict[str, int]
    #: The failure end reasons alone, by count.
    failures_by_cause: dict[str, int]
    mean_return: float
    #: Mean episode length, s of simulated time.
    mean_duration: float
    #: :data:`METRICS` over the episodes: ``{"mean", "max"}`` each (None without episodes that
    #: have it, e.g. ``traversal_time`` without a success).
    metrics: dict[str, dict[str, float] | None]
    wall_time: float
    #: The episodes themselves (not in :meth:`to_dict`).
    episode_list: list[Episode] = field(default_factory=list, repr=False)

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        del out["episode_list"]
        return out


def _summary(values: Sequence[float | None]) -> dict[str, float] | None:
    v = [x for x in values if x is not None]
    if not v:
        return None
    return {"mean": float(np.mean(v)), "max": float(np.max(v))}


def summarize(controller: str, env_id: str, episodes: Sequence[Episode],
              wall_time: float = 0.0) -> Score:
    """A :class:`Score` of ``episodes`` (their order kept)."""
    table = end_reason_table()
    ends = collections.Counter(ep.end_reason for ep in episodes)
    unknown = sorted(set(ends) - set(table))
    if unknown:
        raise ValueError(f"episodes ended for reasons the core does not list: {unknown}")

    def count(kind: str) -> int:
        return sum(n for reason, n in ends.items() if table[reason][kind])

    n = len(episodes)
    successes = count("success")
    scores = [ep.score for ep in episodes]
    metrics = {
        "traversal_time": _summary([ep.traversal_time for ep in episodes]),
        "mean_speed": _summary([ep.mean_speed for ep in episodes]),
        "peak_longitudinal_accel": _summary([ep.peak_longitudinal_accel for ep in episodes]),
        "peak_vertical_accel": _summary([ep.peak_vertical_accel for ep in episodes]),
        "peak_g": _summary([ep.peak_g for ep in episodes]),
        "max_roll": _summary([ep.max_roll for ep in episodes]),
        "max_pitch": _summary([ep.max_pitch for ep in episodes]),
        "path_error": _summary([ep.path_error for ep in episodes]),
    }
    return Score(
        controller=controller,
        env_id=env_id,
        episodes=n,
        successes=successes,
        success_rate=successes / n,
        success_interval=wilson_interval(successes, n),
        score=float(np.mean(scores)),
        score_interval=score_interval(scores),
        failures=count("failure"),
        truncations=count("truncation"),
        end_reasons=dict(sorted(ends.items(), key=lambda kv: (-kv[1], kv[0]))),
        failures_by_cause={k: v for k, v in sorted(ends.items(), key=lambda kv: (-kv[1], kv[0]))
                           if table[k]["failure"]},
        mean_return=float(np.mean([ep.ret for ep in episodes])),
        mean_duration=float(np.mean([ep.duration for ep in episodes])),
        metrics=metrics,
        wall_time=wall_time,
        episode_list=list(episodes),
    )


@dataclass(frozen=True)
class Case:
    """One episode to run: its reset seed and options (``factors``, ``params``, ...)."""

    seed: int
    options: Mapping[str, Any] | None = None


def run_episodes(
    env_id: str,
    controller: Controller,
    *,
    episodes: int | None = None,
    cases: Sequence[Case] | None = None,
    num_envs: int = 32,
    seed: int = 0,
    threads: int | None = None,
    on_step: Callable[[Any, NDArray[np.bool_], NDArray[np.int64]], None] | None = None,
    **env_kwargs: Any,
) -> list[Episode]:
    """Runs ``controller`` and returns its episodes, in one of two ways:

    * ``episodes=N``: sub-environment i starts from seed ``seed + i`` and runs episode after
      episode (each continuing its RNG stream, as Gymnasium's autoreset would); the first N
      episodes to end (in step order, then sub-environment order) are kept. Deterministic for
      a seed and a deterministic controller.
    * ``cases=[Case(seed, options), ...]``: each case is one episode, reset with its own seed
      and options; the episodes come back in the cases' order.

    A finished sub-environment is reset right after the step that ended it, so the controller
    never sees a final observation twice. ``on_step(venv, live, tag)`` is called after the
    first reset, after each step and after each reset (``live``: the rows whose episode is
    running; ``tag``: the case each row runs, or without cases which of its row's episodes
    it is, 0 for the first), for recorders.
    ``env_kwargs`` go to the environment (``randomization=...``, ``sensor_noise=True``,
    ``config={...}``, ...).
    """
    if (episodes is None) == (cases is None):
        raise ValueError("give either episodes or cases")
    if episodes is not None and episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    if cases is not None and not cases:
        raise ValueError("cases must not be empty")
    if num_envs < 1:
        raise ValueError(f"num_envs must be >= 1, got {num_envs}")
    wanted = episodes if episodes is not None else len(cases or ())
    if cases is not None:
        num_envs = min(num_envs, len(cases))
    task = _task_of(env_id)
    table = end_reason_table()
    venv: Any = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point",
                             threads=threads, **env_kwargs)
    out: list[Episode | None] = [None] * wanted
    try:
        core = venv.unwrapped
        names = list(core.observation_names)
        controller.bind(names)
        ax, az, roll, pitch = _columns(names, ["accel_x", "accel_z", "roll", "pitch"])
        n = num_envs
        case_of = np.full(n, -1, dtype=np.int64)  # the case each row runs (cases mode)
        seeds: list[int | None] = [None] * n
        next_case = 0
        if cases is None:
            obs, _ = venv.reset(seed=seed)
            seeds = [seed + i for i in range(n)]
        else:
            obs = np.zeros((n, len(names)), dtype=np.float32)
            for i in range(n):
                obs = _reset_row(venv, i, cases[i], obs)
                case_of[i], seeds[i] = i, cases[i].seed
            next_case = n
        live = np.ones(n, dtype=np.bool_)
        ordinal = np.zeros(n, dtype=np.int64)
        approach = np.array([_approach_speed(venv, i) for i in range(n)])
        running = np.zeros(n)
        steps = np.zeros(n, dtype=np.int64)
        peak_ax = np.zeros(n)
        peak_az = np.zeros(n)
        max_roll = np.zeros(n)
        max_pitch = np.zeros(n)

        def observe(o: NDArray[np.float32], rows: NDArray[np.bool_]) -> None:
            peak_ax[rows] = np.maximum(peak_ax[rows], np.abs(o[rows, ax]))
            peak_az[rows] = np.maximum(peak_az[rows], np.abs(o[rows, az] - _G))
            max_roll[rows] = np.maximum(max_roll[rows], np.abs(o[rows, roll]))
            max_pitch[rows] = np.maximum(max_pitch[rows], np.abs(o[rows, pitch]))

        observe(obs, live)
        if on_step is not None:
            on_step(venv, live, ordinal if cases is None else case_of)
        control_dt = float(core.control_dt)
        kept = 0
        while kept < wanted:
            action = np.asarray(controller(obs), dtype=np.float32)
            if action.shape != (n, 2):
                raise ValueError(f"{controller.name}: actions must have shape ({n}, 2), "
                                 f"got {action.shape}")
            if not live.all():
                action = action.copy()
                action[~live] = 0.0
            obs, reward, terminated, truncated, info = venv.step(np.clip(action, -1.0, 1.0))
            running[live] += reward[live]
            steps[live] += 1
            observe(obs, live)
            if on_step is not None:
                on_step(venv, live, ordinal if cases is None else case_of)
            done = (terminated | truncated) & live
            if not done.any():
                continue
            path_error = info.get("path_error")
            has_path = info.get("_path_error")
            for i in map(int, np.flatnonzero(done)):
                slot = kept if cases is None else int(case_of[i])
                if cases is None and kept >= wanted:
                    break
                reason = str(info["end_reason"][i])
                if reason not in table:
                    raise ValueError(f"an episode ended for a reason the core does not list: "
                                     f"{reason!r}")
                ep = Episode(
                    index=slot, env=i, ordinal=int(ordinal[i]), seed=seeds[i], end_reason=reason,
                    success=bool(table[reason]["success"]),
                    failure=bool(table[reason]["failure"]),
                    duration=float(steps[i]) * control_dt, ret=float(running[i]),
                    approach_speed=float(approach[i]), distance=float(info["distance"][i]),
                    peak_longitudinal_accel=float(peak_ax[i]),
                    peak_vertical_accel=float(peak_az[i]), peak_g=float(info["peak_g"][i]),
                    max_roll=math.degrees(float(max_roll[i])),
                    max_pitch=math.degrees(float(max_pitch[i])),
                    path_error=(float(path_error[i]) if path_error is not None and has_path[i]
                                else None),
                )
                ep.score = episode_score(task, ep)
                out[slot] = ep
                kept += 1
            # Reset the finished rows: the stream's next episode, or the next case.
            for i in map(int, np.flatnonzero(done)):
                running[i] = 0.0
                steps[i] = 0
                peak_ax[i] = peak_az[i] = max_roll[i] = max_pitch[i] = 0.0
                ordinal[i] += 1
                if cases is None:
                    obs = _reset_row(venv, int(i), None, obs)
                    seeds[i] = None
                elif next_case < len(cases):
                    obs = _reset_row(venv, int(i), cases[next_case], obs)
                    case_of[i], seeds[i] = next_case, cases[next_case].seed
                    next_case += 1
                else:
                    live[i] = False
                    continue
                approach[i] = _approach_speed(venv, int(i))
            observe(obs, done & live)
            if on_step is not None:
                on_step(venv, live, ordinal if cases is None else case_of)
    finally:
        venv.close()
    result = [ep for ep in out if ep is not None]
    assert len(result) == wanted
    return result


def _reset_row(venv: Any, i: int, case: Case | None, obs: NDArray[np.float32]
               ) -> NDArray[np.float32]:
    """Resets row i alone (with the case's seed and options; None: the row's stream goes on)
    and returns ``obs`` with its new first observation."""
    mask = np.zeros(venv.num_envs, dtype=np.bool_)
    mask[i] = True
    options: dict[str, Any] = {"reset_mask": mask}
    seeds: list[int | None] = [None] * venv.num_envs
    if case is not None:
        options.update(case.options or {})
        seeds[i] = case.seed
    fresh, _ = venv.reset(seed=seeds, options=options)
    obs = obs.copy()
    obs[i] = fresh[i]
    return obs


def _approach_speed(venv: Any, i: int) -> float:
    sample = venv.unwrapped.sample(i)
    return float(sample["speed"]) if sample else 0.0


def evaluate(
    env_id: str,
    controller: Controller,
    *,
    episodes: int = 200,
    num_envs: int = 32,
    seed: int = 0,
    threads: int | None = None,
    cases: Sequence[Case] | None = None,
    **env_kwargs: Any,
) -> Score:
    """Runs ``controller`` for ``episodes`` episodes (or the ``cases``) with
    :func:`run_episodes` and scores them.

    ``env_kwargs`` go to the environment (``randomization=normal_randomization(0.1)``,
    ``sensor_noise=True``, ``params={...}``, ...). Sub-environment i starts from seed
    ``seed + i``, so every controller evaluated with the same arguments meets the same
    episodes as long as their lengths agree.
    """
    start = time.perf_counter()
    eps = run_episodes(env_id, controller, episodes=None if cases is not None else episodes,
                       cases=cases, num_envs=num_envs, seed=seed, threads=threads, **env_kwargs)
    return summarize(controller.name, env_id, eps, time.perf_counter() - start)


def parse_controller(spec: str, env_id: str | None = None) -> Controller:
    """A controller from a command-line spec: ``baseline`` (the task's, :func:`baseline`; needs
    ``env_id``), ``throttle:U``, ``speed:V[:GAIN]``, ``hold[:GAIN]`` (eq. 3.2 at the approach
    speed), ``brake:V[:DECEL[:MARGIN]]`` (V 0: the approach speed), ``turn`` (the nominal turn,
    open loop) or ``random[:SEED]``."""
    kind, _, rest = spec.partition(":")
    if kind == "baseline":
        if rest:
            raise ValueError(f"controller {spec!r}: baseline takes no numbers")
        if env_id is None:
            raise ValueError("controller 'baseline' needs the environment")
        return baseline(env_id)
    try:
        values = [float(v) for v in rest.split(":")] if rest else []
    except ValueError as exc:
        raise ValueError(f"controller {spec!r}: expected numbers after the kind") from exc
    if kind == "random":
        if len(values) > 1 or (values and (values[0] < 0 or values[0] != int(values[0]))):
            raise ValueError(f"controller {spec!r}: random takes one seed, an integer >= 0")
        return RandomActions(int(values[0]) if values else 0)
    if kind == "hold":
        if len(values) > 1:
            raise ValueError(f"controller {spec!r}: hold takes 0 to 1 numbers")
        return SpeedHold(None, values[0]) if values else SpeedHold(None)
    if kind == "turn":
        if values:
            raise ValueError(f"controller {spec!r}: turn takes no numbers")
        return nominal_turn(env_id or "RoughTerrain/Turning-v0")
    makers: Mapping[str, tuple[type[Any], int, int]] = {
        "throttle": (ConstantThrottle, 1, 1),
        "speed": (SpeedHold, 1, 2),
        "brake": (BrakeAtRange, 1, 3),
    }
    if kind not in makers:
        raise ValueError(f"controller {spec!r}: unknown kind {kind!r}; expected one of "
                         f"baseline, {', '.join(makers)}, hold, turn, random")
    cls, lo, hi = makers[kind]
    if not lo <= len(values) <= hi:
        raise ValueError(f"controller {spec!r}: {kind} takes {lo} to {hi} numbers")
    if kind == "brake" and values[0] == 0:
        return BrakeAtRange(None, *values[1:])  # type: ignore[arg-type]
    controller: Controller = cls(*values)
    return controller
