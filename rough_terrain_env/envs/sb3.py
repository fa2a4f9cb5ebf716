"""A stable-baselines3 ``VecEnv`` over the native vector environment.

SB3 resets a finished sub-environment within the same step: the returned observation is the
new episode's first, the final one is in ``infos[i]["terminal_observation"]``, ``dones`` is
terminated or truncated, and ``infos[i]["TimeLimit.truncated"]`` tells a truncation (time
limit, divergence) from a terminal state so that the value of the final state is bootstrapped.
The adapter gets this from the core by resetting the finished sub-environments right after the
step (``reset_mask``), which continues their RNG streams exactly as the NEXT_STEP autoreset
would: the episodes are the same bits as with the Gymnasium vector environment.

Importing this module needs stable-baselines3 (``pip install rough-terrain-env[train]``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray
from stable_baselines3.common.vec_env.base_vec_env import (
    VecEnv,
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
)

from rough_terrain_env.envs.base import END_REASONS, REWARD_TERMS, SUCCESS_REASONS
from rough_terrain_env.envs.vector import RoughTerrainVectorEnv


class RoughTerrainSB3VecEnv(VecEnv):
    """SB3's ``VecEnv`` API over a :class:`RoughTerrainVectorEnv` (see the module docs).

    ``infos[i]`` holds ``reward_terms``, ``end_reason`` and ``is_success`` every step, plus
    ``terminal_observation``, ``TimeLimit.truncated`` and ``episode_sample`` (what the new
    episode drew) when sub-environment i finished.
    """

    def __init__(self, venv: RoughTerrainVectorEnv) -> None:
        self.venv = venv
        self.render_mode = venv.render_mode
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self._actions: NDArray[np.float32] | None = None

    def reset(self) -> VecEnvObs:
        """Resets every sub-environment with the seeds and options set by ``seed()`` and
        ``set_options()`` (used once)."""
        seeds = list(self._seeds) if any(s is not None for s in self._seeds) else None
        options = self._options[0] if self._options and self._options[0] else None
        if any(o != self._options[0] for o in self._options):
            raise ValueError("per-sub-environment options differ; the engine takes one set")
        obs, _ = self.venv.reset(seed=seeds, options=options)
        self.reset_infos = [{} for _ in range(self.num_envs)]
        for i in range(self.num_envs):
            self.reset_infos[i]["episode_sample"] = self.venv.sample(i)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        """Stores the actions (the step runs in ``step_wait``)."""
        self._actions = np.asarray(actions, dtype=np.float32).reshape(self.num_envs, 2)

    def step_wait(self) -> VecEnvStepReturn:
        """Steps every sub-environment and resets the finished ones in the same call."""
        assert self._actions is not None, "step_async() first"
        venv = self.venv
        b = venv.buffers
        venv.core.step(self._actions, *b.args())
        reward = b.reward.astype(np.float32)
        terminated = b.terminated.copy()
        truncated = b.truncated.copy()
        dones = terminated | truncated
        terms = b.terms.copy()
        ends = b.end.copy()
        infos: list[dict[str, Any]] = []
        for i in range(self.num_envs):
            reason = END_REASONS[ends[i]]
            infos.append(
                {
                    "reward_terms": dict(zip(REWARD_TERMS, terms[i].tolist(), strict=True)),
                    "end_reason": reason,
                    "is_success": reason in SUCCESS_REASONS,
                }
            )
        if dones.any():
            final_obs = b.obs[dones].copy()
            finished = [int(j) for j in np.flatnonzero(dones)]
            for k, j in enumerate(finished):
                infos[j]["terminal_observation"] = final_obs[k]
                infos[j]["TimeLimit.truncated"] = bool(truncated[j] and not terminated[j])
                status = venv.status(j)
                if status and status["divergence"] is not None:
                    infos[j]["divergence"] = status["divergence"]
            venv.core.reset([None] * self.num_envs, None, dones, *b.args())
            for j in finished:
                infos[j]["episode_sample"] = venv.sample(j)
        return b.obs.copy(), reward, dones, infos

    def close(self) -> None:
        """Closes the vector environment."""
        self.venv.close()

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """An attribute of the vector environment, repeated per index."""
        value = getattr(self.venv, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Sets an attribute of the vector environment (shared by every sub-environment)."""
        setattr(self.venv, attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **kwargs: Any
    ) -> list[Any]:
        """Calls a method of the vector environment once per index."""
        method = getattr(self.venv, method_name)
        return [method(*method_args, **kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        """The sub-environments are not Gymnasium environments: never wrapped."""
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        """A frame per sub-environment (render_mode="rgb_array")."""
        frames = self.venv.render()
        return [None] * self.num_envs if frames is None else list(frames)


def make_sb3_vec_env(env_id: str, num_envs: int, seed: int | None = None, **kwargs: Any) -> VecEnv:
    """A stable-baselines3 ``VecEnv`` of ``num_envs`` native sub-environments of ``env_id``
    (``"RoughTerrain/Braking-v0"`` or ``"Braking-v0"``); ``kwargs`` as for ``gymnasium.make``.
    """
    name = env_id.split("/", 1)[-1]
    venv = RoughTerrainVectorEnv(name, num_envs, **kwargs)
    env = RoughTerrainSB3VecEnv(venv)
    if seed is not None:
        env.seed(seed)
    return env


class ConcatVecEnv(VecEnv):
    """Several :class:`RoughTerrainSB3VecEnv` of one task side by side as one ``VecEnv`` (its
    sub-environments in order), e.g. one group per benchmark level to train on all of them at
    once. The groups must have the same observation and action spaces."""

    def __init__(self, groups: Sequence[RoughTerrainSB3VecEnv]) -> None:
        if not groups:
            raise ValueError("ConcatVecEnv needs at least one group")
        first = groups[0]
        for g in groups[1:]:
            if g.observation_space != first.observation_space:
                raise ValueError("the groups' observation spaces differ (scan settings?)")
        self.groups = list(groups)
        self._bounds = np.cumsum([0] + [g.num_envs for g in groups])
        self.render_mode = first.render_mode
        super().__init__(int(self._bounds[-1]), first.observation_space, first.action_space)

    def _split(self, values: Any) -> list[Any]:
        return [values[a:b] for a, b in zip(self._bounds[:-1], self._bounds[1:], strict=True)]

    def reset(self) -> VecEnvObs:
        """Resets every group; seeds and options set on this env (``seed()``,
        ``set_options()``) go to the groups' rows, else the groups keep their own."""
        for g, seeds, options in zip(self.groups, self._split(self._seeds),
                                     self._split(self._options), strict=True):
            if any(s is not None for s in seeds):
                g._seeds = list(seeds)
            if any(options):
                g._options = list(options)
        obs = np.concatenate([g.reset() for g in self.groups])
        self.reset_infos = [info for g in self.groups for info in g.reset_infos]
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        """Hands each group its rows of the actions."""
        for g, a in zip(self.groups, self._split(np.asarray(actions)), strict=True):
            g.step_async(a)

    def step_wait(self) -> VecEnvStepReturn:
        """Steps every group (each on its own engine threads) and joins the results."""
        parts = [g.step_wait() for g in self.groups]
        return (np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts]),
                np.concatenate([p[2] for p in parts]), [i for p in parts for i in p[3]])

    def close(self) -> None:
        """Closes every group."""
        for g in self.groups:
            g.close()

    def _group_rows(self, indices: VecEnvIndices) -> list[tuple[int, int]]:
        return [(int(np.searchsorted(self._bounds, i, side="right") - 1), i)
                for i in self._get_indices(indices)]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """An attribute of each index's group."""
        return [getattr(self.groups[g].venv, attr_name) for g, _ in self._group_rows(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Sets an attribute of the groups holding the indices."""
        for g in {g for g, _ in self._group_rows(indices)}:
            setattr(self.groups[g].venv, attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **kwargs: Any
    ) -> list[Any]:
        """Calls a method of each index's group's vector environment."""
        return [getattr(self.groups[g].venv, method_name)(*method_args, **kwargs)
                for g, _ in self._group_rows(indices)]

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        """The sub-environments are not Gymnasium environments: never wrapped."""
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        """A frame per sub-environment."""
        return [f for g in self.groups for f in g.get_images()]


def make_sb3_concat_env(env_id: str, groups: Sequence[tuple[int, dict[str, Any]]],
                        seed: int | None = None, threads: int | None = None) -> VecEnv:
    """A :class:`ConcatVecEnv` of ``groups``: (number of sub-environments, keyword arguments
    as for ``gymnasium.make``) each; with ``seed``, sub-environment i of the whole starts from
    ``seed + i``."""
    envs = []
    start = 0
    for n, kwargs in groups:
        envs.append(make_sb3_vec_env(env_id, n, seed=None if seed is None else seed + start,
                                     threads=threads, **kwargs))
        start += n
    return ConcatVecEnv(envs)  # type: ignore[arg-type]


__all__ = ["ConcatVecEnv", "RoughTerrainSB3VecEnv", "make_sb3_concat_env", "make_sb3_vec_env"]
