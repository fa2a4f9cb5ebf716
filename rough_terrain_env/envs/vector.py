"""The native vector environment: N sub-environments stepped in one Rust call over a thread
pool with the GIL released, into preallocated NumPy buffers.

Autoreset follows Gymnasium 1.x's ``AutoresetMode.NEXT_STEP``: the step on which a
sub-environment terminates or truncates returns its final observation; on the next ``step``
that sub-environment ignores its action and resets, returning reward 0, both flags False and
``info["sample"]`` for the new episode (masked by ``info["_sample"]``). Sub-environment i
seeded with s gives the same bits as a single environment seeded with s and reset after each
episode end.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from typing import Any, Literal, cast

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from rough_terrain_env import _core
from rough_terrain_env.envs._config import TASKS, build_config
from rough_terrain_env.envs.base import END_REASONS, REWARD_TERMS, check_seed
from rough_terrain_env.params import Params

_FACTOR_NAMES: tuple[str, ...] = tuple(f["name"] for f in _core.thesis_factors())
_END_NAMES = np.array(END_REASONS, dtype=object)


class CoreBuffers:
    """The arrays the core writes into (one row per sub-environment)."""

    def __init__(self, num_envs: int, obs_dim: int) -> None:
        self.obs = np.zeros((num_envs, obs_dim), dtype=np.float32)
        self.reward = np.zeros(num_envs, dtype=np.float64)
        self.terminated = np.zeros(num_envs, dtype=np.bool_)
        self.truncated = np.zeros(num_envs, dtype=np.bool_)
        self.terms = np.zeros((num_envs, len(REWARD_TERMS)), dtype=np.float64)
        self.reset = np.zeros(num_envs, dtype=np.bool_)
        self.factors = np.zeros((num_envs, len(_FACTOR_NAMES)), dtype=np.float64)
        self.end = np.zeros(num_envs, dtype=np.uint8)

    def args(self) -> tuple[NDArray[Any], ...]:
        """The buffers in the core's argument order."""
        return (
            self.obs,
            self.reward,
            self.terminated,
            self.truncated,
            self.terms,
            self.reset,
            self.factors,
            self.end,
        )


def seeds_for(seed: int | Sequence[int | None] | None, num_envs: int) -> list[int | None]:
    """Gymnasium's seeding of sub-environments: an int s gives s, s+1, ...; a list is used as
    is; None leaves every stream as it is."""
    if seed is None:
        return [None] * num_envs
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
        base = check_seed(int(seed))
        assert base is not None
        return [check_seed(base + i) for i in range(num_envs)]
    seeds = list(cast(Sequence[int | None], seed))
    if len(seeds) != num_envs:
        raise ValueError(f"expected {num_envs} seeds, got {len(seeds)}")
    return [check_seed(s) for s in seeds]


