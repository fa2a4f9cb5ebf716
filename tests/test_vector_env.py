"""The native vector environment: Gymnasium 1.x NEXT_STEP autoreset, bit equality with single
environments, partial resets, errors, the stable-baselines3 adapter and a short PPO run."""

from __future__ import annotations

import importlib.util

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import rough_terrain_env  # noqa: F401 (registers the IDs)
from rough_terrain_env import ParameterError
from rough_terrain_env.envs import ENV_IDS, normal_randomization
from rough_terrain_env.envs.base import REWARD_TERMS
from rough_terrain_env.envs.vector import RoughTerrainVectorEnv

HAS_SB3 = importlib.util.find_spec("stable_baselines3") is not None
KW = {"randomization": normal_randomization(0.2), "sensor_noise": True}


def _actions(n_steps: int, n_envs: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    a = rng.uniform(-1.2, 1.2, (n_steps, n_envs, 2)).astype(np.float32)
    a[..., 0] = 0.5 * a[..., 0] + 0.3
    return a


def _single_next_step(env_id: str, seed: int, actions: np.ndarray) -> tuple:
    """One single environment driven with Gymnasium's NEXT_STEP autoreset by hand."""
    env = gym.make(env_id, **KW).unwrapped
    obs, _ = env.reset(seed=seed)
    out_obs, out_r, out_f, out_terms = [obs], [], [], []
    pending = False
    for a in actions:
        if pending:
            obs, info = env.reset()
            r, term, trunc = 0.0, False, False
            terms = dict.fromkeys(REWARD_TERMS, 0.0)
        else:
            obs, r, term, trunc, info = env.step(a)
            terms = info["reward_terms"]
        pending = term or trunc
        out_obs.append(obs)
        out_r.append(r)
        out_f.append((term, trunc))
        out_terms.append([terms[k] for k in REWARD_TERMS])
    return np.array(out_obs), np.array(out_r), out_f, np.array(out_terms)


def test_make_vec_uses_the_native_engine() -> None:
    for env_id in ENV_IDS:
        venv = gym.make_vec(env_id, num_envs=3)
        assert isinstance(venv.unwrapped, RoughTerrainVectorEnv)
        assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
        assert venv.observation_space.shape == (3, 67)
        assert venv.action_space.shape == (3, 2)
        obs, info = venv.reset(seed=0)
        assert venv.observation_space.contains(obs)
        assert info["_sample"].all()
        venv.close()


@pytest.mark.parametrize(
    "env_id", ["RoughTerrain/Braking-v0", "RoughTerrain/Turning-v0", "RoughTerrain/Ditch-v0"]
)
@pytest.mark.parametrize("threads", [1, 2])
def test_vector_env_equals_single_envs_bit_for_bit(env_id: str, threads: int) -> None:
    n, steps, seed = 4, 250, 31
    actions = _actions(steps, n, 5)
    venv = gym.make_vec(env_id, num_envs=n, threads=threads, **KW)
    obs, _ = venv.reset(seed=seed)
    v_obs, v_r, v_f, v_terms = [obs], [], [], []
    for a in actions:
        obs, r, term, trunc, info = venv.step(a)
        v_obs.append(obs)
        v_r.append(r)
        v_f.append(np.stack([term, trunc], axis=1))
        v_terms.append(np.stack([info["reward_terms"][k] for k in REWARD_TERMS], axis=1))
    v_obs, v_r, v_f, v_terms = map(np.array, (v_obs, v_r, v_f, v_terms))
    ended = 0
    for i in range(n):
        s_obs, s_r, s_f, s_terms = _single_next_step(env_id, seed + i, actions[:, i])
        assert np.array_equal(v_obs[:, i].view(np.uint32), s_obs.view(np.uint32)), i
        assert np.array_equal(v_r[:, i].view(np.uint64), s_r.astype(np.float64).view(np.uint64))
        assert [tuple(f) for f in v_f[:, i]] == s_f
        assert np.array_equal(v_terms[:, i], s_terms)
        ended += sum(t or u for t, u in s_f)
    assert ended > 0, "no episode ended: the autoreset was not exercised"


def test_next_step_autoreset_semantics() -> None:
    venv = RoughTerrainVectorEnv("braking", 2, terrain={"ground": "flat"})
    venv.reset(seed=0, options={"obstacle_range": 2.0, "obstacle_offset": 0.0, "speed": 4.0})
    full = np.array([[1.0, 0.0], [1.0, 0.0]], np.float32)
    for _ in range(200):
        obs, r, term, trunc, info = venv.step(full)
        if term.any():
            break
    assert term.all() and (info["end_reason"] == "collision").all()
    assert "_sample" not in info
    final = obs.copy()
    # The next step ignores the action and resets: reward 0, flags False, a new sample.
    obs, r, term, trunc, info = venv.step(full)
    assert (r == 0).all() and not term.any() and not trunc.any()
    assert info["_sample"].all() and (info["end_reason"] == "running").all()
    assert not np.array_equal(obs, final)
    assert (obs[:, 20] > 1.0).all()  # a fresh obstacle range
    obs, r, term, trunc, info = venv.step(full)
    assert (r != 0).all() and "_sample" not in info


def test_reset_mask_resets_only_the_selected_sub_environments() -> None:
    venv = RoughTerrainVectorEnv("bump", 3)
    venv.reset(seed=10)
    for _ in range(3):
        obs, *_ = venv.step(np.full((3, 2), 0.4, np.float32))
    obs2, info = venv.reset(seed=[None, 50, None], options={"reset_mask": [False, True, False]})
    assert info["_sample"].tolist() == [False, True, False]
    assert np.array_equal(obs2[[0, 2]], obs[[0, 2]])
    single = gym.make("RoughTerrain/Bump-v0").unwrapped
    first, _ = single.reset(seed=50)
    assert np.array_equal(obs2[1], first)
    with pytest.raises(ValueError, match="reset_mask"):
        venv.reset(options={"reset_mask": [True]})


def test_vector_env_rejects_bad_actions_and_seeds() -> None:
    venv = RoughTerrainVectorEnv("ramp", 2)
    with pytest.raises(gym.error.ResetNeeded):
        venv.step(np.zeros((2, 2), np.float32))
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((2, 3), np.float32))
    bad = np.zeros((2, 2), np.float32)
    bad[1, 0] = np.nan
    with pytest.raises(ParameterError, match=r"actions\[1, 0\]"):
        venv.step(bad)
    with pytest.raises(ValueError, match="seeds"):
        venv.reset(seed=[1, 2, 3])
    with pytest.raises(ValueError, match="seed"):
        venv.reset(seed=-5)


