"""The shipped policies (``training/policies/<task>_<algo>.zip``) load on their own and beat
their task's baseline on the suite's ``hardest`` level with non-overlapping
intervals, on episodes other than the suite's (the full table is in docs/validation.md)."""

from __future__ import annotations

from pathlib import Path

import pytest

from rough_terrain_env.analysis import benchmark
from rough_terrain_env.analysis import controllers as ctl

POLICIES = sorted((Path(__file__).resolve().parents[1] / "training" / "policies").glob("*.zip"))
#: Episodes of the check: the suite's own level size. A 95 % interval on 80 episodes spans
#: about +-0.1, wider than half the ramp's lead where success is capped near 70 %.
EPISODES = 200
ENV_OF = {"braking": "Braking-v0", "turning": "Turning-v0", "bump": "Bump-v0",
          "ramp": "Ramp-v0", "ditch": "Ditch-v0"}


def test_every_shipped_policy_is_named_after_its_task_and_algorithm() -> None:
    assert POLICIES, "no shipped policy"
    for p in POLICIES:
        task, _, algo = p.stem.partition("_")
        assert task in ENV_OF and algo in ("ppo", "sac"), p.name


@pytest.mark.parametrize("path", POLICIES, ids=[p.stem for p in POLICIES])
def test_a_shipped_policy_beats_its_baseline_on_unseen_episodes(path: Path) -> None:
    env_id = "RoughTerrain/" + ENV_OF[path.stem.partition("_")[0]]
    policy = ctl.load_policy(path)
    base = ctl.baseline(env_id)
    result = benchmark.run(env_id, [base, policy], level_names=["hardest"], episodes=EPISODES,
                           seed=424242)
    score = {r.score.controller: r.score for r in result.results}
    assert benchmark.beats(score[policy.name], score[base.name]), score