class RoughTerrainVectorEnv(VectorEnv[NDArray[np.float32], NDArray[np.float32], NDArray[Any]]):
    """N sub-environments of one task, stepped natively (see the module docs).

    Args:
        task: the core's task name (``"braking"``, ...) or Gymnasium ID (``"Braking-v0"``).
        num_envs: number of sub-environments.
        threads: worker threads (default: one per core).
        copy: return copies of the buffers (default). With False the returned arrays are
            the buffers themselves, overwritten by the next call.
        render_mode: ``None`` or ``"rgb_array"`` (frames of sub-environment 0).
        **kwargs: the single environment's arguments (``control_hz``, ``randomization``,
            ``params``, ...; see :class:`~rough_terrain_env.envs.base.RoughTerrainEnv`).

    ``reset(seed, options)`` accepts ``options["reset_mask"]`` (bool array, N) to reset only
    some sub-environments; the other options are the single environment's.
    """

    metadata: dict[str, Any] = {
        "autoreset_mode": AutoresetMode.NEXT_STEP,
        "render_modes": ["rgb_array"],
        "render_fps": 50,
    }

    def __init__(
        self,
        task: str,
        num_envs: int = 1,
        *,
        threads: int | None = None,
        copy: bool = True,
        render_mode: str | None = None,
        max_episode_steps: int | None = None,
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
        task = TASKS.get(task, task)
        if max_episode_steps is not None:
            raise ValueError("set the episode length with time_limit (s), not max_episode_steps")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        cfg = build_config(
            task,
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
        self._core = _core.VectorEnv(json.dumps(cfg), int(num_envs), threads)
        self.num_envs = self._core.num_envs
        self.task = task
        self.copy = copy
        self.render_mode = render_mode
        probe = _core.Env(json.dumps(cfg))
        self.config: dict[str, Any] = json.loads(probe.config_json())
        low, high = probe.observation_bounds()
        self.observation_names: tuple[str, ...] = tuple(probe.observation_names())
        self.control_dt = float(probe.control_dt)
        self.single_observation_space = spaces.Box(low, high, dtype=np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.control_dt)}
        self._buf = CoreBuffers(self.num_envs, self._core.obs_dim)
        self._actions = np.zeros((self.num_envs, 2), dtype=np.float32)
        self._ever_reset = False
        self._renderer: Any = None
        self._trail: list[tuple[float, float]] = []

    @property
    def core(self) -> Any:
        """The Rust engine (``rough_terrain_env._core.VectorEnv``)."""
        return self._core

    @property
    def buffers(self) -> CoreBuffers:
        """The arrays the engine writes into."""
        return self._buf

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Resets the sub-environments (all, or those in ``options["reset_mask"]``)."""
        seeds = seeds_for(seed, self.num_envs)
        # np_random (unused by the engine) is seeded by an int seed only, as in Gymnasium.
        super().reset(seed=seeds[0] if isinstance(seed, (int, np.integer)) else None)
        if not self._ever_reset and seed is None:
            # Never seeded: draw the streams from np_random (OS entropy), like gymnasium.Env.
            base = int(self.np_random.integers(0, 2**62))
            seeds = [base + i for i in range(self.num_envs)]
        opts = dict(options or {})
        mask = opts.pop("reset_mask", None)
        if mask is not None:
            mask = np.asarray(mask, dtype=np.bool_)
            if mask.shape != (self.num_envs,):
                raise ValueError(f"reset_mask must have shape ({self.num_envs},), got {mask.shape}")
        self._core.reset(seeds, json.dumps(opts) if opts else None, mask, *self._buf.args())
        self._ever_reset = True
        if self.render_mode is not None and (mask is None or mask[0]):
            self._trail = []
            if self._renderer is not None:
                self._renderer.new_episode()
        info = self._info()
        obs = self._buf.obs.copy() if self.copy else self._buf.obs
        return obs, info

    def step(
        self, actions: NDArray[np.float32]
    ) -> tuple[
        NDArray[np.float32],
        NDArray[np.float64],
        NDArray[np.bool_],
        NDArray[np.bool_],
        dict[str, Any],
    ]:
        """Steps every sub-environment (see the module docs for the autoreset)."""
        a = np.asarray(actions, dtype=np.float32)
        if a.shape != (self.num_envs, 2):
            raise ValueError(f"actions must have shape ({self.num_envs}, 2), got {a.shape}")
        if not self._ever_reset:
            raise gym.error.ResetNeeded("call reset() before step()")
        np.copyto(self._actions, a)
        self._core.step(self._actions, *self._buf.args())
        if self.render_mode is not None:
            if self._buf.reset[0]:
                self._trail = []
                if self._renderer is not None:
                    self._renderer.new_episode()
            state = self._core.render_state(0)
            if state is not None:
                self._trail.append((state["position"][0], state["position"][1]))
        b = self._buf
        info = self._info()
        if self.copy:
            return b.obs.copy(), b.reward.copy(), b.terminated.copy(), b.truncated.copy(), info
        return b.obs, b.reward, b.terminated, b.truncated, info

    def _info(self) -> dict[str, Any]:
        b = self._buf
        n = self.num_envs
        everyone = np.ones(n, dtype=np.bool_)
        terms = b.terms.copy()
        info: dict[str, Any] = {
            "reward_terms": {name: terms[:, j] for j, name in enumerate(REWARD_TERMS)},
            "_reward_terms": everyone,
            "end_reason": _END_NAMES[b.end],
            "_end_reason": everyone,
        }
        if b.reset.any():
            factors = b.factors.copy()
            info["sample"] = {
                "factors": {name: factors[:, j] for j, name in enumerate(_FACTOR_NAMES)}
            }
            info["_sample"] = b.reset.copy()
        diverged = b.end == END_REASONS.index("diverged")
        if diverged.any():
            reasons = np.full(n, None, dtype=object)
            for i in np.flatnonzero(diverged):
                status = self._core.status(int(i))
                reasons[i] = None if status is None else status["divergence"]
            info["divergence"] = reasons
            info["_divergence"] = diverged
        return info

    def sample(self, i: int) -> dict[str, Any] | None:
        """What sub-environment i's current episode drew (factors, speed, obstacle, ...)."""
        result: dict[str, Any] | None = self._core.sample(i)
        return result

    def status(self, i: int) -> dict[str, Any] | None:
        """Running measures of sub-environment i's episode (time, distance, path_error, ...)."""
        result: dict[str, Any] | None = self._core.status(i)
        return result

    def render(self) -> NDArray[np.uint8] | None:  # type: ignore[override]
        """A frame of sub-environment 0 (``render_mode="rgb_array"``)."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        if self._renderer is None:
            from rough_terrain_env.envs.rendering import Renderer

            core = self._core
            self._renderer = Renderer(lambda x, y: core.terrain_heights(0, x, y))
        state = self._core.render_state(0)
        if state is None:
            raise gym.error.ResetNeeded("call reset() before render()")
        frame: NDArray[np.uint8] = self._renderer.frame(state, self._trail)
        return frame

    def close_extras(self, **kwargs: Any) -> None:
        """Releases the renderer."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def braking_vector_env(num_envs: int = 1, **kwargs: Any) -> RoughTerrainVectorEnv:
    """``vector_entry_point`` of ``RoughTerrain/Braking-v0``."""
    return RoughTerrainVectorEnv("braking", num_envs, **kwargs)


def turning_vector_env(num_envs: int = 1, **kwargs: Any) -> RoughTerrainVectorEnv:
    """``vector_entry_point`` of ``RoughTerrain/Turning-v0``."""
    return RoughTerrainVectorEnv("turning", num_envs, **kwargs)


def bump_vector_env(num_envs: int = 1, **kwargs: Any) -> RoughTerrainVectorEnv:
    """``vector_entry_point`` of ``RoughTerrain/Bump-v0``."""
    return RoughTerrainVectorEnv("bump", num_envs, **kwargs)


def ramp_vector_env(num_envs: int = 1, **kwargs: Any) -> RoughTerrainVectorEnv:
    """``vector_entry_point`` of ``RoughTerrain/Ramp-v0``."""
    return RoughTerrainVectorEnv("ramp", num_envs, **kwargs)


def ditch_vector_env(num_envs: int = 1, **kwargs: Any) -> RoughTerrainVectorEnv:
    """``vector_entry_point`` of ``RoughTerrain/Ditch-v0``."""
    return RoughTerrainVectorEnv("ditch", num_envs, **kwargs)
