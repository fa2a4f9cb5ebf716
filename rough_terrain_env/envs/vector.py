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

import itertools
import json
from collections.abc import Iterator, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from rough_terrain_env import _core
from rough_terrain_env.envs._config import END_REASON_TABLE, TASKS, episode_config, steps_for
from rough_terrain_env.envs.base import (
    END_REASONS,
    REWARD_TERMS,
    check_actions,
    check_seed,
    options_json,
)

if TYPE_CHECKING:
    from typing_extensions import Unpack

    from rough_terrain_env.envs._config import EnvKwargs

_FACTOR_NAMES: tuple[str, ...] = tuple(f["name"] for f in _core.thesis_factors())
_END_NAMES = np.array(END_REASONS, dtype=object)
_SUCCESS_BY_CODE = np.array([END_REASON_TABLE[name]["success"] for name in END_REASONS], np.bool_)
_DIVERGED = END_REASONS.index("diverged")
_DIVERGED_BYTE = bytes([_DIVERGED])
#: Rows of the status block that ``_core.VectorEnv.info_into`` fills, in its order.
STATUS_FIELDS: tuple[str, ...] = ("time", "distance", "heading_change", "peak_g", "path_error")
#: Rows of the sample block, in ``info_into``'s order (``terrain_seed`` is a separate uint64).
SAMPLE_FIELDS: tuple[str, ...] = (
    "speed",
    "obstacle_range",
    "obstacle_width",
    "obstacle_offset",
    "turn_direction",
)

_STATUS_KEYS = STATUS_FIELDS[:-1]  # path_error is masked by its own presence
_N_MASKS = len(REWARD_TERMS) + len(_STATUS_KEYS) + 3
_N_SAMPLE_MASKS = len(_FACTOR_NAMES) + len(SAMPLE_FIELDS) + 2


def _keys(names: Sequence[str]) -> tuple[tuple[str, str], ...]:
    return tuple((name, "_" + name) for name in names)


def _put(
    out: dict[str, Any],
    keys: tuple[tuple[str, str], ...],
    rows: NDArray[Any],
    masks: Iterator[NDArray[np.bool_]],
) -> None:
    """``out[name] = row`` and ``out["_" + name] = next(masks)`` for the (name, mask name)
    ``keys``, in Gymnasium's batching order (each key, then its mask)."""
    for (name, mask), row in zip(keys, rows, strict=True):
        out[name] = row
        out[mask] = next(masks)


_TERM_KEYS = _keys(REWARD_TERMS)
_STATUS_KEY_PAIRS = _keys(_STATUS_KEYS)
_FACTOR_KEYS = _keys(_FACTOR_NAMES)
#: The unmodelled-effect parameters by dotted name, in the core's registry order.
_EFFECT_NAMES: tuple[str, ...] = tuple(
    f"unmodelled.{e['name']}.{p['name']}" for e in _core.unmodelled_effects()["effects"]
    for p in e["params"])
_EFFECT_KEYS = _keys(_EFFECT_NAMES)
_SAMPLE_KEYS = _keys(SAMPLE_FIELDS)


class CoreBuffers:
    """The arrays the core writes into (one row, or column, per sub-environment)."""

    def __init__(self, num_envs: int, obs_dim: int) -> None:
        self.obs = np.zeros((num_envs, obs_dim), dtype=np.float32)
        self.reward = np.zeros(num_envs, dtype=np.float64)
        self.terminated = np.zeros(num_envs, dtype=np.bool_)
        self.truncated = np.zeros(num_envs, dtype=np.bool_)
        self.terms = np.zeros((num_envs, len(REWARD_TERMS)), dtype=np.float64)
        self.reset = np.zeros(num_envs, dtype=np.bool_)
        self.factors = np.zeros((num_envs, len(_FACTOR_NAMES)), dtype=np.float64)
        self.end = np.zeros(num_envs, dtype=np.uint8)
        self.status = np.zeros((len(STATUS_FIELDS), num_envs), dtype=np.float64)
        self.sample = np.zeros((len(SAMPLE_FIELDS), num_envs), dtype=np.float64)
        self.terrain_seed = np.zeros(num_envs, dtype=np.uint64)

    def args(self) -> tuple[NDArray[Any], ...]:
        """The step buffers in the core's argument order."""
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

    def info_args(self) -> tuple[NDArray[Any], ...]:
        """The buffers of ``_core.VectorEnv.info_into``."""
        return (self.status, self.sample, self.terrain_seed)


