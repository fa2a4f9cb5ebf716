"""The diagnosis end to end on small field-twin datasets: it names the effect that made the data,
keeps a gap it cannot explain unexplained, says which trials it left out and why, and its
command writes the JSON the docs describe. The library is narrowed (``--exclude``) to keep the
runs short; the full blind check is in ``docs/sim2real.md``."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from rough_terrain_env.cli import main
from rough_terrain_env.sim2real import diagnose, prepare, twin

#: The candidate library of these tests: the effect that makes the data, and two that must
#: not take its place (a sensor effect that also moves ax, and a resonance).
LIBRARY = ("constant_throttle", "accel_lever_arm", "mount_resonance")


def _others(keep: tuple[str, ...] = LIBRARY) -> list[str]:
    return [e["name"] for e in twin.effect_registry() if e["name"] not in keep]


@pytest.fixture(scope="module")
def throttle_data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("diag") / "throttle"
    twin.make(out, seed=5, experiment="small", effects=[twin.parse_effect("constant_throttle")])
    return out


def test_the_command_names_the_effect_and_writes_the_documented_json(
        throttle_data: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["diagnose", str(throttle_data), "--json", "-", "--report", str(tmp_path / "rep")]
    for name in _others():
        argv += ["--exclude", name]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("gap_before", "gap_after", "localization", "attribution", "ambiguous",
                "not_testable", "parameter_drift", "unexplained"):
        assert key in out, key
    assert out["unexplained"] is False
    # held-out trials: a strict part of all, each with its own gap
    assert set(out["gap_after"]["per_trial"]) < set(out["gap_before"]["per_trial"])
    assert len(out["gap_after"]["per_trial"]) == out["gap_after"]["trials"]
    assert out["systematic_gap"]["interval"][0] < diagnose.Options().unexplained_systematic
    top = out["attribution"][0]
    assert top["effect"] == "constant_throttle" and top["significant"]
    assert set(top) >= {"effect", "params", "gap_reduction", "interval", "significant"}
    assert top["interval"][0] > 0.0
    assert abs(top["params"]["blend"] - 1.0) <= 0.15
    # the effect closes most of what retuning the factors leaves, on held-out trials
    assert out["gap_after"]["value"] < 0.2 * out["gap_control"]["value"]
    for cell in out["localization"]:
        assert set(cell) >= {"channel", "phase", "window", "band", "share"}
        assert cell["window"][0] < cell["window"][1] and cell["band"][0] < cell["band"][1]
    shares = [c["share"] for c in out["localization"]]
    assert shares == sorted(shares, reverse=True) and sum(shares) <= 1.0 + 1e-9
    report = (tmp_path / "rep" / "report.md").read_text()
    assert "constant_throttle" in report and "systematic gap" in report
    figures = sorted(p.name for p in (tmp_path / "rep").glob("*.png"))
    assert figures and all(f"]({name})" in report for name in figures)


def test_a_left_out_cause_stays_unexplained_in_its_channel(throttle_data: Path) -> None:
    r = diagnose.diagnose(throttle_data, exclude=_others() + ["constant_throttle"])
    assert r.accepted == []
    assert r.unexplained
    assert any(c.channel == "ax" and c.window[0] >= 0.0 for c in r.unexplained_cells[:3])
    # The cause is common to the repeats.
    assert r.systematic_gap.interval[0] > diagnose.Options().unexplained_systematic


def test_data_without_an_effect_get_no_attribution(tmp_path: Path) -> None:
    out = tmp_path / "none"
    twin.make(out, seed=6, experiment="small")
    r = diagnose.diagnose(out, exclude=_others())
    assert r.accepted == []
    assert not r.unexplained
    assert set(r.systematic_gap.per_set) == {"bump-low", "bump-mid", "bump-high"}
    lo, hi = r.systematic_gap.interval
    assert lo < 0.0 < hi


def test_bad_trials_are_left_out_by_name_and_too_few_is_an_error(throttle_data: Path,
                                                                 tmp_path: Path) -> None:
    folder = tmp_path / "damaged"
    shutil.copytree(throttle_data, folder)
    lines = (folder / "trial_002.csv").read_text().splitlines()
    (folder / "trial_002.csv").write_text("\n".join(lines[:12]) + "\n")  # too short
    rows = [",".join(r.split(",")[:3]) for r in
            (folder / "trial_003.csv").read_text().splitlines()]
    (folder / "trial_003.csv").write_text("\n".join(rows) + "\n")  # no az column
    eng = diagnose.engine_for(folder, diagnose.Options())
    left = {x.file: x.reason for x in eng.left}
    assert set(left) == {"trial_002.csv", "trial_003.csv"}
    assert "az" in left["trial_003.csv"]
    assert len(eng.trials) == 10
    for f in list(folder.glob("trial_*.csv"))[:9]:
        f.write_text("t,ax,ay,az\n")
    with pytest.raises(ValueError, match="usable trials"):
        diagnose.engine_for(folder, diagnose.Options())


def test_options_and_exclusions_are_checked(throttle_data: Path) -> None:
    with pytest.raises(ValueError, match="--exclude: unknown effects \\['nope'\\]"):
        diagnose.diagnose(throttle_data, exclude=["nope"])
    with pytest.raises(ValueError, match="options.split"):
        diagnose.Options(split="random")


def test_blind_cases_vary_and_stay_in_their_library() -> None:
    from rough_terrain_env.sim2real import blind

    drawn = [blind.draw(s, "in_library", LIBRARY) for s in range(12)]
    assert {d["effects"][0]["name"] for d in drawn} == set(LIBRARY)
    assert len({d["twin_seed"] for d in drawn}) == 12
    lever = [d["effects"][0]["params"] for d in drawn
             if d["effects"][0]["name"] == "accel_lever_arm"]
    assert len({tuple(p.values()) for p in lever}) == len(lever)
    out = [blind.draw(s, "out_of_library", LIBRARY) for s in range(4)]
    assert all(d["exclude"] == [d["effects"][0]["name"]] for d in out)
    assert all(not d["effects"] and not d["exclude"] for d in
               (blind.draw(s, "none") for s in range(3)))
    faults = {blind.draw(s, "fault")["faults"][0]["name"] for s in range(12)}
    assert faults == set(twin.FAULTS)
    with pytest.raises(ValueError, match="unknown class"):
        blind.draw(0, "sometimes")


def test_blind_check_command_scores_a_case_written_by_another_process(
        capsys: pytest.CaptureFixture[str]) -> None:
    # One in-library case is enough here (the command's plumbing, the separate process, the
    # scoring); docs/sim2real.md has the full run.
    argv = ["diagnose", "--blind-check", "--cases", "1", "--experiment", "small", "--quiet",
            "--class", "in_library", "--no-checks", "--json", "-"]
    for name in LIBRARY:
        argv += ["--candidate", name]
    assert main(argv) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["cases"] == 1 and summary["library"] == list(LIBRARY)
    (case,) = summary["details"]
    assert case["klass"] == "in_library" and case["truth"][0] in LIBRARY
    assert case["testable"] is not None
    if case["testable"]:
        assert case["top1"] is True


def test_a_departure_confined_to_a_cell_is_not_diluted_away(tmp_path: Path) -> None:
    # A sensor-mount resonance shows in a few cells only; its total gap is small, but left
    # out of the library it must be reported unexplained with a cell in its band.
    out = tmp_path / "mount"
    twin.make(out, seed=8, experiment="small", effects=[twin.parse_effect("mount_resonance")])
    r = diagnose.diagnose(out, exclude=_others() + ["mount_resonance"])
    assert r.accepted == []
    assert r.unexplained
    assert r.gap_after.interval[0] < 0.25 < r.gap_after.interval[1]  # the total alone: no
    assert any(c.band[0] >= 30.0 for c in r.unexplained_cells[:3])


def test_literature_ratings_take_repeats_of_another_length() -> None:
    # Repeats of a set can hold a sample more or less than each other (a stretched log, a
    # window that starts a sample later); the ratings compared them sample by sample and
    # raised (a blind-check fault case, seed 200009).
    from types import SimpleNamespace

    import numpy as np

    dt = 0.005
    rng = np.random.default_rng(0)

    def trial(n: int, t0: float) -> SimpleNamespace:
        tau = t0 + dt * np.arange(n)
        x = np.vstack([np.sin(20 * tau), 0.1 * np.cos(5 * tau), 9.81 + np.sin(30 * tau)])
        return SimpleNamespace(tau=tau, x=x + 0.01 * rng.standard_normal(x.shape))

    trials = [trial(247, -0.25), trial(246, -0.245)]
    eng = SimpleNamespace(sets={"bump-a": [0, 1]}, trials=trials, dt=dt)
    sims = [SimpleNamespace(x=t.x * 1.05) for t in trials]
    out = diagnose._literature(eng, sims, [0, 1])  # type: ignore[arg-type]
    for channel in ("ax", "az"):
        assert 0.5 < out[channel]["repeat_iso18571_rating"] <= 1.0
        assert out[channel]["sets"] == 1


def test_signed_effects_are_scanned_on_both_sides_and_per_parameter() -> None:
    reg = {e["name"]: e for e in twin.effect_registry()}
    # One signed parameter: both signs, since its response may be even.
    angles = [pt["angle"] for pt in diagnose._scan_points(reg["steering_offset"])]
    default = float(reg["steering_offset"]["params"][0]["default"])
    assert sorted(angles) == sorted(m * default for m in diagnose.SIGNED_SCAN)
    assert min(angles) < 0.0 < max(angles)
    # Several: each alone at its default, one sensitivity column each.
    lever = reg["accel_lever_arm"]
    points = diagnose._scan_points(lever)
    assert len(points) == len(lever["params"])
    for pt, p in zip(points, lever["params"], strict=True):
        assert pt[p["name"]] == float(p["default"])
        assert sum(v != 0.0 for v in pt.values()) == 1
    cols = diagnose._linear_columns(lever, [(pt, float(k) * np.ones(2))
                                            for k, pt in enumerate(points)])
    assert [c[0] for c in cols] == [0.0, 1.0, 2.0]


def test_a_steering_offset_to_either_side_is_found_with_its_sign(tmp_path: Path) -> None:
    # Its effect on ax and az is even in the angle (the robot turns either way): a sign taken
    # from a slope at zero found +0.0009 rad for a -0.0086 rad offset (blind case 300021).
    keep = ("steering_offset", "accel_bias", "accel_misalignment")
    out = tmp_path / "offset"
    twin.make(out, seed=4, experiment="small",
              effects=[twin.parse_effect("steering_offset:angle=-0.009")])
    r = diagnose.diagnose(out, exclude=_others(keep))
    assert r.accepted[:1] == ["steering_offset"]
    fitted = next(a for a in r.attribution if a.effect == "steering_offset").params["angle"]
    assert -0.0108 < fitted < -0.0072
    assert not r.unexplained


def test_stamp_error_reads_a_fast_clock_through_gaps_and_coarse_ticks() -> None:
    true = np.arange(2000) / 1000.0
    fast = np.delete(true, np.s_[700:760]) * 1.021  # 60 samples dropped, clock 2.1 % fast
    assert prepare.stamp_error(fast, 1000.0) == pytest.approx(0.021, abs=1e-9)
    ticks = np.round(fast * 1e4) / 1e4  # stamped to 0.1 ms
    assert prepare.stamp_error(ticks, 1000.0) == pytest.approx(0.021, abs=2e-4)
    assert prepare.stamp_error(true, 1000.0) == pytest.approx(0.0, abs=1e-12)


def test_a_logger_clock_is_corrected_not_attributed(tmp_path: Path) -> None:
    # A 2.1 % fast clock stretched every event: the nominal model's held-out gap was 0.55, and
    # on the full experiment ground compliance took it (blind case 300060).
    keep = ("ground_compliance", "obstacle_compliance", "drive_latency")
    out = tmp_path / "clock"
    twin.make(out, seed=7, experiment="small", faults=[twin.parse_fault("clock:rate_error=0.021")])
    r = diagnose.diagnose(out, exclude=_others(keep))
    assert len(r.corrections) == r.trials
    assert all(abs(c["clock_error"] - 0.021) < 1e-3 for c in r.corrections)
    assert r.accepted == [] and not r.unexplained
    assert r.gap_after.value < 0.2
    far = tmp_path / "far"
    twin.make(far, seed=7, experiment="small", faults=[twin.parse_fault("clock:rate_error=0.06")])
    with pytest.raises(ValueError, match=r"time stamps run \+6\.0%"):
        diagnose.engine_for(far, diagnose.Options())


def test_out_of_library_cases_are_scored_where_their_effect_is_testable() -> None:
    from rough_terrain_env.sim2real import blind

    def case(testable: bool, accepted: list[str], unexplained: bool, right: bool,
             lookalike: bool | None = None) -> blind.CaseScore:
        s = blind.CaseScore(1, "out_of_library", ["x"], accepted, [], unexplained, None, None,
                            None, None, testable, right, bool(accepted), 1.0)
        s.lookalike = lookalike
        s.candidate_testable = testable or lookalike is True
        return s

    s = blind.summarise([case(True, [], True, True), case(True, ["y"], False, False, True),
                         case(True, ["w"], False, False, False),
                         case(False, [], False, False), case(False, ["z"], False, False, True)])
    ol = s["out_of_library"]
    assert (ol["cases"], ol["testable"]) == (5, 3)
    assert ol["kept_unexplained"] == {"rate": 1 / 3, "n": 3}
    assert ol["right_cells"] == {"rate": 1 / 3, "n": 3}
    assert ol["kept_unexplained_all"] == {"rate": 0.2, "n": 5}
    assert ol["attributed_not_testable"] == {"rate": 0.5, "n": 2}
    # A stand-in counts as a miss, and is named apart.
    assert ol["attributed_to_lookalike"] == {"rate": 1 / 3, "n": 3}
    assert ol["kept_unexplained_candidate_testable"] == {"rate": 0.25, "n": 4}
    assert "3 testable of 5" in blind.format_text({**s, "checks": {}})


def test_without_two_held_out_repeats_the_systematic_gap_is_not_measured(
        tmp_path: Path) -> None:
    from rough_terrain_env.sim2real import report

    plan = tmp_path / "pairs.json"
    plan.write_text(json.dumps({"trials": [
        {"maneuver": "traverse", "obstacle": "bump", "speed": v, "group": f"bump-{g}"}
        for g, v in (("low", 2.0), ("mid", 3.0)) for _ in range(2)]}))
    out = tmp_path / "pairs"
    twin.make(out, seed=8, experiment=str(plan))
    r = diagnose.diagnose(out, exclude=_others())
    # Two repeats a set: one held out of each, nothing to pair.
    assert r.gap_after.trials == 2 and r.systematic_gap is None
    assert r.to_dict()["systematic_gap"] is None
    assert "not measured" in report.format_text(r)
    assert "not measured" in report.write(r, tmp_path / "rep", out).read_text()
