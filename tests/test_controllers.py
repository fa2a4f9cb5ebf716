"""Controller benchmarks: the baselines, the scoring, and the command."""

import json

import numpy as np
import pytest

from rough_terrain_env import _core
from rough_terrain_env.analysis import controllers
from rough_terrain_env.cli import main


def test_braking_at_range_beats_holding_speed_on_the_same_episodes():
    kwargs = {"episodes": 48, "num_envs": 16, "seed": 3}
    hold = controllers.evaluate("RoughTerrain/Braking-v0", controllers.SpeedHold(4.0), **kwargs)
    brake = controllers.evaluate("RoughTerrain/Braking-v0", controllers.BrakeAtRange(4.0),
                                 **kwargs)
    for s in (hold, brake):
        assert sum(s.end_reasons.values()) == s.episodes == 48
        lo, hi = s.success_interval
        assert lo <= s.success_rate <= hi
        assert s.mean_duration > 0
    # Driving on into the obstacle mostly collides; braking at the stopping distance stops.
    assert hold.end_reasons.get("collision", 0) > 40
    assert brake.success_rate > hold.success_rate + 0.2
    assert brake.end_reasons.get("stopped", 0) > 10
    again = controllers.evaluate("RoughTerrain/Braking-v0", controllers.BrakeAtRange(4.0),
                                 **kwargs)
    assert {**again.to_dict(), "wall_time": 0} == {**brake.to_dict(), "wall_time": 0}


def test_a_policy_is_scored_like_a_baseline():
    throttle = controllers.evaluate("RoughTerrain/Bump-v0", controllers.ConstantThrottle(0.6),
                                    episodes=8, num_envs=4)
    same = controllers.Policy(lambda o: np.tile([0.6, 0.0], (len(o), 1)), name="by hand")
    policy = controllers.evaluate("RoughTerrain/Bump-v0", same, episodes=8, num_envs=4)
    assert policy.controller == "by hand"
    assert policy.end_reasons == throttle.end_reasons
    assert policy.mean_return == throttle.mean_return
    bad = controllers.Policy(lambda o: np.zeros((len(o), 3)), name="three outputs")
    with pytest.raises(ValueError, match="three outputs: actions must have shape"):
        controllers.evaluate("RoughTerrain/Bump-v0", bad, episodes=2, num_envs=2)


def test_wilson_interval_and_controller_specs():
    lo, hi = controllers.wilson_interval(50, 100)
    assert lo == pytest.approx(0.4038, abs=1e-4) and hi == pytest.approx(0.5962, abs=1e-4)
    assert controllers.wilson_interval(0, 32)[0] == 0.0
    assert controllers.wilson_interval(0, 24)[0] == 0.0  # not 1.4e-17, above the estimate
    assert controllers.wilson_interval(24, 24)[1] == 1.0
    with pytest.raises(ValueError, match="n must be"):
        controllers.wilson_interval(0, 0)
    assert isinstance(controllers.parse_controller("speed:2.9:1.5"), controllers.SpeedHold)
    assert controllers.parse_controller("brake:4:2:0.3").margin == 0.3
    for spec, message in [("bogus:1", "unknown kind"), ("speed", "takes 1 to 2"),
                          ("speed:fast", "expected numbers"), ("throttle:2", "throttle must"),
                          ("brake:4:-1", "deceleration must")]:
        with pytest.raises(ValueError, match=message):
            controllers.parse_controller(spec)
    with pytest.raises(ValueError, match="vel_x"):
        controllers.SpeedHold(2.0).bind(["roll", "pitch"])


