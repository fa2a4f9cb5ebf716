"""The Gymnasium environments: API checks, seeding, options, errors, randomisation, rendering."""

from __future__ import annotations

import importlib.util
import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import rough_terrain_env  # noqa: F401 (registers the IDs)
from rough_terrain_env import ParameterError, Params, ParseError
from rough_terrain_env.envs import (
    ENV_IDS,
    UNCERTAINTY_LEVELS,
    normal_randomization,
    thesis_factors,
    uniform_randomization,
)
from rough_terrain_env.envs.base import REWARD_TERMS

HAS_SB3 = importlib.util.find_spec("stable_baselines3") is not None
HAS_MOVIEPY = importlib.util.find_spec("moviepy") is not None


def _rollout(env: gym.Env, seed: int, steps: int, action_seed: int) -> tuple:
    """Bits of a seeded rollout with resets at episode ends (continuing the stream)."""
    rng = np.random.default_rng(action_seed)
    obs, _ = env.reset(seed=seed)
    obs_bits = [obs.view(np.uint32).copy()]
    rewards, flags = [], []
    for _ in range(steps):
        a = rng.uniform(-1.0, 1.0, 2).astype(np.float32)
        a[0] = 0.5 * a[0] + 0.3
        obs, r, term, trunc, _ = env.step(a)
        obs_bits.append(obs.view(np.uint32).copy())
        rewards.append(np.float64(r).view(np.uint64))
        flags.append((term, trunc))
        if term or trunc:
            obs, _ = env.reset()
            obs_bits.append(obs.view(np.uint32).copy())
    return np.concatenate(obs_bits), np.array(rewards), flags


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_gymnasium_check_env(env_id: str) -> None:
    env = gym.make(env_id)
    check_env(env.unwrapped)
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_gymnasium_check_env_randomised_and_noisy(env_id: str) -> None:
    env = gym.make(env_id, randomization=normal_randomization(0.2), sensor_noise=True)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


@pytest.mark.skipif(not HAS_SB3, reason="stable-baselines3 is not installed (pip install .[train])")
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_sb3_check_env(env_id: str) -> None:
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make(env_id)
    sb3_check_env(env.unwrapped, warn=True)
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_seeded_rollout_is_bit_identical_and_seed_dependent(env_id: str) -> None:
    kwargs = {"randomization": normal_randomization(0.1), "sensor_noise": True}
    a = _rollout(gym.make(env_id, **kwargs), 123, 1000, 7)
    b = _rollout(gym.make(env_id, **kwargs), 123, 1000, 7)
    assert np.array_equal(a[0], b[0])
    assert np.array_equal(a[1], b[1])
    assert a[2] == b[2]
    # Episodes ended and restarted within the 1000 steps.
    assert any(t or u for t, u in a[2])
    c = _rollout(gym.make(env_id, **kwargs), 124, 1000, 7)
    n = min(len(a[0]), len(c[0]))
    assert not np.array_equal(a[0][:n], c[0][:n])


def test_observation_and_action_spaces() -> None:
    env = gym.make("RoughTerrain/Braking-v0")
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    obs_space = env.observation_space
    assert obs_space.shape == (67,) and obs_space.dtype == np.float32
    names = env.unwrapped.observation_names
    assert names[:3] == ("vel_x", "vel_y", "vel_z") and names[20] == "obstacle_range"
    assert names[-1] == "scan_7_4"
    # The accelerometer's +-4 g (Table A.6).
    assert obs_space.high[names.index("accel_z")] == np.float32(4 * 9.81)
    obs, _ = env.reset(seed=0)
    assert obs_space.contains(obs)
    small = gym.make("RoughTerrain/Braking-v0", scan={"rows": 3, "cols": 2})
    assert small.observation_space.shape == (27 + 6,)
    none = gym.make("RoughTerrain/Braking-v0", scan={"rows": 0, "cols": 0})
    assert none.observation_space.shape == (27,)
    fast = gym.make("RoughTerrain/Braking-v0", control_hz=100)
    assert fast.unwrapped.control_dt == pytest.approx(0.01)
    assert fast.metadata["render_fps"] == 100


