"""The library of unmodelled effects seen from Python: the registry and its parameters."""

import pytest

import rough_terrain_env as rte
from rough_terrain_env import Params, _core

KINDS = {"drive", "chassis", "tire", "terrain", "sensor"}


def test_registry_has_the_documented_shape():
    reg = _core.unmodelled_effects()
    assert list(reg) == ["effects"]
    effects = reg["effects"]
    assert len(effects) >= 14
    assert {e["kind"] for e in effects} == KINDS
    for e in effects:
        assert set(e) == {"name", "kind", "description", "params"}
        for p in e["params"]:
            assert set(p) == {"name", "unit", "default", "min", "max"}
            assert p["min"] <= p["default"] <= p["max"]
            assert p["min"] <= 0.0 <= p["max"]
    detailed = _core.unmodelled_effects(detail=True)["effects"]
    assert detailed[0]["params"][0]["path"] == f"unmodelled.{effects[0]['name']}.blend"
    assert all("physics" in e for e in detailed)


def test_every_effect_parameter_is_a_dotted_parameter_defaulting_to_off():
    p = Params.defaults()
    for e in _core.unmodelled_effects()["effects"]:
        for q in e["params"]:
            path = f"unmodelled.{e['name']}.{q['name']}"
            assert p[path] == 0.0
            assert p.with_overrides({path: q["default"]})[path] == q["default"]
            with pytest.raises(rte.ParameterError, match=path.replace(".", r"\.")):
                p.with_overrides({path: q["max"] + 1.0})


def test_parameter_files_without_the_group_still_load():
    tree = Params.defaults().to_dict()
    del tree["unmodelled"]
    assert Params.from_dict(tree) == Params.defaults()


def test_field_trial_from_python():
    from rough_terrain_env import maneuvers

    r = maneuvers.field_trial("bump", 2.9, logger={"start": 0.01, "gyro": True})
    assert isinstance(r, maneuvers.FieldTrialResult)
    assert r.t[0] == pytest.approx(0.01)
    assert len(r.t) == len(r.ax) == len(r.gz)
    touch = r.events["front_touch"]
    assert touch is not None and abs(touch - 0.6) < 0.01
    assert r.contact_speed == pytest.approx(2.9, abs=0.03)
    free = maneuvers.field_trial(None, 1.5, duration=1.0,
                                 overrides={"unmodelled.drive_latency.delay": 0.02})
    assert free.events["front_touch"] is None and free.contact_speed is None
    with pytest.raises(rte.ParameterError, match="logger.start"):
        maneuvers.field_trial("bump", logger={"start": -1.0})
    # In a batch, with the other maneuvers.
    cases = [maneuvers.case("field_trial", {"after_contact": 0.3},
                            terrain=maneuvers.obstacle("ramp")),
             maneuvers.case("braking", {"speed": 2.0})]
    out = maneuvers.run_batch(cases, threads=2)
    assert isinstance(out[0], maneuvers.FieldTrialResult)
    assert isinstance(out[1], maneuvers.BrakingResult)


def test_params_switch_effects_on_by_name():
    from rough_terrain_env.params import unmodelled_effects

    p = Params.defaults().with_effects({"drive_latency": None, "battery_sag": {"fraction": 0.3}})
    latency = next(e for e in unmodelled_effects() if e["name"] == "drive_latency")
    assert p["unmodelled.drive_latency.delay"] == latency["params"][0]["default"]
    assert p["unmodelled.battery_sag.fraction"] == 0.3
    assert p["unmodelled.aero_drag.cda"] == 0.0
    with pytest.raises(rte.ParameterError, match="aero_drag"):
        Params.defaults().with_effects({"aero": None})
    with pytest.raises(rte.ParameterError, match="unmodelled.battery_sag.fraction"):
        Params.defaults().with_effects({"battery_sag": {"fraction": 9.0}})


def test_environment_draws_effect_parameters_at_each_reset():
    import gymnasium as gym

    from rough_terrain_env.envs import normal_randomization

    plain = normal_randomization(0.2)
    drawn = dict(plain)
    drawn["effects"] = [
        {
            "param": "unmodelled.drive_latency.delay",
            "distribution": {"kind": "uniform", "low": 0.01, "high": 0.05},
        }
    ]
    a = gym.make("RoughTerrain/Bump-v0", randomization=plain)
    b = gym.make("RoughTerrain/Bump-v0", randomization=drawn)
    delays = []
    for seed in range(4):
        _, ia = a.reset(seed=seed)
        _, ib = b.reset(seed=seed)
        assert ia["sample"]["factors"] == ib["sample"]["factors"]
        effects = ib["sample"]["effects"]
        assert len(effects) == sum(len(e["params"]) for e in _core.unmodelled_effects()["effects"])
        assert all(v == 0.0 for v in ia["sample"]["effects"].values())
        delay = effects.pop("unmodelled.drive_latency.delay")
        assert 0.01 <= delay <= 0.05
        assert all(v == 0.0 for v in effects.values())
        delays.append(delay)
    assert len(set(delays)) == 4
    drawn["effects"][0]["distribution"] = {"kind": "uniform", "low": 0.01, "high": 0.5}
    with pytest.raises(rte.ParameterError, match=r"randomization\.effects\[0\]\.high"):
        gym.make("RoughTerrain/Bump-v0", randomization=drawn)
