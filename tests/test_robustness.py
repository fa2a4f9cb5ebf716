"""Robustness evaluation: bands against input uncertainty and Sobol indices of a score."""

import json

import numpy as np
import pytest

from rough_terrain_env.analysis import controllers, robustness
from rough_terrain_env.cli import main


def test_bands_degrade_with_uncertainty_on_the_same_seeds():
    env_id = "RoughTerrain/Bump-v0"
    r = robustness.uncertainty_bands(env_id, [controllers.baseline(env_id)], [0.0, 0.5],
                                     base="bigger", episodes=96, num_envs=16)
    nominal, wide = r.of("baseline: hold approach speed")
    assert (nominal.uncertainty, wide.uncertainty) == (0.0, 0.5)
    # Measured: 0.88 nominal, 0.55 at u = 0.5 on these seeds; the intervals do not overlap.
    assert wide.success_interval[1] < nominal.success_interval[0]
    for b in (nominal, wide):
        band = b.metrics["mean_speed"]
        assert band["p5"] <= band["p50"] <= band["p95"]
    json.dumps(r.to_dict())
    again = robustness.uncertainty_bands(env_id, [controllers.baseline(env_id)], [0.5],
                                         base="bigger", episodes=96, num_envs=5)
    assert again.bands[0].success_rate == wide.success_rate
    with pytest.raises(ValueError, match="must lie in"):
        robustness.uncertainty_bands(env_id, [controllers.baseline(env_id)], [1.5])


def test_sobol_indices_find_the_factor_that_matters():
    # Braking to a stop before a lane-wide obstacle: the ground friction sets the stopping
    # distance (section 4.3's finding for braking), the wheel mass barely matters.
    env_id = "RoughTerrain/Braking-v0"
    r = robustness.sobol_indices(env_id, controllers.baseline(env_id), n=16, repeats=4,
                                 base="full-lane", num_envs=32)
    assert r.episodes == 16 * 13 * 4 and len(r.names) == 11
    total = dict(zip(r.names, r.total, strict=True))
    assert r.ranking()[0][0] in ("ground_friction", "body_cg")
    assert total["ground_friction"] > total["wheel_mass"] + 0.2
    assert np.all(np.isfinite(r.total))
    # A further parameter joins the factors.
    extra = robustness.sobol_indices(env_id, controllers.baseline(env_id), n=4, repeats=1,
                                     base="full-lane",
                                     params={"tire.friction": (0.9, 1.1)})
    assert extra.names[-1] == "tire.friction" and len(extra.total) == 12


def test_the_command(tmp_path, capsys):
    fig = tmp_path / "u.png"
    assert main(["robustness", "--env", "Ramp-v0", "--controller", "baseline",
                 "--controller", "throttle:0.5", "--levels", "0,0.3", "--episodes", "8",
                 "--num-envs", "4", "--figure", str(fig), "--json", "-"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["uncertainty_levels"] == [0.0, 0.3] and len(d["bands"]) == 4
    assert fig.read_bytes()[:4] == b"\x89PNG"
    assert main(["robustness", "--env", "Ramp-v0", "--sobol", "--n", "2", "--repeats", "2",
                 "--figure", str(tmp_path / "s.png")]) == 0
    assert "total" in capsys.readouterr().out
    for argv, needle in ([["--levels", "0.1,2"], "--levels"], [["--n", "8"], "--sobol"],
                         [["--base-level", "nope"], "unknown level"],
                         [["--sobol", "--param", "tire.friction=2:1"], "--param"]):
        try:
            code = main(["robustness", "--env", "Ramp-v0", *argv])
        except SystemExit as exc:
            code = exc.code
        assert code == 2
        err = capsys.readouterr().err
        assert needle in err and len(err.strip().splitlines()) == 1, err
