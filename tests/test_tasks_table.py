"""The bindings' task table carries what each task unit of the core says about itself."""

from __future__ import annotations

import json

from rough_terrain_env import _core


def test_tasks_table_names_terms_ends_and_defaults() -> None:
    rows = _core.tasks()
    assert [r["task"] for r in rows] == ["braking", "turning", "bump", "ramp", "ditch"]
    terms = _core.reward_term_names()
    reasons = {r["name"]: r for r in _core.end_reasons()}
    by_task = {r["task"]: r for r in rows}
    for row in rows:
        assert row["id"] == row["task"].capitalize() + "-v0"
        # Terms: a subset of the term names, in term order, always with the common ones.
        assert row["reward_terms"] == [t for t in terms if t in row["reward_terms"]]
        assert {"success", "failure", "time", "control", "impact"} <= set(row["reward_terms"])
        # Ends: codes ascending; the successes are exactly the successful ends.
        codes = [reasons[r]["code"] for r in row["end_reasons"]]
        assert codes == sorted(codes)
        assert row["success"] == [r for r in row["end_reasons"] if reasons[r]["success"]]
        assert {"diverged", "time_limit", "rollover"} <= set(row["end_reasons"])
        config = json.loads(row["default_config_json"])
        assert config == json.loads(_core.env_default_config_json(row["task"]))
        assert config["task"] == row["task"]
    assert by_task["braking"]["success"] == ["stopped", "avoided"]
    assert by_task["turning"]["success"] == ["turn_completed"]
    assert "hazard" in by_task["braking"]["reward_terms"]
    assert {"tracking", "speed"} <= set(by_task["turning"]["reward_terms"])
    for name in ("bump", "ramp", "ditch"):
        assert by_task[name]["success"] == ["cleared"]
        assert "progress" in by_task[name]["reward_terms"]
        assert "collision" not in by_task[name]["end_reasons"]
        assert "stuck" in by_task[name]["end_reasons"]
