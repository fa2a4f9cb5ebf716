"""The thesis scorecard: its switches and preset, the rules that read a finding off a study,
the study options it adds (how D enters the terrain, per-factor ranges, Monte Carlo
sampling), the CLI's checks, and one small end-to-end run."""

from __future__ import annotations

import json

import numpy as np
import pytest

from rough_terrain_env import _core
from rough_terrain_env.analysis import scorecard as sc
from rough_terrain_env.analysis import sobol
from rough_terrain_env.analysis.study_engine import ManeuverModel, factor_table
from rough_terrain_env.cli import main

NAMES = [f.name for f in factor_table()]


def test_the_thesis_preset_is_its_switches_together() -> None:
    p = sc.preset("thesis")
    assert p.effects == {"combined_slip": False}
    assert p.terrain == {"pivot_pass": 6}
    assert p.factor_range == {"body_cg": 0.02}
    assert p.uncertainty_options() == {"effects": {"combined_slip": False},
                                       "terrain_settings": {"pivot_pass": 6}}
    with pytest.raises(ValueError, match="unknown preset 'adams'"):
        sc.preset("adams")
    with pytest.raises(ValueError, match="per-factor ranges together"):
        sc.combine("x", [sc.Switch("a", "a", factor_range=0.1),
                         sc.Switch("b", "b", factor_range={"body_cg": 0.02})])


def _variant(name: str, braking: dict[str, float], *, three_sigma: float = 0.25
             ) -> sc.VariantResult:
    totals = {n: 0.1 for n in NAMES} | braking
    conf = {n: 0.05 for n in NAMES}
    band = {"three_sigma": three_sigma, "width_99": 0.055, "mean": 3.0, "ks_pvalue": 0.5,
            "fixed_terrain_ratio": 0.2}
    return sc.VariantResult(name, name, totals, conf, dict(totals), conf, band, dict(band), 0,
                            0.0)


def test_a_finding_departs_until_a_switch_brings_it_back_and_that_switch_is_its_cause() -> None:
    default = _variant("default", {"terrain_roughness": 0.9, "ground_friction": 0.5},
                       three_sigma=1.0)
    switched = {
        "helps": _variant("helps", {"ground_friction": 0.8}),
        "helps_less": _variant("helps_less", {"terrain_roughness": 0.7,
                                              "ground_friction": 0.5}),
        "hurts": _variant("hurts", {"terrain_roughness": 1.2, "ground_friction": 0.2},
                          three_sigma=2.0),
    }
    found = {f.key: f for f in sc._variant_findings(default, switched, switched["helps"])}
    first = found["fig_4_7_friction_first"]
    # 0.9 - 0.5 + 0.05 (friction's interval half-width): departs.
    assert first.verdict == "departs" and first.departure == pytest.approx(0.45)
    assert first.switched["helps"] == pytest.approx(0.1 - 0.8 + 0.05)
    assert first.cause == "helps" and first.preset is not None and first.preset < 0
    band = found["fig_4_11_band"]
    assert band.departure == pytest.approx(abs(1.0 / 0.25 - 1) - sc.BAND_TOLERANCE)
    assert band.cause == "helps"
    # D first: outside the others' range by 0.4; inside it once friction leads.
    assert found["fig_4_7_roughness_moderate"].departure == pytest.approx(0.4)
    # A finding that holds on the defaults is not rerun and names no cause.
    assert found["fig_4_14_band"].verdict == "reproduced"
    assert found["fig_4_14_band"].switched == {} and found["fig_4_14_band"].cause is None
    # No switch that shrinks a departure: no cause.
    lone = sc._variant_findings(default, {"hurts": switched["hurts"]}, None)
    assert next(f for f in lone if f.key == "fig_4_11_band").cause is None


def test_the_pivot_pass_keeps_the_nominal_terrain_and_tilts_the_others() -> None:
    nominal = [f.nominal for f in factor_table()]
    rougher = list(nominal)
    rougher[NAMES.index("terrain_roughness")] = 2.7
    base = ManeuverModel.braking()
    pivot = ManeuverModel.braking(terrain_settings={"pivot_pass": 6})
    one = ManeuverModel.braking(terrain_settings={"pivot_pass": 1})
    rows, seeds = [nominal, rougher], [7, 7]
    assert one.cases(rows, seeds) == base.cases(rows, seeds)  # pass 1 is eq. 2.3 as written
    a = [json.loads(c)["terrain"] for c in base.cases(rows, seeds)]
    b = [json.loads(c)["terrain"] for c in pivot.cases(rows, seeds)]
    assert b[0] == a[0]
    d_nom = _core.NOMINAL_ROUGHNESS
    assert b[1]["amplitude"] == pytest.approx(a[1]["amplitude"] * 2.0 ** (5 * (d_nom - 2.7)))
    # The sixth pass's noise width is the nominal terrain's: sigma 2^-5H is the same.
    h_nom, h = 3 - d_nom, 3 - 2.7
    assert b[1]["amplitude"] * 2 ** (-5 * h) == pytest.approx(a[0]["amplitude"] * 2 ** (-5 * h_nom))


