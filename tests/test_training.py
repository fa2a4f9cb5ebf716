"""The training harness (training/train.py): short PPO and SAC runs that beat a random policy,
checkpoints and resume, the evaluations on the suite, and a saved policy that loads and runs
in the benchmark."""

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from rough_terrain_env.analysis import benchmark, controllers  # noqa: E402
from rough_terrain_env.cli import main  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _script(name):
    """A script of training/ as a module (the folder is not a package)."""
    spec = importlib.util.spec_from_file_location(f"rt_{name}", ROOT / "training" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


train = _script("train")

#: A small, fast version of the shipped configs: the nominal level only, small networks.
QUICK = ['train_levels=["nominal"]', "policy_kwargs.net_arch=[64, 64]", "torch_threads=1"]


def _score(env_id, controller):
    lv = benchmark.apply_overrides(benchmark.level(env_id, "nominal"), {"episodes": 64,
                                                                        "seed": 7})
    return controllers.evaluate(env_id, controller, cases=lv.cases(), **lv.env_kwargs())


def test_every_shipped_config_loads():
    configs = sorted((ROOT / "training" / "configs").glob("*.toml"))
    names = {p.stem for p in configs}
    assert names == {f"{t}_{a}" for t in ("braking", "turning", "bump", "ramp", "ditch")
                     for a in ("ppo", "sac")}
    for path in configs:
        cfg = train.load_config(path)
        task, algo = path.stem.split("_")
        assert cfg["algo"] == algo.upper() and task in cfg["env_id"].lower()
        assert cfg["train_levels"] == [lv.name for lv in benchmark.levels(cfg["env_id"])]


def test_the_resolved_config_reads_back(tmp_path):
    # A run's config.toml is the config it ran with, nested tables (turning's training
    # rewards) and quoted keys included.
    for path in sorted((ROOT / "training" / "configs").glob("*.toml")):
        cfg = train.load_config(path, ['env_config.params."tire.friction"=0.9'])
        resolved = tmp_path / f"{path.stem}.toml"
        resolved.write_text(train._toml(cfg), encoding="utf-8")
        assert train.load_config(resolved) == cfg, path.name
    assert train.load_config(ROOT / "training" / "configs" / "turning_ppo.toml")[
        "env_config"]["rewards"] == {"tracking": 0.1, "failure": 20.0}


def test_config_errors_name_the_key(tmp_path):
    path = ROOT / "training" / "configs" / "bump_ppo.toml"
    for sets, needle in ((["bogus=1"], "'bogus'"), (["evaluation.bogus=1"], "evaluation.bogus"),
                         (['train_levels=["x"]'], "unknown level 'x'"),
                         (['algo="DQN"'], "algo"), (["seed=-1"], "seed"),
                         (["num_envs=0"], "num_envs"), (["initial_action=[1.5, 0.0]"],
                                                         "initial_action")):
        with pytest.raises(train.ConfigError, match=needle):
            train.load_config(path, sets)
    bad = tmp_path / "bad.toml"
    bad.write_text("env_id = [")
    with pytest.raises(train.ConfigError, match="bad.toml"):
        train.load_config(bad)
    # The algorithm's own tables are passed through: the algorithm checks them.
    cfg = train.load_config(path, ["hyperparameters.n_steps=32"])
    assert cfg["hyperparameters"]["n_steps"] == 32 and cfg["hyperparameters"]["n_epochs"] == 5


def test_a_short_ppo_run_beats_random_and_its_policy_round_trips(tmp_path, capsys,
                                                                 monkeypatch):
    out = tmp_path / "ppo"
    # Without TensorBoard nothing is written outside --out (SB3's default logger would make
    # an SB3-<date> folder in the temporary directory).
    import tempfile

    scratch = tmp_path / "tmp"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    monkeypatch.delenv("SB3_LOGDIR", raising=False)
    cfg = train.load_config(ROOT / "training" / "configs" / "ramp_ppo.toml", [
        *QUICK, "timesteps=20000", "num_envs=16", "hyperparameters.batch_size=256",
        "evaluation.every=10000", "evaluation.episodes=8", "evaluation.levels=[\"nominal\"]",
        "evaluation.video=true",
        "checkpoints.every=4000", "checkpoints.keep=2"])
    final = train.train(cfg, out, progress_bar=False, tensorboard=False)
    assert final == out / "model.zip"
    for name in ("model.zip", "best_model.zip", "vecnormalize.pkl", "config.toml", "run.json",
                 "monitor.csv"):
        assert (out / name).exists(), name
    evals = [json.loads(line) for line in (out / "evaluations.jsonl").read_text().splitlines()]
    # Every 10,000 steps (at the first step past it) and once at the end of the budget.
    assert [e["steps"] for e in evals] == [10000, 20000, 20480]
    assert set(evals[0]["levels"]) == {"nominal"}
    # Each evaluation recorded its level's first episode.
    assert [len(list((out / "videos" / f"{n}_steps").iterdir())) for n in (10000, 20000)] == [
        1, 1]
    assert len(train.checkpoints(out / "checkpoints")) == 2  # keep = 2
    assert not list(scratch.glob("SB3-*"))
    env_id = cfg["env_id"]
    policy = controllers.load_policy(final)
    assert policy.meta["algo"] == "PPO" and policy.meta["env_id"] == env_id
    # Measured: 1.0 against random's 0.42 on these 64 episodes (baseline 0.90); 20 s.
    trained, rand = _score(env_id, policy), _score(env_id, controllers.RandomActions(0))
    assert trained.score > rand.score + 0.3
    assert trained.score_interval[0] > rand.score_interval[1]
    # The zip alone is the policy: the same actions as the model with the training
    # statistics, and as stable-baselines3's own layout (vecnormalize.pkl beside the zip).
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    obs = np.random.default_rng(0).normal(size=(16, 67)).astype(np.float32) * 2
    model = PPO.load(final, device="cpu")
    stats = VecNormalize.load(str(out / "vecnormalize.pkl"), train.make_env(cfg))
    expected = model.predict(stats.normalize_obs(obs), deterministic=True)[0]
    np.testing.assert_array_equal(policy(obs), expected)
    sb3_layout = tmp_path / "plain"
    sb3_layout.mkdir()
    model.save(sb3_layout / "model.zip")
    (sb3_layout / "vecnormalize.pkl").write_bytes((out / "vecnormalize.pkl").read_bytes())
    np.testing.assert_array_equal(controllers.load_policy(sb3_layout / "model.zip")(obs),
                                  expected)
    # ... and it runs in the benchmark command.
    assert main(["benchmark", "--env", "Ramp-v0", "--level", "0", "--episodes", "8",
                 "--policy", str(final), "--json", "-"]) == 0
    row = json.loads(capsys.readouterr().out)["results"][0]
    assert row["controller"] == "PPO Ramp-v0 model" and row["episodes"] == 8
    # Resume: from the newest checkpoint to a larger budget.
    more = train.load_config(ROOT / "training" / "configs" / "ramp_ppo.toml", [
        *QUICK, "timesteps=24000", "num_envs=16", "hyperparameters.batch_size=256",
        "evaluation.every=0", "checkpoints.every=4000", "checkpoints.keep=2"])
    with pytest.raises(SystemExit, match="--resume"):
        train.train(more, out, progress_bar=False, tensorboard=False)
    newest = train.checkpoints(out / "checkpoints")[-1][0]
    assert newest == 20000
    train.train(more, out, resume=True, progress_bar=False, tensorboard=False)
    runs = json.loads((out / "run.json").read_text())
    assert [r["from_steps"] for r in runs] == [0, newest]
    assert runs[1]["to_steps"] >= 24000 and controllers.load_policy(final).meta["steps"] >= 24000


def test_a_short_sac_run_beats_random(tmp_path):
    out = tmp_path / "sac"
    cfg = train.load_config(ROOT / "training" / "configs" / "ramp_sac.toml", [
        *QUICK, "timesteps=6000", "num_envs=8", "hyperparameters.learning_starts=1000",
        "hyperparameters.gradient_steps=4", "hyperparameters.learning_rate=1e-3",
        "hyperparameters.batch_size=128", "evaluation.every=0", "checkpoints.every=0"])
    final = train.train(cfg, out, progress_bar=False, tensorboard=False)
    policy = controllers.load_policy(final)
    assert policy.meta["algo"] == "SAC"
    # Measured: 0.58 against random's 0.42 (64 episodes; 6,000 steps, 40 s here).
    trained, rand = _score(cfg["env_id"], policy), _score(cfg["env_id"],
                                                          controllers.RandomActions(0))
    assert trained.score > rand.score + 0.1


def test_the_concatenated_env_keeps_each_groups_episodes():
    from rough_terrain_env.envs.sb3 import make_sb3_concat_env, make_sb3_vec_env

    fast = benchmark.level("RoughTerrain/Bump-v0", "fast").env_kwargs()
    env = make_sb3_concat_env("RoughTerrain/Bump-v0", [(2, {}), (3, fast)], seed=100)
    alone = make_sb3_vec_env("RoughTerrain/Bump-v0", 3, seed=102, **fast)
    assert env.num_envs == 5
    obs = env.reset()
    np.testing.assert_array_equal(obs[2:], alone.reset())
    actions = np.tile([0.6, 0.0], (5, 1)).astype(np.float32)
    for _ in range(60):
        o, r, d, infos = env.step(actions)
        oa, ra, da, ia = alone.step(actions[2:])
        np.testing.assert_array_equal(o[2:], oa)
        np.testing.assert_array_equal(r[2:], ra)
        assert [i["end_reason"] for i in infos[2:]] == [i["end_reason"] for i in ia]
    assert env.get_attr("num_envs") == [2, 2, 3, 3, 3]
    env.close()
    alone.close()


def test_env_config_reaches_every_training_group_over_its_level():
    cfg = train.load_config(ROOT / "training" / "configs" / "braking_ppo.toml",
                            ["env_config.rewards.failure=20.0", "num_envs=10"])
    groups = train.train_groups(cfg)
    assert [n for n, _ in groups] == [2, 2, 2, 2, 2]
    levels = benchmark.levels(cfg["env_id"])
    for (_, kwargs), lv in zip(groups, levels, strict=True):
        assert kwargs["config"]["rewards"] == {"failure": 20.0}
        for key, value in lv.config.items():
            assert kwargs["config"][key] == value
    # The levels themselves are untouched (the evaluations use them as they are).
    assert "rewards" not in benchmark.level(cfg["env_id"], "hardest").env_kwargs()["config"]


@pytest.mark.parametrize("algo", ["PPO", "SAC"])
def test_initial_action_starts_the_policy_at_a_fixed_controller(algo):
    from stable_baselines3 import PPO, SAC

    cfg = train.load_config(ROOT / "training" / "configs" / f"ramp_{algo.lower()}.toml",
                            [*QUICK, "num_envs=4"])
    env = train.make_env(cfg)
    try:
        model = {"PPO": PPO, "SAC": SAC}[algo]("MlpPolicy", env, seed=0, device="cpu")
        obs = np.random.default_rng(1).normal(size=(32, *env.observation_space.shape))
        before, _ = model.predict(obs, deterministic=True)
        assert np.ptp(before, axis=0).max() > 1e-3  # SB3's own start depends on the state
        train.set_initial_action(model, [1.0, -0.25])
        after, _ = model.predict(obs, deterministic=True)
        np.testing.assert_allclose(after, np.tile([1.0, -0.25], (32, 1)), atol=5e-3)
        with pytest.raises(train.ConfigError, match="expected 2 values"):
            train.set_initial_action(model, [1.0])
    finally:
        env.close()


def test_curves_of_runs_of_different_tasks_share_panels_by_level_place(tmp_path):
    curves = _script("curves")

    def run(name, levels, scores):
        folder = tmp_path / name
        folder.mkdir()
        rows = [{"steps": 1000 * (k + 1), "mean_score": float(np.mean(s)),
                 "levels": {lv: {"score": v} for lv, v in zip(levels, s, strict=True)}}
                for k, s in enumerate(scores)]
        (folder / "evaluations.jsonl").write_text("\n".join(json.dumps(r) for r in rows))
        return folder

    runs = {r.name: curves.load(r) for r in (
        run("braking_ppo", ["nominal", "rough-fast", "hardest"],
            [[0.5, 0.2, 0.1], [0.9, 0.6, 0.3]]),
        run("bump_ppo", ["nominal", "fast", "hardest"], [[1.0, 0.9, 0.4]]))}
    assert curves.columns(runs) == ["nominal", "rough-fast / fast", "hardest"]
    table = curves.markdown(runs)
    assert "| braking_ppo | 2,000 | 0.90 | 0.60 | 0.30 | 0.60 |" in table
    assert "| bump_ppo | 1,000 | 1.00 | 0.90 | 0.40 | 0.77 |" in table
    assert curves.figure(runs, tmp_path / "c.png").stat().st_size > 0
    runs["short"] = curves.load(run("short", ["nominal"], [[1.0]]))
    with pytest.raises(SystemExit, match="different numbers of levels"):
        curves.columns(runs)
