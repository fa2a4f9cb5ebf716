"""The maneuvers from Python: results, zero-copy arrays, batch determinism, errors."""

import numpy as np
import pytest

import rough_terrain_env as rte
from rough_terrain_env import maneuvers


def test_braking_on_flat_ground_returns_metrics_and_history():
    r = maneuvers.braking(4.0, record_every=10)
    assert r.stopped
    assert 1.0 < r.stopping_distance < 6.0
    t = r.history["t"]
    assert isinstance(t, np.ndarray) and t.dtype == np.float64
    # The arrays are the simulator's buffers: their memory belongs to an object that is not a
    # NumPy array (the Rust vector's owner). An array NumPy built from a list owns its data,
    # and a copy or a view of another array has an ndarray base.
    for name, a in r.history.items():
        assert not a.flags["OWNDATA"], name
        assert a.base is not None and not isinstance(a.base, np.ndarray), name
    copied = np.array(list(t))
    assert copied.flags["OWNDATA"] or isinstance(copied.base, np.ndarray)
    assert t[0] == pytest.approx(0.0) and np.all(np.diff(t) > 0)
    assert r.history["vx"][0] == pytest.approx(4.0, rel=0.02)


def test_turning_path_error_is_zero_against_itself_and_grows_with_friction_change():
    nominal = maneuvers.turning(4.0)
    assert abs(np.degrees(nominal.heading_change)) > 45
    again = maneuvers.turning(4.0, nominal=nominal)
    assert again.path_error == 0.0
    slippery = maneuvers.turning(4.0, overrides={"tire.friction": 0.5}, nominal=nominal)
    assert slippery.path_error > 1e-3


def test_traverse_reports_aligned_accelerometer_traces():
    r = maneuvers.traverse("bump", 2.9)
    assert r.success and r.failure is None
    assert r.accel_t.shape == r.accel_z.shape and r.accel_t.size >= 399
    assert np.all(np.abs(r.accel_z) <= 4 * 9.81 + 0.03)


def test_batch_equals_single_runs_and_keeps_failures_separate():
    cases = [
        maneuvers.case("braking", {"speed": 3.0}, terrain=maneuvers.fractal(2.3, seed=s))
        for s in range(4)
    ]
    bad = maneuvers.case("braking", {"speed": -1.0})
    results = maneuvers.run_batch([*cases, bad], threads=2)
    assert isinstance(results[-1], rte.ParameterError)
    single = [maneuvers.run_batch([c], threads=1)[0] for c in cases]
    for a, b in zip(results[:-1], single, strict=True):
        assert a.stopping_distance == b.stopping_distance
    assert len({r.stopping_distance for r in results[:-1]}) == 4


def test_an_unparsable_case_fails_alone():
    # One case that does not parse used to abort the whole batch.
    good = [maneuvers.case("braking", {"speed": 2.0 + s}) for s in range(2)]
    bad_field = good[0].replace('"speed"', '"sped"')
    results = maneuvers.run_batch([good[0], bad_field, "{not json", good[1]], threads=2)
    assert isinstance(results[1], rte.ParseError)
    assert "cases[1]" in str(results[1]) and "sped" in str(results[1])
    assert isinstance(results[2], rte.ParseError) and "cases[2]" in str(results[2])
    for r, c in zip((results[0], results[3]), good, strict=True):
        assert r.stopping_distance == maneuvers.run_batch([c], threads=1)[0].stopping_distance


def test_bad_inputs_raise_clear_errors():
    with pytest.raises(rte.ParameterError, match="speed"):
        maneuvers.braking(-2.0)
    with pytest.raises(rte.ParseError, match="nonsense"):
        maneuvers.braking(2.0, nonsense=1)
    # The error gives the path of the field at fault and the choices.
    with pytest.raises(rte.ParseError, match=r"`maneuver\.config\.integrator`.*`runge_kutta4`"):
        maneuvers.braking(2.0, integrator="euler")
    with pytest.raises(rte.UnknownParameterError, match="trench"):
        maneuvers.traverse("ditch", 2.0, sizes={"trench": {"width": 1.0}})


def test_the_integrator_can_be_chosen():
    mid = maneuvers.braking(2.0).stopping_distance
    rk4 = maneuvers.braking(2.0, integrator="runge_kutta4").stopping_distance
    assert mid != rk4 and rk4 == pytest.approx(mid, rel=1e-3)
