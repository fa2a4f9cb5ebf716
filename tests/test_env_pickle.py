"""RoughTerrainEnv pickles and deep-copies with its exact state."""

from __future__ import annotations

import copy
import pickle

import gymnasium as gym
import numpy as np

import rough_terrain_env  # noqa: F401 (registers the IDs)


def _run(env: gym.Env, steps: int, seed: int) -> list[bytes]:
    """Seeded random actions; unseeded resets at episode ends; every result as bytes."""
    rng = np.random.default_rng(seed)
    out: list[bytes] = []
    for _ in range(steps):
        action = rng.uniform(-1.0, 1.0, 2).astype(np.float32)
        obs, reward, terminated, truncated, info = env.step(action)
        out += [obs.tobytes(), np.float64(reward).tobytes(), info["end_reason"].encode()]
        if terminated or truncated:
            obs, _ = env.reset()
            out.append(obs.tobytes())
    return out


def test_pickle_mid_episode_continues_with_the_same_bits() -> None:
    for env_id in ("RoughTerrain/Braking-v0", "RoughTerrain/Turning-v0"):
        env = gym.make(env_id, sensor_noise=True, time_limit=0.6).unwrapped
        env.reset(seed=4)
        _run(env, 9, seed=0)
        for clone in (pickle.loads(pickle.dumps(env)), copy.deepcopy(env)):
            assert _run(clone, 60, seed=1) == _run(copy.deepcopy(env), 60, seed=1)
        restored = pickle.loads(pickle.dumps(env))
        assert _run(restored, 60, seed=1) == _run(env, 60, seed=1), env_id


def test_an_env_never_reset_round_trips() -> None:
    env = gym.make("RoughTerrain/Bump-v0").unwrapped
    clone = pickle.loads(pickle.dumps(env))
    assert clone.config == env.config and clone._core.status() is None
    # (Unseeded, each would draw its first seed from OS entropy: no state to share yet.)
    a, _ = env.reset(seed=3)
    b, _ = clone.reset(seed=3)
    np.testing.assert_array_equal(a, b)
    assert _run(clone, 20, seed=2) == _run(env, 20, seed=2)