def test_vector_info_reports_divergence_with_a_reason() -> None:
    # A tire 10**5 times too stiff for a 4 ms step diverges within the first control step.
    venv = RoughTerrainVectorEnv(
        "bump",
        2,
        physics_dt=0.004,
        params={"tire.stiffness": 6.0e8},
        config={"settle_time": 0.0},
    )
    venv.reset(seed=0)
    obs, r, term, trunc, info = venv.step(np.full((2, 2), 0.5, np.float32))
    assert trunc.all() and not term.any()
    assert info["_divergence"].all() and "diverged" in info["divergence"][0]
    assert np.isfinite(obs).all() and np.isfinite(r).all()


def test_copy_false_returns_the_buffers() -> None:
    venv = RoughTerrainVectorEnv("bump", 2, copy=False)
    obs, _ = venv.reset(seed=0)
    obs2, *_ = venv.step(np.zeros((2, 2), np.float32))
    assert obs2 is obs is venv.buffers.obs


def test_vector_render_is_headless() -> None:
    venv = RoughTerrainVectorEnv("braking", 2, render_mode="rgb_array")
    venv.reset(seed=0)
    venv.step(np.full((2, 2), 0.3, np.float32))
    frames = venv.render()
    # One frame per sub-environment, as Gymnasium's VectorEnv.render returns.
    assert isinstance(frames, tuple) and len(frames) == 2
    for frame in frames:
        assert frame.shape == (480, 640, 3) and frame.dtype == np.uint8
    assert not np.array_equal(frames[0], frames[1])
    venv.close()


@pytest.mark.skipif(not HAS_SB3, reason="stable-baselines3 is not installed (pip install .[train])")
def test_sb3_adapter_resets_in_the_same_step_like_dummy_vec_env() -> None:
    # Reference: single environments reset by hand in the step that finished them, which is
    # what SB3's DummyVecEnv does (terminal_observation, TimeLimit.truncated).
    from rough_terrain_env.envs.sb3 import make_sb3_vec_env

    n, steps, seed = 3, 300, 4
    actions = _actions(steps, n, 2)
    env = make_sb3_vec_env("RoughTerrain/Braking-v0", n, seed=seed, time_limit=1.0, **KW)
    obs = env.reset()
    singles = [
        gym.make("RoughTerrain/Braking-v0", time_limit=1.0, **KW).unwrapped for _ in range(n)
    ]
    ref = np.stack([e.reset(seed=seed + i)[0] for i, e in enumerate(singles)])
    assert np.array_equal(obs, ref)
    ends = {"terminated": 0, "truncated": 0}
    for a in actions:
        env.step_async(a)
        obs, rew, dones, infos = env.step_wait()
        assert rew.dtype == np.float32
        for i, e in enumerate(singles):
            o, r, term, trunc, info = e.step(a[i])
            assert np.float32(r) == rew[i]
            assert dones[i] == (term or trunc)
            assert infos[i]["reward_terms"] == info["reward_terms"]
            if term or trunc:
                assert np.array_equal(infos[i]["terminal_observation"], o)
                assert infos[i]["TimeLimit.truncated"] == (trunc and not term)
                ends["truncated" if trunc else "terminated"] += 1
                o, reset_info = e.reset()
                assert infos[i]["episode_sample"] == reset_info["sample"]
            assert np.array_equal(obs[i], o)
    assert ends["terminated"] > 0 and ends["truncated"] > 0, ends
    env.close()


@pytest.mark.skipif(not HAS_SB3, reason="stable-baselines3 is not installed (pip install .[train])")
def test_sb3_vec_env_check_and_short_ppo_run() -> None:
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from rough_terrain_env.envs.sb3 import make_sb3_vec_env

    torch.set_num_threads(1)
    env = VecNormalize(make_sb3_vec_env("RoughTerrain/Braking-v0", 8, seed=0))
    model = PPO("MlpPolicy", env, n_steps=32, batch_size=64, n_epochs=2, seed=0, device="cpu")
    model.learn(total_timesteps=512)
    obs = env.reset()
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (8, 2) and np.all(np.abs(action) <= 1.0)
    env.close()