def seeds_for(seed: object, num_envs: int) -> list[int | None]:
    """Gymnasium's seeding of sub-environments: an int s gives s, s+1, ...; a sequence of
    ints or None is used as is; None leaves every stream as it is."""
    if seed is None:
        return [None] * num_envs
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, (bool, np.bool_)):
        base = check_seed(seed)
        assert base is not None
        if base + num_envs > 2**64:
            raise ValueError(
                f"seed {seed} + {num_envs - 1} (the last sub-environment's) exceeds 2**64 - 1"
            )
        return [base + i for i in range(num_envs)]
    if isinstance(seed, (str, bytes, Mapping)) or not isinstance(seed, (Sequence, np.ndarray)):
        raise TypeError(
            f"seed must be None, an int in [0, 2**64) or a sequence of {num_envs} ints/None, "
            f"got {type(seed).__name__} {seed!r}"
        )
    seeds = list(seed)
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
        render_mode: ``None`` or ``"rgb_array"`` (a tuple of frames, one per sub-environment,
            as Gymnasium's vector environments return).
        **kwargs: the single environment's arguments (``control_hz``, ``max_episode_steps``,
            ``randomization``, ``params``, ...; see
            :class:`~rough_terrain_env.envs.base.RoughTerrainEnv`).

    ``reset(seed, options)`` accepts ``options["reset_mask"]`` (bool array, N) to reset only
    some sub-environments; the other options are the single environment's.

    ``info`` has the schema ``SyncVectorEnv`` and ``AsyncVectorEnv`` give the same
    environments (Gymnasium's batching of the single environments' infos, with ``_key``
    masks): every key of the single environment's step info for every sub-environment, and
    ``sample`` for those that (auto)reset in this call.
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
        **kwargs: Unpack[EnvKwargs],
    ) -> None:
        task = TASKS.get(task, task)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        cfg, probe = episode_config(task, dict(kwargs))
        self._core = _core.VectorEnv(json.dumps(cfg), int(num_envs), threads)
        self.num_envs = self._core.num_envs
        self.task = task
        self.copy = copy
        self.render_mode = render_mode
        self.config: dict[str, Any] = json.loads(probe.config_json())
        low, high = probe.observation_bounds()
        self.observation_names: tuple[str, ...] = tuple(probe.observation_names())
        self.control_dt = float(probe.control_dt)
        self.max_episode_steps: int = steps_for(self.config["time_limit"], self.control_dt)
        self.single_observation_space = spaces.Box(low, high, dtype=np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.control_dt)}
        self._buf = CoreBuffers(self.num_envs, self._core.obs_dim)
        self._actions = np.zeros((self.num_envs, 2), dtype=np.float32)
        self._ever_reset = False
        self._all_true = np.ones(self.num_envs, np.bool_)
        self._all_true.flags.writeable = False
        self._renderers: list[Any] = [None] * self.num_envs
        self._trails: list[list[tuple[float, float]]] = [[] for _ in range(self.num_envs)]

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
        if options is not None and not isinstance(options, Mapping):
            raise TypeError(f"options must be a dict or None, got {type(options).__name__}")
        opts = dict(options or {})
        mask = opts.pop("reset_mask", None)
        if mask is not None:
            mask = np.asarray(mask)
            if mask.dtype != np.bool_ or mask.shape != (self.num_envs,):
                raise ValueError(
                    f"reset_mask must be a bool array of shape ({self.num_envs},), got "
                    f"{mask.dtype} {mask.shape}"
                )
        opts_json = options_json(opts)
        # np_random (unused by the engine) is seeded by an int seed only, as in Gymnasium.
        saved = (self._np_random, self._np_random_seed)
        try:
            if isinstance(seed, (int, np.integer)):
                super().reset(seed=int(seed))
            if not self._ever_reset and seed is None:
                # Never seeded: draw the streams from np_random (OS entropy), like gym.Env.
                base = int(self.np_random.integers(0, 2**62))
                seeds = [base + i for i in range(self.num_envs)]
            self._core.reset(seeds, opts_json, mask, *self._buf.args())
        except BaseException:
            self._np_random, self._np_random_seed = saved
            raise
        self._ever_reset = True
        everyone = mask is None or bool(mask.all())
        present = np.ones(self.num_envs, np.bool_) if mask is None else mask.copy()
        if self.render_mode is not None:
            self._new_episodes(present)
        info = self._info(present, everyone)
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
        a = check_actions(actions, (self.num_envs, 2), "actions")
        if not self._ever_reset:
            raise gym.error.ResetNeeded("call reset() before step()")
        np.copyto(self._actions, a)
        self._core.step(self._actions, *self._buf.args())
        b = self._buf
        if self.render_mode is not None:
            self._new_episodes(b.reset)
        info = self._info(np.ones(self.num_envs, np.bool_), True)
        if self.copy:
            return b.obs.copy(), b.reward.copy(), b.terminated.copy(), b.truncated.copy(), info
        return b.obs, b.reward, b.terminated, b.truncated, info

    def _info(self, present: NDArray[np.bool_], everyone: bool) -> dict[str, Any]:
        """The batched info of the sub-environments in ``present`` (see the class docs): the
        values and the masks are rows of a few fresh blocks, for speed."""
        b = self._buf
        if not present.any():
            return {}
        self._core.info_into(*b.info_args())
        # NumPy calls dominate here: as few as possible. The masks of keys every
        # sub-environment has are one read-only all-True array (nothing to allocate; one
        # cannot change another's), the others rows of one block.
        masks: Iterator[NDArray[np.bool_]]
        if everyone:
            masks = itertools.repeat(self._all_true)
        else:
            masks = iter(np.repeat(present[None], _N_MASKS, axis=0))
        ends = _END_NAMES.take(b.end)
        success = _SUCCESS_BY_CODE.take(b.end)
        if everyone:
            terms, status = b.terms.T.copy(), b.status[:-1].copy()
        else:
            terms = np.where(present, b.terms.T, 0.0)
            status = np.where(present, b.status[:-1], 0.0)
            ends[~present] = None
            success &= present
        reward_terms: dict[str, Any] = {}
        _put(reward_terms, _TERM_KEYS, terms, masks)
        info: dict[str, Any] = {"reward_terms": reward_terms, "_reward_terms": next(masks)}
        info["end_reason"] = ends
        info["_end_reason"] = next(masks)
        info["is_success"] = success
        info["_is_success"] = next(masks)
        _put(info, _STATUS_KEY_PAIRS, status, masks)
        path_error = b.status[-1]
        if not np.isnan(np.fmax.reduce(path_error)):  # one call when every entry is NaN
            has_path = ~np.isnan(path_error)
            has_path &= present
            if has_path.any():
                info["path_error"] = np.where(has_path, path_error, 0.0)
                info["_path_error"] = has_path
        if b.end.tobytes().find(_DIVERGED_BYTE) >= 0:
            diverged = present & (b.end == _DIVERGED)
            reasons = np.full(self.num_envs, None, dtype=object)
            for i in np.flatnonzero(diverged):
                st = self._core.status(int(i))
                reasons[i] = None if st is None else st["divergence"]
            if diverged.any():
                info["divergence"] = reasons
                info["_divergence"] = diverged
        if b.reset.tobytes().find(b"\x01") >= 0:
            fresh = b.reset & present
            if fresh.any():
                info["sample"] = self._sample_info(fresh)
                info["_sample"] = fresh
        return info

    def _sample_info(self, fresh: NDArray[np.bool_]) -> dict[str, Any]:
        """The batched ``sample`` of the sub-environments in ``fresh`` (those that reset)."""
        b = self._buf
        masks: Iterator[NDArray[np.bool_]]
        every = bool(fresh.all())
        if every:
            masks = itertools.repeat(self._all_true)
        else:
            masks = iter(np.repeat(fresh[None], _N_SAMPLE_MASKS, axis=0))
        if every:
            factors, rows, seeds = b.factors.T.copy(), b.sample.copy(), b.terrain_seed.copy()
        else:
            factors = np.where(fresh, b.factors.T, 0.0)
            rows = np.where(fresh, b.sample, 0.0)
            seeds = np.where(fresh, b.terrain_seed, np.uint64(0))
        factor_info: dict[str, Any] = {}
        _put(factor_info, _FACTOR_KEYS, factors, masks)
        sample: dict[str, Any] = {"factors": factor_info, "_factors": next(masks)}
        _put(sample, _SAMPLE_KEYS, rows, masks)
        sample["terrain_seed"] = seeds
        sample["_terrain_seed"] = next(masks)
        # The unmodelled-effect values: read per new episode (resets are rare next to steps).
        effects = np.zeros((len(_EFFECT_NAMES), self.num_envs))
        for i in np.flatnonzero(fresh):
            drawn = self._core.sample(int(i))
            if drawn is not None:
                effects[:, i] = [drawn["effects"][name] for name in _EFFECT_NAMES]
        effect_info: dict[str, Any] = {}
        for (name, mask), row in zip(_EFFECT_KEYS, effects, strict=True):
            effect_info[name] = row
            effect_info[mask] = fresh.copy()
        sample["effects"] = effect_info
        sample["_effects"] = fresh.copy()
        return sample

    def sample(self, i: int) -> dict[str, Any] | None:
        """What sub-environment i's current episode drew (factors, speed, obstacle, ...)."""
        result: dict[str, Any] | None = self._core.sample(i)
        return result

    def status(self, i: int) -> dict[str, Any] | None:
        """Running measures of sub-environment i's episode (time, distance, path_error, ...)."""
        result: dict[str, Any] | None = self._core.status(i)
        return result

    def _new_episodes(self, fresh: NDArray[np.bool_]) -> None:
        """Render bookkeeping after a call: new trails where an episode started, then every
        sub-environment's position."""
        for i in range(self.num_envs):
            if fresh[i]:
                self._trails[i] = []
                if self._renderers[i] is not None:
                    self._renderers[i].new_episode()
            state = self._core.render_state(i)
            if state is not None:
                self._trails[i].append((state["position"][0], state["position"][1]))

    def render(self) -> tuple[NDArray[np.uint8], ...] | None:  # type: ignore[override]
        """A frame per sub-environment (``render_mode="rgb_array"``), as a tuple like
        Gymnasium's vector environments."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        if not self._ever_reset:
            raise gym.error.ResetNeeded("call reset() before render()")
        frames = []
        for i in range(self.num_envs):
            state = self._core.render_state(i)
            if state is None:
                raise gym.error.ResetNeeded(f"sub-environment {i} was never reset")
            if self._renderers[i] is None:
                from rough_terrain_env.envs.rendering import Renderer

                self._renderers[i] = Renderer(self._heights_of(i))
            frames.append(self._renderers[i].frame(state, self._trails[i]))
        return tuple(frames)

    def _heights_of(self, i: int) -> Any:
        core = self._core
        return lambda x, y: core.terrain_heights(i, x, y)

    def close_extras(self, **kwargs: Any) -> None:
        """Releases the renderers (none if the constructor raised: Gymnasium 1.2's
        ``VectorEnv.__del__`` closes half-built environments too)."""
        renderers = getattr(self, "_renderers", [])
        for i, r in enumerate(renderers):
            if r is not None:
                r.close()
                renderers[i] = None


def __getattr__(name: str) -> Any:
    # The vector entry points ``<task>_vector_env`` (Gymnasium loads "module:attr" strings).
    task = name.removesuffix("_vector_env")
    if name.endswith("_vector_env") and task in TASKS.values():
        def entry(num_envs: int = 1, **kwargs: Any) -> RoughTerrainVectorEnv:
            return RoughTerrainVectorEnv(task, num_envs, **kwargs)

        entry.__name__ = entry.__qualname__ = name
        entry.__doc__ = f"``vector_entry_point`` of the {task} task."
        return entry
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