def test_info_carries_reward_terms_and_the_episode_sample() -> None:
    env = gym.make("RoughTerrain/Braking-v0", randomization=normal_randomization(0.2))
    obs, info = env.reset(seed=3)
    sample = info["sample"]
    names = [f["name"] for f in thesis_factors()]
    assert list(sample["factors"]) == names
    assert 3.0 <= sample["speed"] <= 5.0
    assert 2.0 <= sample["obstacle_range"] <= 6.0
    assert set(info["reward_terms"]) == set(REWARD_TERMS)
    assert info["end_reason"] == "running" and not info["is_success"]
    total = 0.0
    while True:
        obs, r, term, trunc, info = env.step(np.array([0.4, 0.0], np.float32))
        assert math.isclose(sum(info["reward_terms"].values()), r, rel_tol=0, abs_tol=1e-12)
        total += r
        if term or trunc:
            break
    assert info["end_reason"] in {"collision", "stopped", "avoided", "time_limit", "spin"}
    assert info["is_success"] == (info["end_reason"] in {"stopped", "avoided"})
    if info["end_reason"] == "collision":
        assert info["reward_terms"]["failure"] == -10.0
    assert "path_error" not in info
    turning = gym.make("RoughTerrain/Turning-v0")
    turning.reset(seed=0)
    _, _, _, _, info = turning.step(np.zeros(2, np.float32))
    assert info["path_error"] > 0.0


def test_options_pin_speed_roughness_factors_and_parameters() -> None:
    env = gym.make("RoughTerrain/Braking-v0", randomization=normal_randomization(0.3))
    _, base = env.reset(seed=11)
    options = {
        "speed": 3.3,
        "roughness": 2.2,
        "factors": {"ground_friction": 0.7},
        "params": {"suspension.stiffness": 640.0},
        "obstacle_range": 4.0,
    }
    obs, info = env.reset(seed=11, options=options)
    s = info["sample"]
    assert s["speed"] == 3.3 and s["obstacle_range"] == 4.0
    assert s["factors"]["terrain_roughness"] == 2.2
    assert s["factors"]["ground_friction"] == 0.7
    # The other draws are those of the unpinned reset with the same seed.
    assert s["factors"]["body_mass"] == base["sample"]["factors"]["body_mass"]
    assert s["obstacle_width"] == base["sample"]["obstacle_width"]
    # The approach speed shows in the observation (forward velocity after settling).
    assert abs(obs[0] - 3.3) < 0.2


def test_bad_options_and_arguments_raise_clear_errors() -> None:
    env = gym.make("RoughTerrain/Bump-v0")
    with pytest.raises(ParseError, match="sped"):
        env.reset(seed=0, options={"sped": 3.0})
    with pytest.raises(ParameterError, match="options.speed"):
        env.reset(seed=0, options={"speed": -1.0})
    with pytest.raises(ParameterError, match="options.roughness"):
        env.reset(seed=0, options={"roughness": 3.5})
    with pytest.raises(ParameterError, match="friction"):
        env.reset(seed=0, options={"factors": {"friction": 0.5}})
    with pytest.raises(ParameterError, match="body.mass"):
        env.reset(seed=0, options={"params": {"body.mass": -2.0}})
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=-1)
    with pytest.raises(ParseError, match="contol_hz"):
        gym.make("RoughTerrain/Bump-v0", config={"contol_hz": 50})
    with pytest.raises(ParameterError, match="control_hz"):
        gym.make("RoughTerrain/Bump-v0", control_hz=30)
    with pytest.raises(ParameterError, match="uncertainty"):
        gym.make("RoughTerrain/Bump-v0", randomization=normal_randomization(1.5))
    with pytest.raises(ParameterError, match="factor"):
        gym.make("RoughTerrain/Bump-v0", randomization=normal_randomization(0.1, ["mass"]))
    from rough_terrain_env.envs.obstacle import BumpEnv

    with pytest.raises(ValueError, match="render_mode"):
        BumpEnv(render_mode="ansi")