def test_the_command_writes_scores_and_rejects_bad_specs(capsys):
    # `controllers` is the former name of `benchmark`.
    assert main(["controllers", "--env", "Bump-v0", "--controller", "throttle:1",
                 "--controller", "speed:2", "--episodes", "6", "--num-envs", "3",
                 "--level", "0", "--json", "-"]) == 0
    rows = json.loads(capsys.readouterr().out)["results"]
    assert [r["controller"] for r in rows] == ["throttle 1", "speed hold 2 m/s"]
    assert all(r["episodes"] == 6 for r in rows)
    with pytest.raises(SystemExit) as exc:
        main(["controllers", "--controller", "warp:9"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "--controller" in err and "unknown kind" in err and len(err.splitlines()) == 1


def test_success_follows_the_cores_classification_of_end_reasons(monkeypatch):
    kwargs = {"episodes": 16, "num_envs": 8, "seed": 3}
    hold = controllers.evaluate("RoughTerrain/Braking-v0", controllers.SpeedHold(4.0), **kwargs)
    table = {r["name"]: r for r in _core.end_reasons()}
    for kind, got in (("success", hold.successes), ("failure", hold.failures),
                      ("truncation", hold.truncations)):
        assert got == sum(n for reason, n in hold.end_reasons.items() if table[reason][kind])
    assert hold.end_reasons.get("collision", 0) > 0 and hold.failures > 0
    # The score reads the classification from the core, not from a list of its own: call a
    # collision a success there and the same episodes score as successes.
    real = _core.end_reasons

    def collisions_succeed():
        return [{**r, "success": r["success"] or r["name"] == "collision",
                 "failure": r["failure"] and r["name"] != "collision"} for r in real()]

    monkeypatch.setattr(_core, "end_reasons", collisions_succeed)
    again = controllers.evaluate("RoughTerrain/Braking-v0", controllers.SpeedHold(4.0), **kwargs)
    assert again.end_reasons == hold.end_reasons
    assert again.successes == hold.successes + hold.end_reasons["collision"]
    assert again.failures == hold.failures - hold.end_reasons["collision"]


def test_the_baselines_of_the_tasks():
    names = {env: controllers.baseline(f"RoughTerrain/{env}").name
             for env in ("Braking-v0", "Turning-v0", "Bump-v0")}
    assert names == {"Braking-v0": "baseline: brake at range",
                     "Turning-v0": "baseline: nominal turn",
                     "Bump-v0": "baseline: hold approach speed"}
    # The open-loop nominal turn on flat ground is the nominal path: every turn completes,
    # with the small path error of the servo's lag against the commanded step.
    turn = controllers.evaluate("RoughTerrain/Turning-v0",
                                controllers.baseline("RoughTerrain/Turning-v0"), episodes=32,
                                num_envs=16, terrain={"ground": "flat"})
    assert turn.success_rate == 1.0
    assert turn.metrics["path_error"]["max"] < 0.06
    assert turn.score == pytest.approx(1.0 - turn.metrics["path_error"]["mean"])
    # Holding the approach speed: each episode's own speed, not a fixed one.
    hold = controllers.evaluate("RoughTerrain/Bump-v0", controllers.SpeedHold(None),
                                episodes=16, num_envs=8)
    fixed = controllers.evaluate("RoughTerrain/Bump-v0", controllers.SpeedHold(2.75),
                                 episodes=16, num_envs=8)
    speeds = [ep.approach_speed for ep in hold.episode_list]
    assert max(speeds) - min(speeds) > 1.0
    for ep in hold.episode_list:
        assert ep.mean_speed == pytest.approx(ep.approach_speed, rel=0.2)
    assert hold.score != fixed.score


def test_scores_and_metrics_of_episodes():
    s = controllers.evaluate("RoughTerrain/Ditch-v0", controllers.SpeedHold(3.2), episodes=24,
                             num_envs=8, config={"task_settings": {"speed": [3.2, 3.2]}})
    # Table 3.2: at 3.2 m/s the front wheels strike the ditch's far wall.
    assert s.failures_by_cause.get("chassis_strike", 0) > 12
    assert sum(s.failures_by_cause.values()) == s.failures
    assert s.score == pytest.approx(np.mean([ep.score for ep in s.episode_list]))
    for ep in s.episode_list:
        assert 0.0 <= ep.score <= 1.0
        assert (ep.score > 0) == ep.success
        assert ep.peak_longitudinal_accel <= 4 * 9.81 + 1e-3  # the sensor's range
        assert 0 <= ep.max_pitch < 90
    lo, hi = s.score_interval
    assert lo <= s.score <= hi
    assert s.metrics["traversal_time"] is None or s.metrics["traversal_time"]["mean"] > 0
    assert "episode_list" not in s.to_dict()
    json.dumps(s.to_dict())


def test_cases_run_in_their_order_with_their_options():
    cases = [controllers.Case(seed=10 + k, options={"speed": 1.0 + 0.5 * k}) for k in range(6)]
    eps = controllers.run_episodes("RoughTerrain/Bump-v0", controllers.SpeedHold(None),
                                   cases=cases, num_envs=4)
    assert [ep.index for ep in eps] == list(range(6))
    assert [ep.seed for ep in eps] == [10 + k for k in range(6)]
    assert [ep.approach_speed for ep in eps] == pytest.approx([1.0 + 0.5 * k for k in range(6)],
                                                              abs=0.05)
    again = controllers.run_episodes("RoughTerrain/Bump-v0", controllers.SpeedHold(None),
                                     cases=cases[::-1], num_envs=3)
    assert [(e.end_reason, e.duration) for e in again[::-1]] == [(e.end_reason, e.duration)
                                                                  for e in eps]


def test_a_random_policy_is_the_same_every_run():
    a = controllers.evaluate("RoughTerrain/Ramp-v0", controllers.RandomActions(4), episodes=12,
                             num_envs=4)
    b = controllers.evaluate("RoughTerrain/Ramp-v0", controllers.RandomActions(4), episodes=12,
                             num_envs=4)
    assert {**a.to_dict(), "wall_time": 0} == {**b.to_dict(), "wall_time": 0}