def test_ranges_by_factor_and_the_monte_carlo_sampler() -> None:
    infos = factor_table()
    prob = sobol.problem(infos, {"body_cg": 0.02})
    bounds = dict(zip(prob["names"], prob["bounds"], strict=True))
    assert bounds["body_cg"] == pytest.approx([0.99, 1.01])
    assert bounds["ground_friction"] == pytest.approx([0.9, 1.1])
    with pytest.raises(ValueError, match=r"unknown factors \['cg'\]"):
        sobol.problem(infos, {"cg": 0.02})
    # Random sampling keeps SALib's layout: A, A with column i from B (i = 1..k), B.
    small = {"num_vars": 2, "names": ["a", "b"], "bounds": [[0.0, 1.0], [0.0, 2.0]]}
    x = sobol.sample(small, 5, 3, "random").reshape(5, 4, 2)
    a, b = x[:, 0], x[:, 3]
    assert np.array_equal(x[:, 1], np.column_stack([b[:, 0], a[:, 1]]))
    assert np.array_equal(x[:, 2], np.column_stack([a[:, 0], b[:, 1]]))
    assert b[:, 1].max() > 1.0  # scaled to the bounds
    # An additive model y = x1 + x2 on [0,1] x [0,2]: total indices 1/5 and 4/5.
    xs = sobol.sample(small, 4096, 1, "random")
    idx = sobol.analyze(small, xs[:, 0] + xs[:, 1], 1, resamples=2)
    assert idx["ST"] == pytest.approx([0.2, 0.8], abs=0.03)
    with pytest.raises(ValueError, match="sampler must be"):
        sobol.sample(small, 4, 0, "halton")  # type: ignore[arg-type]


def test_study_commands_take_the_preset_and_refuse_it_where_it_cannot_act(
        capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sobol", "--model", "closed-form", "--preset", "thesis", "--n", "4"]) == 2
    assert "--model closed-form has neither" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_:
        main(["uncertainty", "--preset", "adams"])
    assert exit_.value.code == 2 and "invalid choice: 'adams'" in capsys.readouterr().err
    from rough_terrain_env.cli import build_parser
    from rough_terrain_env.commands.sobol import study_options

    args = build_parser().parse_args(["sobol", "--preset", "thesis", "--effect",
                                      "combined_slip=on"])
    opts = study_options(args, ranges=True)
    assert opts == {"effects": {"combined_slip": True}, "terrain_settings": {"pivot_pass": 6},
                    "factor_range": {"body_cg": 0.02}}


def test_a_small_scorecard_reads_the_findings_that_do_not_need_large_samples() -> None:
    card = sc.scorecard(sc.Sizes(sobol_n=4, band_n=30, convergence_repeats=3))
    found = {f.key: f for f in card.findings}
    assert len(found) == len(card.findings) == 14
    assert found["table_3_2"].verdict == "reproduced"
    assert found["fig_4_5"].verdict == "reproduced"
    assert found["fig_3_10_speed_control"].verdict == "reproduced"
    # The locked-rear spin widens the braking band to several times the thesis's 3 sigma; the
    # pure-slip tire brings it back (docs/validation.md, the scorecard).
    band = found["fig_4_11_band"]
    assert band.verdict == "departs" and band.cause == "pure_slip"
    assert band.switched["pure_slip"] < 0.5 * band.departure
    # Scrambled Sobol' points converge past the thesis's Monte Carlo error.
    assert found["fig_4_6"].switched["monte_carlo"] < found["fig_4_6"].departure
    doc = json.loads(json.dumps(card.to_dict()))
    assert {f["key"] for f in doc["findings"]} == set(found)
    # The preset with each switch it lacks, but not with one range for all factors (it would
    # undo the preset's CG range).
    plus = {f"preset thesis + {n}" for n in ("amplitude_0.02", "grid_12cm", "mu_curve")}
    assert set(doc["variants"]) == ({"default", "preset thesis"} | plus
                                    | {s.name for s in sc.SWITCHES})
    table = card.markdown()
    assert all(f"| {k} (" in table for k in found)
    assert "| + amplitude_0.02 | + grid_12cm | + mu_curve |" in table