def test_bad_actions_raise_and_out_of_range_actions_are_clipped() -> None:
    env = gym.make("RoughTerrain/Turning-v0").unwrapped
    env.reset(seed=0)
    # The core checks the values (the one check of actions), so the error is its own.
    with pytest.raises(ParameterError, match=r"action\[0\]"):
        env.step(np.array([np.nan, 0.0], np.float32))
    with pytest.raises(ParameterError, match=r"action\[1\]"):
        env.step(np.array([0.0, np.inf], np.float32))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(3, np.float32))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros((1, 2), np.float32))
    # Clipping: an action beyond the box gives the bits of the clipped action.
    a, _ = env.reset(seed=5)
    o1, r1, *_ = env.step(np.array([4.0, -7.0], np.float32))
    env.reset(seed=5)
    o2, r2, *_ = env.step(np.array([1.0, -1.0], np.float32))
    assert np.array_equal(o1.view(np.uint32), o2.view(np.uint32)) and r1 == r2
    # Lists work too.
    env.step([0.2, 0.1])


def test_step_after_the_end_needs_a_reset() -> None:
    env = gym.make("RoughTerrain/Braking-v0", terrain={"ground": "flat"}).unwrapped
    env.reset(seed=0, options={"obstacle_range": 2.0, "obstacle_offset": 0.0, "speed": 4.0})
    while True:
        *_, term, trunc, info = env.step(np.array([1.0, 0.0], np.float32))
        if term or trunc:
            break
    assert info["end_reason"] == "collision"
    with pytest.raises(ParameterError, match="reset"):
        env.step(np.zeros(2, np.float32))


@pytest.mark.parametrize("u", [0.05, 0.3])
def test_normal_randomisation_has_the_thesis_spread(u: float) -> None:
    # sigma = u mean / 3 (eq. 4.11) for every factor; D truncated to (2, 3).
    env = gym.make("RoughTerrain/Bump-v0", randomization=normal_randomization(u)).unwrapped
    n = 400
    draws = {f["name"]: [] for f in thesis_factors()}
    for seed in range(n):
        env._core.reset(np.empty(env.observation_space.shape, np.float32), seed, None)
        for k, v in env._core.sample()["factors"].items():
            draws[k].append(v)
    nominal = {
        "body_mass": 2.31,
        "wheel_mass": 0.196,
        "tire_stiffness": 6000.0,
        "tire_damping": 18.0,
        "suspension_stiffness": 500.0,
        "ground_friction": 1.0,
        "terrain_roughness": 2.5,
    }
    for name, xs in draws.items():
        x = np.asarray(xs)
        mean = nominal.get(name, 1.0)
        sigma = u * mean / 3
        assert abs(x.mean() - mean) < 4 * sigma / math.sqrt(n), name
        assert abs(x.std(ddof=1) / sigma - 1) < 0.2, name
    d = np.asarray(draws["terrain_roughness"])
    assert d.min() > 2.0 and d.max() < 3.0
    assert UNCERTAINTY_LEVELS == (0.02, 0.05, 0.1, 0.2, 0.3, 0.5)


def test_uniform_randomisation_and_fixed_terrain() -> None:
    env = gym.make(
        "RoughTerrain/Braking-v0",
        randomization=uniform_randomization(factors=["ground_friction"], fixed_terrain_seed=9),
    ).unwrapped
    mus, seeds = [], set()
    for seed in range(200):
        _, info = env.reset(seed=seed)
        mus.append(info["sample"]["factors"]["ground_friction"])
        seeds.add(info["sample"]["terrain_seed"])
        assert info["sample"]["factors"]["body_mass"] == 2.31
    mus = np.asarray(mus)
    assert mus.min() >= 0.9 and mus.max() < 1.1 and mus.std() > 0.05
    assert seeds == {9}


