"""Property tests over the environments' public surface (Hypothesis): any action, reset
options, configuration, parameter override or seed either works (finite observations within
the space, a finite reward) or raises a clear error naming the field; a rejected call leaves
the environment usable. Examples are derandomised (the same ones on every run) and bounded
in number and time."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import rough_terrain_env
from rough_terrain_env import ParameterError, Params, RoughTerrainError
from rough_terrain_env.envs import ENV_IDS
from rough_terrain_env.envs.vector import RoughTerrainVectorEnv

SETTINGS = settings(
    max_examples=30,
    deadline=5000,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
CLEAR = (RoughTerrainError, TypeError, ValueError)
NAN, INF = float("nan"), float("inf")
FACTORS = [f["name"] for f in rough_terrain_env.envs.thesis_factors()]
PARAMS = Params.defaults()


def _works(env: gym.Env, obs: np.ndarray) -> None:
    assert obs.dtype == np.float32 and np.isfinite(obs).all()
    assert env.observation_space.contains(obs)


def _usable(env: gym.Env) -> None:
    """The env resets and steps as a fresh one does."""
    obs, _ = env.reset(seed=1)
    fresh = gym.make(env.spec.id, **env.spec.kwargs).unwrapped
    ref, _ = fresh.reset(seed=1)
    assert np.array_equal(obs, ref)
    o, r, *_ = env.step(np.zeros(2, np.float32))
    o2, r2, *_ = fresh.step(np.zeros(2, np.float32))
    assert np.array_equal(o, o2) and r == r2


def _named(err: BaseException, fields: list[str]) -> None:
    msg = str(err)
    assert any(f in msg for f in fields), f"{msg!r} names none of {fields}"


@pytest.fixture(scope="module", params=["RoughTerrain/Braking-v0", "RoughTerrain/Turning-v0"])
def env(request: Any) -> gym.Env:
    e = gym.make(request.param).unwrapped
    e.reset(seed=0)
    return e


finite32 = st.floats(width=32, allow_nan=False, allow_infinity=False)
any32 = st.floats(width=32)


@SETTINGS
@given(a=st.tuples(any32, any32), steps=st.integers(1, 3))
def test_any_float32_action(env: gym.Env, a: tuple[float, float], steps: int) -> None:
    action = np.array(a, np.float32)
    env.reset(seed=2)
    if not np.isfinite(action).all():
        k = int(np.flatnonzero(~np.isfinite(action))[0])
        with pytest.raises(ParameterError, match=rf"action\[{k}\]"):
            env.step(action)
        action = np.zeros(2, np.float32)
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(action)
        _works(env, obs)
        assert math.isfinite(reward)
        assert math.isclose(sum(info["reward_terms"].values()), reward, abs_tol=1e-9)
        if terminated or truncated:
            break


def _option(draw: Any, key: str) -> tuple[Any, bool]:
    """A value for option ``key`` and whether it is valid."""
    good = {
        "speed": st.floats(1.0, 6.0),
        "roughness": st.floats(2.05, 2.95),
        "obstacle_range": st.floats(1.0, 6.0),
        "obstacle_width": st.floats(0.2, 1.5),
        "obstacle_offset": st.floats(-0.5, 0.5),
        "turn_direction": st.sampled_from(["left", "right"]),
        "terrain_seed": st.integers(0, 2**64 - 1),
        "factors": st.fixed_dictionaries({}, optional={
            "ground_friction": st.floats(0.7, 1.2),
            "body_mass": st.floats(2.0, 2.6),
        }),
        "params": st.fixed_dictionaries({}, optional={"suspension.stiffness": st.floats(400, 700)}),
    }[key]
    bad = {
        "speed": st.sampled_from([0.0, -1.0, NAN, INF, "fast"]),
        "roughness": st.sampled_from([2.0, 3.0, 3.5, NAN]),
        "obstacle_range": st.sampled_from([NAN, -INF, "near"]),
        "obstacle_width": st.sampled_from([0.0, -0.3, NAN]),
        "obstacle_offset": st.sampled_from([INF, NAN, [0.1]]),
        "turn_direction": st.sampled_from(["up", "random", 1]),
        "terrain_seed": st.sampled_from([-1, 2**64, 1.5, "7"]),
        "factors": st.sampled_from([{"friction": 0.8}, {"body_mass": NAN}, 3]),
        "params": st.sampled_from([{"body.mass": -1.0}, {"nope": 1.0}, {"tire.friction": "x"}]),
    }[key]
    if draw(st.booleans()):
        return draw(good), True
    return draw(bad), False


OPTION_KEYS = ["speed", "roughness", "obstacle_range", "obstacle_width", "obstacle_offset",
               "turn_direction", "terrain_seed", "factors", "params"]


@SETTINGS
@given(data=st.data())
def test_reset_options(env: gym.Env, data: st.DataObject) -> None:
    keys = data.draw(st.lists(st.sampled_from(OPTION_KEYS), unique=True, max_size=4))
    options, invalid = {}, []
    for key in keys:
        options[key], ok = _option(data.draw, key)
        if not ok:
            invalid.append(key)
    if invalid:
        with pytest.raises(CLEAR) as err:
            env.reset(seed=3, options=options)
        names = invalid + [n for k in invalid if isinstance(options[k], dict) for n in options[k]]
        _named(err.value, names)
        _usable(env)
        return
    obs, info = env.reset(seed=3, options=options)
    _works(env, obs)
    for key in ("speed", "obstacle_range", "obstacle_width", "obstacle_offset"):
        if key in options:
            assert info["sample"][key] == options[key]
    if "terrain_seed" in options:
        assert int(info["sample"]["terrain_seed"]) == options["terrain_seed"]
    obs, reward, *_ = env.step(np.array([0.3, 0.1], np.float32))
    _works(env, obs)
    assert math.isfinite(reward)


CONFIG = {
    "control_hz": ([25, 50, 100, np.int64(50), 50.0], [0, -5, NAN, 30, "50", True]),
    "time_limit": ([0.5, 2.0, np.float32(1.5)], [0.0, -1.0, NAN, INF, "1"]),
    "sensor_noise": ([True, False, np.True_], ["yes", "no", 1, 0.0]),
    "drive": (["throttle", "lock_brake"], ["brake", 3]),
    "scan": ([{"rows": 3, "cols": 2}, {"rows": 0, "cols": 0}], [{"rows": 40}, {"rows": 0},
                                                                {"clip": NAN}, [3, 2]]),
    "terrain": ([{"ground": "flat"}, {"roughness": 2.3}], [{"ground": "rocky"},
                                                           {"roughness": 3.0}, {"size": -1}]),
    "config": ([{"settle_time": 0.05}, {"rewards": {"time": 0.05}}],
               [{"settle_time": NAN}, {"contol_hz": 50}, {"rewards": {"time": "a"}}]),
}


@SETTINGS
@given(data=st.data())
def test_configurations(data: st.DataObject) -> None:
    keys = data.draw(st.lists(st.sampled_from(list(CONFIG)), unique=True, max_size=4))
    kwargs, invalid = {}, []
    for key in keys:
        good, bad = CONFIG[key]
        if data.draw(st.booleans()):
            kwargs[key] = data.draw(st.sampled_from(good))
        else:
            kwargs[key] = data.draw(st.sampled_from(bad))
            invalid.append(key)
    if invalid:
        with pytest.raises(CLEAR) as err:
            gym.make("RoughTerrain/Braking-v0", **kwargs)
        nested = [k for key in invalid if isinstance(kwargs[key], dict) for k in kwargs[key]]
        _named(err.value, invalid + nested)
        return
    env = gym.make("RoughTerrain/Braking-v0", **kwargs).unwrapped
    obs, _ = env.reset(seed=4)
    _works(env, obs)
    for _ in range(3):
        obs, reward, *_ = env.step(np.array([0.4, -0.2], np.float32))
        _works(env, obs)
        assert math.isfinite(reward)


@SETTINGS
@given(
    name=st.sampled_from(PARAMS.names()),
    scale=st.one_of(st.floats(0.8, 1.25), st.sampled_from([-1.0, 0.0, NAN, INF, 1e6])),
)
def test_parameter_overrides(name: str, scale: float) -> None:
    value = PARAMS[name] * scale if PARAMS[name] != 0 else scale * 0.01
    if isinstance(PARAMS[name], int) and math.isfinite(value):
        value = int(value)
    try:
        env = gym.make("RoughTerrain/Bump-v0", params={name: value}).unwrapped
    except CLEAR as err:
        # Named: the parameter, or the group it is checked with (``body.inertia`` for an
        # entry of the matrix).
        parts = name.split(".")
        _named(err, [".".join(parts[:k]) for k in range(len(parts), 1, -1)])
        return
    try:
        obs, _ = env.reset(seed=5)
    except rough_terrain_env.DivergenceError:
        return  # a parameter the integrator cannot take at this step: named and clean
    _works(env, obs)
    obs, reward, terminated, truncated, info = env.step(np.array([0.5, 0.0], np.float32))
    _works(env, obs)
    assert math.isfinite(reward)
    if truncated and info["end_reason"] == "diverged":
        assert "diverged" in info["divergence"]


@SETTINGS
@given(seed=st.integers(0, 2**64 - 1), kind=st.sampled_from([int, np.uint64]))
def test_seeds(env: gym.Env, seed: int, kind: type) -> None:
    obs, info = env.reset(seed=kind(seed))
    _works(env, obs)
    again, _ = env.reset(seed=seed)
    assert np.array_equal(obs, again)
    assert info["sample"]["terrain_seed"].dtype == np.uint64


@pytest.fixture(scope="module")
def venv() -> RoughTerrainVectorEnv:
    return RoughTerrainVectorEnv("ramp", 2)


@settings(
    max_examples=20,
    deadline=5000,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(seed=st.one_of(st.integers(max_value=-1), st.integers(min_value=2**64),
                      st.floats(), st.text(max_size=3), st.booleans()))
def test_bad_seeds_are_named_and_harmless(
    env: gym.Env, venv: RoughTerrainVectorEnv, seed: Any
) -> None:
    with pytest.raises((TypeError, ValueError), match="seed"):
        env.reset(seed=seed)
    env.reset(seed=0)
    with pytest.raises((TypeError, ValueError), match="seed"):
        venv.reset(seed=seed)
    venv.reset(seed=0)
    venv.step(np.zeros((2, 2), np.float32))


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_every_id_takes_a_random_policy(env_id: str) -> None:
    # A plain check beside the properties: 200 random steps, every output finite.
    env = gym.make(env_id)
    env.reset(seed=9)
    env.action_space.seed(9)
    for _ in range(200):
        obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        assert np.isfinite(obs).all() and math.isfinite(reward)
        if terminated or truncated:
            env.reset()
