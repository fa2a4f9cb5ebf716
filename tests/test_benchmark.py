"""The benchmark suite: its levels, determinism, headroom, outputs, videos and the command."""

import json

import gymnasium as gym
import numpy as np
import pytest

from rough_terrain_env.analysis import benchmark, controllers
from rough_terrain_env.cli import main
from rough_terrain_env.envs import ENV_IDS


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_every_task_has_valid_levels_from_easy_to_hard(env_id):
    levels = benchmark.levels(env_id)
    assert len(levels) >= 4
    assert levels[0].name == "nominal" and levels[-1].name == "hardest"
    assert len({lv.name for lv in levels}) == len({lv.seed for lv in levels}) == len(levels)
    for lv in levels:
        assert lv.episodes == benchmark.DEFAULT_EPISODES
        # The core accepts every level's settings.
        env = gym.make(env_id, **lv.env_kwargs())
        env.reset(seed=lv.seed)
        env.close()
    hardest = levels[-1]
    assert hardest.uncertainty == 0.3 and hardest.sensor_noise
    assert benchmark.level(env_id, 0) is levels[0]
    assert benchmark.level(env_id, "hardest") is hardest
    with pytest.raises(ValueError, match="unknown level 'bogus'"):
        benchmark.level(env_id, "bogus")
    with pytest.raises(ValueError, match="levels 0 to"):
        benchmark.level(env_id, 99)


def test_unmodelled_levels_wait_for_the_effect_library(monkeypatch):
    extra = benchmark.Level("effects", "Unmodelled", "x", seed=9_000,
                            unmodelled={"unmodelled.x.y": 1.0})
    monkeypatch.setitem(benchmark.LEVELS, "bump", (*benchmark.LEVELS["bump"], extra))
    names = [lv.name for lv in benchmark.levels("RoughTerrain/Bump-v0")]
    assert ("effects" in names) == benchmark.has_unmodelled_effects()
    assert extra.env_kwargs()["params"] == {"unmodelled.x.y": 1.0}


def test_a_deterministic_controller_scores_the_same_every_run():
    env_id = "RoughTerrain/Braking-v0"
    runs = [benchmark.run(env_id, [controllers.baseline(env_id)], level_names=["full-lane"],
                          episodes=40, num_envs=n) for n in (8, 8, 3)]
    a, b, c = (r.to_dict() for r in runs)
    for row in a["results"] + b["results"] + c["results"]:
        row["wall_time"] = 0.0
    assert a == b
    # Episode j of a level is seed + j whatever the number of sub-environments.
    assert a == c
    assert a["canonical"] is False and a["overrides"] == {"episodes": 40}


def test_the_hardest_levels_leave_headroom_to_the_baseline():
    # The canonical hardest level of every task: the baseline is far from saturating it (the
    # docs give every level's scores; measured on its 200 episodes: braking 0.16, turning
    # 0.11, bump 0.36, ramp 0.44, ditch 0.35, each interval's top below 0.51).
    for env_id in ENV_IDS:
        lv = benchmark.level(env_id, "hardest")
        s = controllers.evaluate(env_id, controllers.baseline(env_id), cases=lv.cases(),
                                 **lv.env_kwargs())
        assert s.score_interval[1] < 0.6, (env_id, s.score)
        assert s.success_interval[1] < 0.65, (env_id, s.success_rate)


def test_overrides_change_the_levels_and_are_recorded():
    lv = benchmark.level("RoughTerrain/Bump-v0", "fast")
    changed = benchmark.apply_overrides(lv, {"seed": 7, "uncertainty": 0.5, "episodes": 3,
                                             "sensor_noise": True})
    assert (changed.seed, changed.uncertainty, changed.episodes, changed.sensor_noise) == (
        lv.seed + 7, 0.5, 3, True)
    assert changed.config == lv.config
    r = benchmark.run("RoughTerrain/Bump-v0", [controllers.SpeedHold(None)],
                      level_names=[0], episodes=4, num_envs=2, seed=1)
    d = r.to_dict()
    assert d["suite"] == benchmark.SUITE and d["suite_version"] == benchmark.SUITE_VERSION
    assert d["level"] == "nominal" and d["levels"][0]["seed"] == 1_001
    # Bad overrides are named with their value, before any episode runs.
    for bad, needle in (({"episodes": 0}, "episodes must be an integer >= 1, got 0"),
                        ({"episodes": 2.5}, "episodes must be an integer"),
                        ({"seed": -1}, "seed must be an integer >= 0, got -1"),
                        ({"uncertainty": float("nan")}, r"uncertainty .* got nan"),
                        ({"uncertainty": 1.5}, r"uncertainty .* \[0, 1\], got 1.5"),
                        ({"uncertainty": True}, "uncertainty"),
                        ({"speed": 3}, "unknown override 'speed'")):
        with pytest.raises(ValueError, match=needle):
            benchmark.apply_overrides(lv, bad)
    with pytest.raises(ValueError, match="episodes must be"):
        benchmark.run("RoughTerrain/Bump-v0", [controllers.SpeedHold(None)], episodes=0)
    with pytest.raises(ValueError, match="distinct names"):
        benchmark.run("RoughTerrain/Bump-v0", [controllers.SpeedHold(2.0)] * 2, episodes=2)


