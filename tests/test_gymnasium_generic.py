"""Gymnasium's generic environment, spec, vector and wrapper checks (those its own test suite
runs on its registered environments: ``tests/envs/test_envs.py``, ``tests/envs/registration``,
``tests/vector``, ``tests/wrappers``), run on every one of our IDs through the utilities the
gymnasium package ships (``gymnasium.utils.env_checker``, ``gymnasium.utils.env_match``,
``gymnasium.utils.passive_env_checker``). Every warning is an error."""

from __future__ import annotations

import importlib.util
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.registration import EnvSpec
from gymnasium.utils.env_checker import check_env, data_equivalence
from gymnasium.utils.env_match import check_environments_match
from gymnasium.utils.passive_env_checker import env_render_passive_checker
from gymnasium.vector import AutoresetMode

import rough_terrain_env  # noqa: F401 (registers the IDs)
from rough_terrain_env.envs import ENV_IDS

HAS_MOVIEPY = importlib.util.find_spec("moviepy") is not None
SEED = 0




@pytest.fixture(autouse=True)
def warnings_are_errors():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        yield


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_all_env_api(env_id: str) -> None:
    env = gym.spec(env_id).make().unwrapped
    check_env(env, skip_render_check=True)
    env.close()
    env = gym.make(env_id, render_mode="rgb_array").unwrapped
    check_env(env)
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_all_env_passive_env_checker(env_id: str) -> None:
    env = gym.make(env_id)
    assert isinstance(env.env, gym.wrappers.PassiveEnvChecker)
    env.reset()
    env.step(env.action_space.sample())
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_env_determinism_rollout(env_id: str) -> None:
    spec = gym.spec(env_id)
    env_1 = spec.make(disable_env_checker=True)
    env_2 = spec.make(disable_env_checker=True)
    obs_1, info_1 = env_1.reset(seed=SEED)
    obs_2, info_2 = env_2.reset(seed=SEED)
    assert data_equivalence(obs_1, obs_2, exact=True)
    assert data_equivalence(info_1, info_2, exact=True)
    env_1.action_space.seed(SEED)
    for time_step in range(300):
        action = env_1.action_space.sample()
        obs_1, rew_1, terminated_1, truncated_1, info_1 = env_1.step(action)
        obs_2, rew_2, terminated_2, truncated_2, info_2 = env_2.step(action)
        assert data_equivalence(obs_1, obs_2, exact=True), time_step
        assert env_1.observation_space.contains(obs_1)
        assert rew_1 == rew_2, time_step
        assert terminated_1 == terminated_2 and truncated_1 == truncated_2, time_step
        assert data_equivalence(info_1, info_2, exact=True), time_step
        if terminated_1 or truncated_1:
            env_1.reset(seed=SEED)
            env_2.reset(seed=SEED)
    env_1.close()
    env_2.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_environments_match(env_id: str) -> None:
    check_environments_match(gym.make(env_id), gym.make(env_id), num_steps=200, seed=SEED)
    # Renders too (a few steps: a frame costs tens of milliseconds).
    check_environments_match(
        gym.make(env_id, render_mode="rgb_array"),
        gym.make(env_id, render_mode="rgb_array"),
        num_steps=2,
        seed=SEED,
    )


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_pickle_env(env_id: str) -> None:
    env = gym.make(env_id)
    action = env.action_space.sample()
    env_reset = env.reset(seed=123)
    env_step = env.step(action)
    pickled_env = pickle.loads(pickle.dumps(env))
    pickle_reset = pickled_env.reset(seed=123)
    pickle_step = pickled_env.step(action)
    assert data_equivalence(env_reset, pickle_reset)
    assert data_equivalence(env_step, pickle_step)
    env.close()
    pickled_env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_render_modes(env_id: str) -> None:
    modes = gym.make(env_id).metadata["render_modes"]
    assert modes == ["rgb_array"]
    for mode in modes:
        env = gym.make(env_id, render_mode=mode)
        env.reset(seed=SEED)
        frame = env_render_passive_checker(env.unwrapped)
        assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
        env.close()
    # Gymnasium's collection of a mode's frames (make applies RenderCollection).
    env = gym.make(env_id, render_mode="rgb_array_list")
    assert isinstance(env, gym.wrappers.RenderCollection)
    env.reset(seed=SEED)
    env.step(env.action_space.sample())
    frames = env.render()
    assert len(frames) == 2 and all(f.shape == frames[0].shape for f in frames)
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_spec_round_trip(env_id: str) -> None:
    # tests/envs/registration/test_env_spec.py::test_full_integration on our IDs.
    env = gym.make(env_id, render_mode="rgb_array", time_limit=2.0)
    env = gym.wrappers.TimeAwareObservation(env)
    env = gym.wrappers.NormalizeReward(env, gamma=0.8)
    env_spec = env.spec
    assert isinstance(env_spec, EnvSpec) and len(env_spec.additional_wrappers) == 2
    assert env_spec.max_episode_steps == env.unwrapped.max_episode_steps
    recreated_spec = EnvSpec.from_json(env_spec.to_json())
    assert recreated_spec == env_spec
    recreated = gym.make(recreated_spec)
    assert recreated.render_mode == "rgb_array"
    assert isinstance(recreated, gym.wrappers.NormalizeReward) and recreated.gamma == 0.8
    assert isinstance(recreated.env, gym.wrappers.TimeAwareObservation)
    assert type(recreated.unwrapped) is type(env.unwrapped)
    assert recreated.unwrapped.max_episode_steps == env.unwrapped.max_episode_steps
    assert data_equivalence(env.reset(seed=42), recreated.reset(seed=42))
    action = env.action_space.sample()
    assert data_equivalence(env.step(action), recreated.step(action))
    assert data_equivalence(env.render(), recreated.render())
    env.close()
    recreated.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_make_vec_in_every_mode(env_id: str) -> None:
    # tests/vector/test_vector_env.py::test_vector_env_equal, across the three modes.
    n = 3
    envs = [gym.make_vec(env_id, num_envs=n, vectorization_mode=m)
            for m in ("vector_entry_point", "sync", "async")]
    base = envs[0]
    try:
        for other in envs:
            assert other.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
            assert other.num_envs == n
            assert other.observation_space == base.observation_space
            assert other.single_observation_space == base.single_observation_space
            assert other.action_space == base.action_space
            assert other.single_action_space == base.single_action_space
        resets = [e.reset(seed=SEED) for e in envs]
        for obs, info in resets[1:]:
            assert np.all(obs == resets[0][0]) and data_equivalence(info, resets[0][1])
        base.action_space.seed(SEED)
        for _ in range(150):
            actions = base.action_space.sample()
            assert actions in base.action_space
            steps = [e.step(actions) for e in envs]
            for other in steps[1:]:
                for k in range(4):
                    assert np.all(other[k] == steps[0][k])
                assert data_equivalence(other[4], steps[0][4])
            assert steps[0][0] in base.observation_space
    finally:
        for e in envs:
            e.close()


