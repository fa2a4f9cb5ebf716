"""The Gymnasium environment shared by every task; the task classes only add their docs.

Everything that happens in an episode (terrain, randomisation, physics, rewards, ends,
observation) happens in the Rust core (``rust/rough-terrain-core/src/env/``); this class
converts arguments and results, and draws frames.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import sys
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.envs.registration import EnvSpec
from numpy.typing import NDArray

from rough_terrain_env import _core
from rough_terrain_env.envs._config import (
    SUCCESS_REASONS,
    episode_config,
    steps_for,
)
from rough_terrain_env.params import to_json

if TYPE_CHECKING:
    from typing_extensions import Unpack

    from rough_terrain_env.envs._config import EnvKwargs

REWARD_TERMS: tuple[str, ...] = tuple(_core.reward_term_names())
#: End reason names by code (the core's ``EndReason``).
END_REASONS: tuple[str, ...] = tuple(_core.end_reason_names())
__all__ = ["END_REASONS", "REWARD_TERMS", "SUCCESS_REASONS", "RoughTerrainEnv"]
_U64 = 2**64


def check_seed(seed: object) -> int | None:
    """A seed as the core takes it: None or an integer (NumPy integers too) in [0, 2**64)."""
    if seed is None:
        return None
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
        raise TypeError(
            f"seed must be an int in [0, 2**64) or None, got {type(seed).__name__} {seed!r}"
        )
    if not 0 <= int(seed) < _U64:
        raise ValueError(f"seed must lie in [0, 2**64), got {seed}")
    return int(seed)


def options_json(options: Mapping[str, Any] | None) -> str | None:
    """Reset options as JSON for the core (which rejects unknown keys by name); NumPy scalars
    are accepted, NaN or infinity raises :class:`~rough_terrain_env.ParameterError` naming the
    option."""
    if options is None:
        return None
    if not isinstance(options, Mapping):
        raise TypeError(f"options must be a dict or None, got {type(options).__name__}")
    if not options:
        return None
    return to_json(options, "options")


def check_actions(actions: object, shape: tuple[int, ...], name: str) -> NDArray[np.float32]:
    """Actions as float32 of ``shape``: real numbers only (complex, string, boolean or object
    arrays raise ``ValueError``); NaN and infinity are refused by the core."""
    a = np.asarray(actions)
    if a.dtype.kind not in "iuf":
        raise ValueError(
            f"{name} must be real numbers (float32, shape {shape}), got dtype {a.dtype}"
        )
    if a.shape != shape:
        what = "(drive, steering)" if len(shape) == 1 else "one (drive, steering) row per env"
        raise ValueError(f"{name} must have shape {shape} {what}, got {a.shape}")
    return a.astype(np.float32, copy=False)


def make_arguments() -> dict[str, Any] | None:
    """The arguments of the ``gymnasium.make`` call that is building the environment, if one
    is (None otherwise): ``max_episode_steps`` (the limit its ``TimeLimit`` wrapper will put
    on the environment: its argument, else its spec's; None for none) and
    ``disable_env_checker`` (its argument).

    ``make`` does not pass these to the environment, whose own limit (the truncation, and
    the time fraction in the observation) would then disagree with the wrapper's; they are
    read from ``make``'s frame, a few frames up (the constructor's or entry point's caller)."""
    make_code = gym.envs.registration.make.__code__
    frame = sys._getframe(1)
    for _ in range(6):
        frame = frame.f_back  # type: ignore[assignment]
        if frame is None:
            return None
        if frame.f_code is make_code:
            local = frame.f_locals
            steps = local.get("max_episode_steps")
            if steps is None:
                steps = getattr(local.get("env_spec"), "max_episode_steps", None)
            return {
                "max_episode_steps": None if steps is None or steps == -1 else int(steps),
                "disable_env_checker": local.get("disable_env_checker"),
            }
    return None


class RoughTerrainEnv(gym.Env[NDArray[np.float32], NDArray[np.float32]]):
    """Base class of the rough-terrain tasks (see the task classes for their docs).

    Args:
        render_mode: ``None`` or ``"rgb_array"`` (headless top and side views).
        control_hz: agent rate, Hz (default 50); the physics substeps are hidden.
        physics_dt: physics step, s (default 0.002 for braking and turning on fractal
            ground, 0.001 for the sharp-edged obstacles; ``1 / (control_hz * physics_dt)``
            must be a whole number). 0.004 nearly doubles the throughput of braking and
            turning, at measured cost: the largest error of a stop without a spin is 3-5
            times that of the converged default, the mean error about twice, a spinning stop's
            mean error 8 times (the README's speed section).
        time_limit: truncation time after the hand-over, s (task default if None).
        max_episode_steps: the same limit in control steps (``time_limit = max_episode_steps
            * control_dt``); give one of the two, or agreeing values. ``gymnasium.make(ID,
            max_episode_steps=N)`` sets it too (the ``TimeLimit`` wrapper and the environment
            then cut at the same step), and ``env.spec.max_episode_steps`` is always the
            environment's own limit.
        randomization: ``"nominal"`` or a dict from
            :func:`~rough_terrain_env.envs.normal_randomization` /
            :func:`~rough_terrain_env.envs.uniform_randomization`.
        params: a :class:`~rough_terrain_env.Params` or ``{"group.field": value}`` overrides of
            the thesis robot: the base set that randomisation acts on.
        sensor_noise: accelerometer noise (Table A.6) and Gaussian noise on the other channels
            (a bool).
        drive: ``"throttle"`` (the ESC and motor in four quadrants) or ``"lock_brake"``
            (negative drive actions lock the rear wheels, section 4.2.1).
        scan: height-scan settings (``rows``, ``cols``, ``start``, ``spacing_x``,
            ``spacing_y``, ``clip``); ``{"rows": 0, "cols": 0}`` disables it.
        terrain: terrain settings (``ground`` "flat"/"fractal", ``roughness``, ``iterations``,
            ``size``, ``amplitude``, ``origin``).
        config: any other core settings, merged last (``task_settings``, ``rewards``,
            ``termination``, ``sensor``, ``effects``, ...; see
            :func:`~rough_terrain_env.envs.default_config`).

    Numbers may be NumPy scalars; NaN or infinity anywhere raises
    :class:`~rough_terrain_env.ParameterError` naming the field, a wrong type ``TypeError``
    naming the argument.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 50}
    task: ClassVar[str] = ""
    #: The task classes by task name (each subclass names its ``task``).
    classes: ClassVar[dict[str, type[RoughTerrainEnv]]] = {}

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.task:
            RoughTerrainEnv.classes[cls.task] = cls

    def __init__(self, render_mode: str | None = None, **kwargs: Unpack[EnvKwargs]) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, "
                f"got {render_mode!r}"
            )
        self.render_mode = render_mode
        args: dict[str, Any] = dict(kwargs)
        made = make_arguments()
        if made and made["max_episode_steps"] and args.get("max_episode_steps") is None:
            args["max_episode_steps"] = made["max_episode_steps"]
        cfg, self._core = episode_config(self.task, args)
        self.config: dict[str, Any] = json.loads(self._core.config_json())
        low, high = self._core.observation_bounds()
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self._obs_shape: tuple[int] = (int(self._core.obs_dim),)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_names: tuple[str, ...] = tuple(self._core.observation_names())
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self._core.control_dt)}
        self.max_episode_steps: int = steps_for(self.config["time_limit"], self.control_dt)
        self._spec: EnvSpec | None = None
        self._renderer: Any = None
        self._trail: list[tuple[float, float]] = []
        self._ever_seeded = False
        self._in_episode = False

    @property
    def control_dt(self) -> float:
        """Control period, s."""
        return float(self._core.control_dt)

    @property  # type: ignore[override]
    def spec(self) -> EnvSpec | None:
        """The environment's spec (set by ``gymnasium.make``), with ``max_episode_steps`` the
        environment's own limit, which wrappers such as ``TimeAwareObservation`` read."""
        return self._spec

    @spec.setter
    def spec(self, value: EnvSpec | None) -> None:
        if value is not None:
            value = dataclasses.replace(value, max_episode_steps=self.max_episode_steps)
        self._spec = value

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Starts an episode.

        ``seed`` fixes terrain, parameters and start state (the same seed gives the same bits
        on every step); without one the episode stream continues (and a never-seeded
        environment draws its first seed from ``np_random``, i.e. from OS entropy).
        ``options`` may pin ``speed``, ``roughness`` (D), ``factors`` ({name: value}),
        ``params`` ({"group.field": value}), ``obstacle_range``, ``obstacle_width``,
        ``obstacle_offset``, ``turn_direction`` ("left"/"right") and ``terrain_seed``;
        unknown keys raise :class:`~rough_terrain_env.ParseError`.

        A reset that raises changes nothing on the Python side (``np_random``, the seeding)
        and leaves no episode to step: ``step`` raises ``ResetNeeded`` until a reset succeeds.
        """
        core_seed = check_seed(seed)
        opts = options_json(options)
        saved = (self._np_random, self._np_random_seed, self._ever_seeded)
        try:
            if core_seed is not None:
                super().reset(seed=core_seed)
            elif not self._ever_seeded:
                self._np_random = copy.deepcopy(self.np_random)
                core_seed = int(self.np_random.integers(0, 2**63))
            obs = np.empty(self._obs_shape, dtype=np.float32)
            self._in_episode = False
            self._core.reset(obs, core_seed, opts)
        except BaseException:
            self._np_random, self._np_random_seed, self._ever_seeded = saved
            raise
        self._ever_seeded = True
        self._in_episode = True
        info: dict[str, Any] = {"sample": self._sample()}
        info.update(self._status_info())
        if self.render_mode is not None:
            self._trail = [self._position()]
            if self._renderer is not None:
                self._renderer.new_episode()
        return obs, info

    def step(
        self, action: NDArray[np.float32]
    ) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        """One control step. Actions outside [-1, 1] are clipped; an action of another shape
        than (2,), of a non-real dtype, or with NaN or infinite entries raises
        ``ValueError``."""
        a = check_actions(action, (2,), "action")
        if not self._in_episode:
            raise gym.error.ResetNeeded("call reset() (successfully) before step()")
        obs = np.empty(self._obs_shape, dtype=np.float32)
        reward, terminated, truncated, reason = self._core.step(a, obs)
        info = self._status_info()
        if self.render_mode is not None:
            self._trail.append(self._position())
        return obs, float(reward), bool(terminated), bool(truncated), info

    def _sample(self) -> dict[str, Any]:
        sample: dict[str, Any] = self._core.sample()
        # A u64, mostly >= 2**63: as np.uint64, Gymnasium's info batching stores it in a
        # uint64 array (a Python int overflows its int64 one).
        sample["terrain_seed"] = np.uint64(sample["terrain_seed"])
        return sample

    def _status_info(self) -> dict[str, Any]:
        terms = self._core.reward_terms().tolist()
        status = self._core.status()
        assert status is not None, "status after a reset"
        info: dict[str, Any] = {
            "reward_terms": dict(zip(REWARD_TERMS, terms, strict=True)),
            "end_reason": status["end_reason"],
            "is_success": status["end_reason"] in SUCCESS_REASONS,
            "time": status["time"],
            "distance": status["distance"],
            "heading_change": status["heading_change"],
            "peak_g": status["peak_g"],
        }
        if not math.isnan(status["path_error"]):
            info["path_error"] = status["path_error"]
        if status["divergence"] is not None:
            info["divergence"] = status["divergence"]
        return info

    def _position(self) -> tuple[float, float]:
        state = self._core.render_state()
        return (state["position"][0], state["position"][1]) if state else (0.0, 0.0)

    def render(self) -> NDArray[np.uint8] | None:  # type: ignore[override]
        """An RGB frame (H, W, 3) of the top and side views, or None without a render mode."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        if self._renderer is None:
            from rough_terrain_env.envs.rendering import Renderer

            self._renderer = Renderer(self._core.terrain_heights)
        state = self._core.render_state()
        if state is None:
            raise gym.error.ResetNeeded("call reset() before render()")
        frame: NDArray[np.uint8] = self._renderer.frame(state, self._trail)
        return frame

    def __getstate__(self) -> dict[str, Any]:
        """Pickled state: the core env as its state text (``Env.get_state``), no renderer."""
        state = self.__dict__.copy()
        state["_core"] = self._core.get_state()
        state["_renderer"] = None
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Restores :meth:`__getstate__`'s state; the core env continues with the same bits."""
        state = dict(state)
        state["_core"] = _core.Env.from_state(state["_core"])
        self.__dict__.update(state)

    def close(self) -> None:
        """Releases the renderer's figure."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