def test_markdown_figure_and_videos(tmp_path):
    env_id = "RoughTerrain/Ramp-v0"
    bench = [controllers.baseline(env_id), controllers.ConstantThrottle(0.4)]
    r = benchmark.run(env_id, bench, level_names=["nominal", "bigger"], episodes=6,
                      num_envs=3)
    table = benchmark.markdown(r)
    for c in bench:
        assert table.count(f"| {c.name} |") == 3  # the scores' row and one per level
    assert "| controller | nominal | bigger | mean |" in table
    png = benchmark.figure(r, tmp_path / "scores.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    lv = r.levels[1]
    score = r.score_of(bench[0].name, "bigger")
    paths = benchmark.record_videos(env_id, bench[0], lv, score, [0, 4], tmp_path,
                                    num_envs=3, suffix=".gif")
    from PIL import Image

    for path, e in zip(paths, [0, 4], strict=True):
        assert path.suffix == ".gif" and f"_ep{e}" in path.name
        with Image.open(path) as im:
            # The hand-over's frame, then one per control step of the episode.
            ep = score.episode_list[e]
            assert im.n_frames == round(ep.duration / 0.02) + 1
    with pytest.raises(ValueError, match="episodes 0 to 5"):
        benchmark.record_videos(env_id, bench[0], lv, score, [6], tmp_path, num_envs=3)


def test_a_replay_that_meets_other_episodes_is_refused(tmp_path):
    env_id = "RoughTerrain/Bump-v0"
    lv = benchmark.apply_overrides(benchmark.level(env_id, "bigger"), {"episodes": 4})

    class Drifting(controllers.RandomActions):
        calls = 0

        def bind(self, names):
            Drifting.calls += 1
            self._rng = np.random.default_rng(Drifting.calls)

    c = Drifting(name="drifting")
    score = controllers.evaluate(env_id, c, cases=lv.cases(), num_envs=2, **lv.env_kwargs())
    with pytest.raises(RuntimeError, match="deterministic"):
        benchmark.record_videos(env_id, c, lv, score, [0, 1, 2, 3], tmp_path, num_envs=2,
                                suffix=".gif")


def test_the_command_writes_the_suites_json_markdown_and_figure(tmp_path, capsys):
    out = tmp_path / "r.json"
    md = tmp_path / "r.md"
    fig = tmp_path / "r.png"
    assert main(["benchmark", "--env", "Turning-v0", "--level", "nominal", "--level", "4",
                 "--controller", "baseline", "--controller", "random:3", "--episodes", "4",
                 "--num-envs", "2", "--json", str(out), "--markdown", str(md),
                 "--figure", str(fig), "--video", str(tmp_path / "v")]) == 0
    d = json.loads(out.read_text())
    assert {"suite", "env_id", "level", "levels", "results"} <= set(d)
    assert d["env_id"] == "RoughTerrain/Turning-v0" and d["level"] is None
    assert [lv["name"] for lv in d["levels"]] == ["nominal", "hardest"]
    assert len(d["results"]) == 4
    for row in d["results"]:
        assert {"controller", "level", "score", "success_rate", "success_interval",
                "metrics", "failures_by_cause"} <= set(row)
    assert "baseline: nominal turn" in md.read_text()
    assert fig.stat().st_size > 1000
    assert len(list((tmp_path / "v").iterdir())) == 4 == len(d["videos"])
    printed = capsys.readouterr().out
    assert "hardest" in printed and "score" in printed
    # Files are not replaced without --force; bad arguments are one-line errors.
    assert main(["benchmark", "--env", "Turning-v0", "--level", "0", "--episodes", "2",
                 "--json", str(out)]) == 2
    assert "--force" in capsys.readouterr().err
    for argv, needle in ([["--level", "bogus"], "unknown level"],
                         [["--video-episodes", "x"], "--video-episodes"],
                         [["--policy", str(tmp_path / "none.zip")], "--policy"],
                         [["--episodes", "3", "--video", str(tmp_path), "--video-episodes",
                           "5"], "--video-episodes"]):
        try:
            code = main(["benchmark", "--env", "Bump-v0", *argv])
        except SystemExit as exc:
            code = exc.code
        assert code == 2
        err = capsys.readouterr().err
        assert needle in err and len(err.strip().splitlines()) == 1, err