def test_native_partial_reset() -> None:
    # tests/vector/test_vector_env.py::test_partial_reset on the native engine.
    envs = gym.make_vec("RoughTerrain/Braking-v0", num_envs=3)
    reset_obs, _ = envs.reset(seed=[0, 1, 2])
    envs.action_space.seed(123)
    envs.step(envs.action_space.sample())
    envs.step(envs.action_space.sample())
    step_obs, *_ = envs.step(envs.action_space.sample())
    reset_mask_obs, _ = envs.reset(
        seed=[0, 1, 0], options={"reset_mask": np.array([True, True, False])}
    )
    assert np.all(reset_mask_obs[:2] == reset_obs[:2])
    assert np.all(reset_mask_obs[2] == step_obs[2])
    envs.close()


WRAPPERS = {
    "RecordEpisodeStatistics": lambda e: gym.wrappers.RecordEpisodeStatistics(e),
    "TimeAwareObservation": lambda e: gym.wrappers.TimeAwareObservation(e),
    "NormalizeObservation": lambda e: gym.wrappers.NormalizeObservation(e),
    "NormalizeReward": lambda e: gym.wrappers.NormalizeReward(e),
    "FlattenObservation": lambda e: gym.wrappers.FlattenObservation(e),
    "ClipAction": lambda e: gym.wrappers.ClipAction(e),
    "RescaleAction": lambda e: gym.wrappers.RescaleAction(e, np.float32(0.0), np.float32(1.0)),
    "FrameStackObservation": lambda e: gym.wrappers.FrameStackObservation(e, 3),
    "StickyAction": lambda e: gym.wrappers.StickyAction(e, 0.2),
}