def test_params_argument_sets_the_base_robot() -> None:
    env = gym.make("RoughTerrain/Bump-v0", params={"tire.friction": 0.8}).unwrapped
    assert env.config["params"]["tire"]["friction"] == 0.8
    p = Params.defaults().with_overrides({"body.mass": 2.5})
    env = gym.make("RoughTerrain/Bump-v0", params=p).unwrapped
    _, info = env.reset(seed=0)
    assert info["sample"]["factors"]["body_mass"] == 2.5


def test_factor_table_is_table_4_1() -> None:
    table = thesis_factors()
    assert [f["symbol"] for f in table] == [
        "M_v",
        "I_v",
        "CG_v",
        "M_t",
        "I_t",
        "K_t",
        "B_t",
        "K_v",
        "B_v",
        "mu",
        "D",
    ]
    by_name = {f["name"]: f for f in table}
    assert by_name["body_cg"]["kind"] == "scale"
    assert by_name["suspension_damping"]["paths"] == [
        "suspension.damping_linear",
        "suspension.damping_quadratic",
    ]
    assert by_name["ground_friction"]["paths"] == ["tire.friction"]


def test_rgb_array_render_is_headless() -> None:
    env = gym.make("RoughTerrain/Turning-v0", render_mode="rgb_array")
    env.reset(seed=1)
    first = env.render()
    for _ in range(10):
        env.step(np.array([0.45, 0.5], np.float32))
    frame = env.render()
    assert frame.shape == (480, 640, 3) and frame.dtype == np.uint8
    assert frame.std() > 10
    assert not np.array_equal(first, frame)
    env.close()


@pytest.mark.skipif(not HAS_MOVIEPY, reason="moviepy is not installed (RecordVideo needs it)")
@pytest.mark.filterwarnings("ignore::DeprecationWarning")
@pytest.mark.filterwarnings("ignore::UserWarning")
def test_record_video_writes_an_episode(tmp_path) -> None:
    from gymnasium.wrappers import RecordVideo

    env = RecordVideo(
        gym.make("RoughTerrain/Bump-v0", render_mode="rgb_array"),
        video_folder=str(tmp_path),
        episode_trigger=lambda e: e == 0,
        disable_logger=True,
    )
    env.reset(seed=0)
    while True:
        *_, term, trunc, _ = env.step(np.array([0.5, 0.0], np.float32))
        if term or trunc:
            break
    env.close()
    videos = list(tmp_path.glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000


def test_validation_obstacle_on_fractal_ground() -> None:
    # The bump 2.4 m ahead of the front wheels is beyond the scan's reach (1.6 m ahead of the
    # CG): on flat ground the scan reads 0, on fractal ground it sees the roughness.
    far = {"obstacle_range": 2.4}
    flat = gym.make("RoughTerrain/Bump-v0").unwrapped
    obs, _ = flat.reset(seed=3, options=far)
    assert np.abs(obs[27:]).max() == 0.0
    env = gym.make("RoughTerrain/Bump-v0", terrain={"ground": "fractal"}).unwrapped
    obs, _ = env.reset(seed=3, options=far)
    assert np.abs(obs[27:]).max() > 1e-4
    while True:
        *_, term, trunc, info = env.step(np.array([0.45, 0.0], np.float32))
        if term or trunc:
            break
    assert info["end_reason"] in {"cleared", "chassis_strike", "rollover", "stuck", "spin"}


def test_divergence_truncates_with_the_reason_in_info() -> None:
    # A tire 10**5 times too stiff for a 4 ms step: the integrator blows up within the first
    # control step.
    env = gym.make(
        "RoughTerrain/Bump-v0",
        physics_dt=0.004,
        params={"tire.stiffness": 6.0e8},
        config={"settle_time": 0.0},
    )
    obs, _ = env.reset(seed=0)
    obs, r, term, trunc, info = env.step(np.array([0.5, 0.0], np.float32))
    assert trunc and not term and info["end_reason"] == "diverged"
    assert "diverged" in info["divergence"] and np.isfinite(obs).all() and math.isfinite(r)
