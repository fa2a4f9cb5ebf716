"""The Gymnasium environment shared by every task; the task classes only add their docs.

Everything that happens in an episode (terrain, randomisation, physics, rewards, ends,
observation) happens in the Rust core (``rust/rough-terrain-core/src/env/``); this class
converts arguments and results, and draws frames.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any, ClassVar, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from rough_terrain_env import _core
from rough_terrain_env.envs._config import build_config
from rough_terrain_env.params import Params

REWARD_TERMS: tuple[str, ...] = tuple(_core.reward_term_names())
END_REASONS: tuple[str, ...] = tuple(_core.end_reason_names())
SUCCESS_REASONS = frozenset({"stopped", "avoided", "cleared", "turn_completed"})
_FACTOR_NAMES: tuple[str, ...] = tuple(f["name"] for f in _core.thesis_factors())
_U64 = 2**64


def check_seed(seed: int | None) -> int | None:
    """A seed as the core takes it: None or an int in [0, 2**64)."""
    if seed is None:
        return None
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"seed must be an int or None, got {type(seed).__name__}")
    if not 0 <= int(seed) < _U64:
        raise ValueError(f"seed must lie in [0, 2**64), got {seed}")
    return int(seed)


def options_json(options: Mapping[str, Any] | None) -> str | None:
    """Reset options as JSON for the core (which rejects unknown keys by name)."""
    if not options:
        return None
    if not isinstance(options, Mapping):
        raise TypeError(f"options must be a dict or None, got {type(options).__name__}")
    return json.dumps(dict(options))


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
        randomization: ``"nominal"`` or a dict from
            :func:`~rough_terrain_env.envs.normal_randomization` /
            :func:`~rough_terrain_env.envs.uniform_randomization`.
        params: a :class:`~rough_terrain_env.Params` or ``{"group.field": value}`` overrides of
            the thesis robot: the base set that randomisation acts on.
        sensor_noise: accelerometer noise (Table A.6) and Gaussian noise on the other channels.
        drive: ``"throttle"`` (the ESC and motor in four quadrants) or ``"lock_brake"``
            (negative drive actions lock the rear wheels, section 4.2.1).
        scan: height-scan settings (``rows``, ``cols``, ``start``, ``spacing_x``,
            ``spacing_y``, ``clip``); ``{"rows": 0, "cols": 0}`` disables it.
        terrain: terrain settings (``ground`` "flat"/"fractal", ``roughness``, ``iterations``,
            ``size``, ``amplitude``, ``origin``).
        config: any other core settings, merged last (``task_settings``, ``rewards``,
            ``termination``, ``sensor``, ``effects``, ...; see
            :func:`~rough_terrain_env.envs.default_config`).
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 50}
    task: ClassVar[str] = ""

    def __init__(
        self,
        render_mode: str | None = None,
        *,
        control_hz: float | None = None,
        physics_dt: float | None = None,
        time_limit: float | None = None,
        randomization: Mapping[str, Any] | Literal["nominal"] | None = None,
        params: Params | Mapping[str, Any] | None = None,
        sensor_noise: bool | None = None,
        drive: Literal["throttle", "lock_brake"] | None = None,
        scan: Mapping[str, Any] | None = None,
        terrain: Mapping[str, Any] | None = None,
        config: Mapping[str, Any] | None = None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, "
                f"got {render_mode!r}"
            )
        self.render_mode = render_mode
        cfg = build_config(
            self.task,
            control_hz=control_hz,
            physics_dt=physics_dt,
            time_limit=time_limit,
            randomization=randomization,
            params=params,
            sensor_noise=sensor_noise,
            drive=drive,
            scan=scan,
            terrain=terrain,
            config=config,
        )
        self._core = _core.Env(json.dumps(cfg))
        self.config: dict[str, Any] = json.loads(self._core.config_json())
        low, high = self._core.observation_bounds()
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self._obs_shape: tuple[int] = (int(self._core.obs_dim),)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_names: tuple[str, ...] = tuple(self._core.observation_names())
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self._core.control_dt)}
        self._renderer: Any = None
        self._trail: list[tuple[float, float]] = []
        self._ever_seeded = False

    @property
    def control_dt(self) -> float:
        """Control period, s."""
        return float(self._core.control_dt)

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
        """
        core_seed = check_seed(seed)
        super().reset(seed=seed)
        if core_seed is None and not self._ever_seeded:
            core_seed = int(self.np_random.integers(0, 2**63))
        self._ever_seeded = True
        obs = np.empty(self._obs_shape, dtype=np.float32)
        self._core.reset(obs, core_seed, options_json(options))
        info: dict[str, Any] = {"sample": self._core.sample()}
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
        than (2,), or with NaN or infinite entries, raises ``ValueError``."""
        a = np.asarray(action, dtype=np.float32)
        if a.shape != (2,):
            raise ValueError(f"action must have shape (2,) (drive, steering), got {a.shape}")
        obs = np.empty(self._obs_shape, dtype=np.float32)
        reward, terminated, truncated, reason = self._core.step(a, obs)
        info = self._status_info()
        if self.render_mode is not None:
            self._trail.append(self._position())
        return obs, float(reward), bool(terminated), bool(truncated), info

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