@pytest.mark.parametrize("wrapper", list(WRAPPERS))
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_wrappers_users_apply(env_id: str, wrapper: str) -> None:
    env = WRAPPERS[wrapper](gym.make(env_id, time_limit=0.5))
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=SEED)
    env.action_space.seed(SEED)
    assert obs in env.observation_space
    ends = 0
    for _ in range(60):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert obs in env.observation_space and np.isfinite(reward)
        if terminated or truncated:
            ends += 1
            if wrapper == "RecordEpisodeStatistics":
                assert info["episode"]["l"] <= env.unwrapped.max_episode_steps
            obs, _ = env.reset()
    assert ends >= 1
    if wrapper == "TimeAwareObservation":
        assert env.observation_space.shape[0] == gym.make(env_id).observation_space.shape[0] + 1
    env.close()


@pytest.mark.skipif(not HAS_MOVIEPY, reason="moviepy is not installed (RecordVideo needs it)")
@pytest.mark.filterwarnings("ignore::DeprecationWarning")
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_record_video(env_id: str, tmp_path) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # moviepy's own deprecations
        env = gym.wrappers.RecordVideo(
            gym.make(env_id, render_mode="rgb_array", time_limit=0.1),
            video_folder=str(tmp_path),
            disable_logger=True,
        )
        env.reset(seed=SEED)
        env.action_space.seed(SEED)
        while True:
            *_, terminated, truncated, _ = env.step(env.action_space.sample())
            if terminated or truncated:
                break
        env.close()
    assert len(list(tmp_path.glob("*.mp4"))) == 1


VECTOR_WRAPPERS = {
    "RecordEpisodeStatistics": lambda e: gym.wrappers.vector.RecordEpisodeStatistics(e),
    "NormalizeObservation": lambda e: gym.wrappers.vector.NormalizeObservation(e),
    "NormalizeReward": lambda e: gym.wrappers.vector.NormalizeReward(e),
    "ClipAction": lambda e: gym.wrappers.vector.ClipAction(e),
    "DictInfoToList": lambda e: gym.wrappers.vector.DictInfoToList(e),
}


@pytest.mark.parametrize("wrapper", list(VECTOR_WRAPPERS))
def test_vector_wrappers_on_the_native_env(wrapper: str) -> None:
    envs = VECTOR_WRAPPERS[wrapper](
        gym.make_vec("RoughTerrain/Bump-v0", num_envs=3, time_limit=0.3)
    )
    obs, info = envs.reset(seed=SEED)
    envs.action_space.seed(SEED)
    ends = 0
    for _ in range(40):
        obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
        assert np.isfinite(obs).all() and np.isfinite(reward).all()
        ends += int((terminated | truncated).sum())
        if wrapper == "RecordEpisodeStatistics" and "episode" in info:
            assert (info["episode"]["l"][info["_episode"]] <= 15).all()
        if wrapper == "DictInfoToList":
            assert isinstance(info, list) and len(info) == 3
            assert all(isinstance(i["end_reason"], str) for i in info)
    assert ends >= 3
    envs.close()
