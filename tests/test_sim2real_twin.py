"""The field twin: same seed same bytes, nuisances that vary, nothing in the dataset that says
how it was made, both storages, and the errors of its inputs."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from rough_terrain_env import _core
from rough_terrain_env.cli import main
from rough_terrain_env.field import load_dataset
from rough_terrain_env.params import Params
from rough_terrain_env.sim2real import twin


def _bytes(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes()
            for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def small(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, twin.Truth]:
    out = tmp_path_factory.mktemp("twin") / "ds"
    truth = twin.make(out, seed=11, experiment="small",
                      effects=[twin.parse_effect("constant_throttle")])
    return out, truth


def test_same_seed_same_bytes_and_another_seed_other_bytes(
        small: tuple[Path, twin.Truth], tmp_path: Path) -> None:
    out, _ = small
    again = tmp_path / "again"
    twin.make(again, seed=11, experiment="small",
              effects=[twin.parse_effect("constant_throttle")], threads=1)
    assert _bytes(again) == _bytes(out)  # whatever the thread count
    other = tmp_path / "other"
    twin.make(other, seed=12, experiment="small",
              effects=[twin.parse_effect("constant_throttle")])
    a, b = _bytes(out), _bytes(other)
    assert a.keys() == b.keys()
    assert all(a[k] != b[k] for k in a if k.endswith(".csv"))


def test_nuisance_draws_vary_between_datasets_and_trials(small: tuple[Path, twin.Truth],
                                                         tmp_path: Path) -> None:
    _, t1 = small
    t2 = twin.make(tmp_path / "b", seed=12, experiment="small")
    assert set(t1.factors) == set(twin.ROBOT_FACTORS)
    assert all(t1.factors[k] != t2.factors[k] for k in t1.factors)
    nz = twin.Nuisances()
    for truth in (t1, t2):
        leads = np.array([t.logger_lead for t in truth.trials])
        assert nz.logger_lead[0] <= leads.min() < leads.max() <= nz.logger_lead[1]
        assert leads.std() > 0.2 * (nz.logger_lead[1] - nz.logger_lead[0]) / np.sqrt(12)
        err = np.array([t.logged_speed - t.true_speed for t in truth.trials])
        assert 0.3 * nz.speed_error < err.std() < 3 * nz.speed_error
        assert len({t.noise_seed for t in truth.trials}) == len(truth.trials)
    for a, b in zip(t1.trials, t2.trials, strict=True):
        assert a.true_speed != b.true_speed and a.logger_lead != b.logger_lead


def test_the_dataset_does_not_say_how_it_was_made(small: tuple[Path, twin.Truth]) -> None:
    out, truth = small
    text = b"".join(_bytes(out).values()).decode()
    for word in ("constant_throttle", "unmodelled", "effect", "truth", "seed"):
        assert word not in text
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["robot"] == {}
    assert set(manifest) == {"format", "robot", "sensor", "channels", "trials"}
    assert [t["file"] for t in manifest["trials"]] == [t.file for t in truth.trials]
    logged = [t["approach_speed"] for t in manifest["trials"]]
    assert logged == [round(t.logged_speed, 3) for t in truth.trials]


def test_the_data_hold_the_thesis_sensor(small: tuple[Path, twin.Truth]) -> None:
    out, _ = small
    data = load_dataset(out)
    assert len(data.trials) == 12
    full_scale = float(Params.defaults()["accelerometer.range_g"]) * 9.80665
    for trial in data.trials:
        a = trial.accel
        assert a.shape[1] == 3 and np.isfinite(a).all()
        # at rest before the obstacle: gravity on z
        assert abs(np.median(a[:20, 2]) - 9.81) < 0.3
        # quantised: every level a whole number of converter steps from the lowest
        levels = np.unique(a[:, 0])
        lsb = np.diff(levels).min()
        assert 0.005 < lsb < 0.1
        assert np.allclose((levels - levels[0]) / lsb, np.round((levels - levels[0]) / lsb),
                           atol=1e-6)
        assert np.abs(a).max() <= full_scale + lsb


def test_rosbag2_holds_the_same_samples_as_csv(tmp_path: Path) -> None:
    csv = twin.make(tmp_path / "csv", seed=3, experiment="small")
    bag = twin.make(tmp_path / "bag", seed=3, experiment="small", storage="rosbag2")
    assert [t.noise_seed for t in csv.trials] == [t.noise_seed for t in bag.trials]
    a, b = load_dataset(tmp_path / "csv"), load_dataset(tmp_path / "bag")
    for ta, tb in zip(a.trials, b.trials, strict=True):
        np.testing.assert_allclose(tb.t, ta.t, atol=1e-9)
        np.testing.assert_allclose(tb.accel, ta.accel, rtol=0, atol=1e-9)


def test_braking_trials_log_the_stop_and_end_after_it(tmp_path: Path) -> None:
    plan = [twin.PlannedTrial("braking", "none", v, f"b{v}") for v in (2.0, 4.0)]
    exp = tmp_path / "exp.json"
    exp.write_text(json.dumps({"trials": [p.__dict__ for p in plan]}))
    truth = twin.make(tmp_path / "ds", seed=5, experiment=str(exp))
    data = load_dataset(tmp_path / "ds")
    rate = 200.0
    durations = []
    for tr, tt in zip(data.trials, truth.trials, strict=True):
        assert (tr.spec.maneuver, tr.spec.obstacle, tr.command) == ("braking", "none", None)
        t, ax = np.asarray(tr.t), np.asarray(tr.accel)[:, 0]
        brake = tt.logger_lead  # on the log's clock: the logger started this long before
        rolling = ax[(t > brake - 0.3) & (t < brake)].mean()
        braked = ax[(t > brake + 0.2) & (t < brake + 0.6)].mean()
        # Rear wheels locked: about 2.7 m/s^2 of deceleration read as a negative ax.
        assert abs(rolling) < 0.3 and -3.5 < braked < -2.0, (rolling, braked)
        durations.append(t[-1] - brake)
        assert t.size == pytest.approx(t[-1] * rate + 1)
    # The log ends half a second after the stop: the faster stop is longer, by about the
    # ratio of the speeds.
    assert 1.5 < durations[1] / durations[0] < 2.3, durations


def test_the_diagnosis_names_the_flat_ground_trials_it_leaves_out(tmp_path: Path) -> None:
    from rough_terrain_env.sim2real import diagnose

    plan = [twin.PlannedTrial("braking", "none", 3.0, "b")] * 5
    exp = tmp_path / "exp.json"
    exp.write_text(json.dumps({"trials": [p.__dict__ for p in plan]}))
    twin.make(tmp_path / "ds", seed=2, experiment=str(exp))
    with pytest.raises(ValueError, match=r"0 usable trials .* trial_001.csv, trial_002.csv, "
                       r"trial_003.csv and 2 more: a braking trial over none"):
        diagnose.diagnose(tmp_path / "ds")


def test_turns_log_their_commands_in_both_storages(tmp_path: Path) -> None:
    csv = twin.make(tmp_path / "csv", seed=4, experiment="turning")
    twin.make(tmp_path / "bag", seed=4, experiment="turning", storage="rosbag2")
    a, b = load_dataset(tmp_path / "csv"), load_dataset(tmp_path / "bag")
    for ta, tb, tt in zip(a.trials, b.trials, csv.trials, strict=True):
        assert ta.spec.maneuver == "turning" and ta.command is not None
        speed, steer = ta.command.at(ta.t)
        assert np.all(speed == round(tt.true_speed, 2))
        # Straight until the step a logger lead after the log's start, then the thesis's
        # 0.07 rad peak, back to straight before the log ends.
        assert np.all(steer[ta.t < tt.logger_lead] == 0.0)
        assert steer.max() == pytest.approx(0.07)
        assert steer[-1] == 0.0
        # A left turn: the centripetal specific force on ay in the hold, about v^2 tan(theta) / L
        # with the 0.25 m wheelbase.
        ay = np.asarray(ta.accel)[:, 1]
        hold = (ta.t > tt.logger_lead + 0.4) & (ta.t < tt.logger_lead + 1.2)
        assert ay[hold].mean() > 0.5 * tt.true_speed**2 * 0.07 / 0.25
        np.testing.assert_allclose(tb.accel, ta.accel, rtol=0, atol=1e-9)
        assert tb.command is not None
        np.testing.assert_allclose(tb.command.at(tb.t)[1], steer, rtol=1e-6)  # float32


def test_effect_and_fault_specs_are_checked() -> None:
    with pytest.raises(ValueError, match="unknown effect 'nope'"):
        twin.parse_effect("nope")
    with pytest.raises(ValueError, match="blend = 7.0 outside"):
        twin.parse_effect("constant_throttle:blend=7")
    with pytest.raises(ValueError, match="expected PARAM=VALUE"):
        twin.parse_effect("constant_throttle:gain=1")
    with pytest.raises(ValueError, match="must be a number"):
        twin.parse_effect("constant_throttle:blend=x")
    with pytest.raises(ValueError, match="unknown fault"):
        twin.parse_fault("gremlin")
    assert twin.parse_fault("scale:channel=ax,factor=1.1").params == {"channel": "ax",
                                                                       "factor": 1.1}


def test_experiment_files_are_checked(tmp_path: Path) -> None:
    bad = tmp_path / "exp.json"
    bad.write_text(json.dumps({"trials": [{"maneuver": "traverse", "obstacle": "ditch",
                                           "speed": 2.0, "group": "a"}]}))
    with pytest.raises(ValueError, match=r"trials\[0\].*'ditch'"):
        twin.load_experiment(str(bad))
    bad.write_text(json.dumps({"trials": [{"maneuver": "traverse", "obstacle": "bump",
                                           "speed": 20.0, "group": "a"}]}))
    with pytest.raises(ValueError, match=r"speed must be a number in \[0.5, 8\]"):
        twin.load_experiment(str(bad))
    bad.write_text(json.dumps({"trials": [{"maneuver": "braking", "obstacle": "bump",
                                           "speed": 3.0, "group": "a"}]}))
    with pytest.raises(ValueError, match=r"trials\[0\].*'braking' over 'bump'"):
        twin.load_experiment(str(bad))
    with pytest.raises(ValueError, match="neither a named experiment"):
        twin.load_experiment(str(tmp_path / "missing.json"))
    assert len(twin.load_experiment("thesis")) == 60
    assert len(twin.load_experiment("bump")) == 30
    for name in ("braking", "turning"):
        plan = twin.load_experiment(name)
        assert len(plan) == 30 and {p.maneuver for p in plan} == {name}


def test_cli_refuses_to_write_over_data_or_put_the_truth_inside(tmp_path: Path,
                                                                capsys: pytest.CaptureFixture[str]
                                                                ) -> None:
    out = tmp_path / "ds"
    out.mkdir()
    (out / "mine.txt").write_text("keep")
    assert main(["field-twin", "--seed", "1", "--out", str(out)]) == 2
    assert "not empty" in capsys.readouterr().err
    assert (out / "mine.txt").read_text() == "keep"
    fresh = tmp_path / "fresh"
    fresh.mkdir()
    assert main(["field-twin", "--seed", "1", "--out", str(fresh), "--truth",
                 str(fresh / "truth.json")]) == 2
    assert "outside --out" in capsys.readouterr().err
    assert not any(fresh.iterdir())
    assert main(["field-twin", "--out", str(fresh)]) == 2
    assert "--seed" in capsys.readouterr().err


def test_list_effects_prints_the_core_registry(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["field-twin", "--list-effects", "--json", "-"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed == _core.unmodelled_effects()
    assert len(printed["effects"]) >= 14
    kinds = {e["kind"] for e in printed["effects"]}
    assert kinds == {"drive", "chassis", "tire", "terrain", "sensor"}
    for e in printed["effects"]:
        assert e["description"]
        for p in e["params"]:
            assert set(p) == {"name", "unit", "default", "min", "max"}
            assert p["min"] <= p["default"] <= p["max"]
