"""The blind check: the diagnosis on data whose cause it is not told, scored against the truth.

Each case is drawn and written by a separate process (``python -m
rough_terrain_env.sim2real.blind draw ...``): it draws the case's class and cause from the
case's seed, writes the field dataset with the twin, writes the truth to a file outside the
dataset, and writes the one thing the diagnosis is allowed to know beside the files: which
effects the candidate library lacks for that case (``library.json``, the out-of-library
class). The diagnosis then sees only the dataset folder and that list; the scorer reads the
truth afterwards.

Classes:

- ``in_library``: one effect of the library at a random magnitude (log-uniform over 0.5-2
  times its default; a signed parameter gets a random sign; a frequency a uniform draw over the
  logger's band);
- ``none``: no effect (only the nuisances: the robot's own parameter scatter, speeds, logger
  start, sensor noise);
- ``out_of_library``: an effect of the library at a random magnitude, left out of the candidate
  library for that case;
- ``fault``: a fault outside every model (a sensor scale error, a vibration, a logger clock
  that runs fast), which must not be attributed to a physical effect.

After the cases, the known-effect checks (:func:`known_effect_checks`) on data made with the
thesis's own drive, ``constant_throttle``: left out of the library it must stay unexplained in
``ax`` after the contact; restored it must be attributed; fitted on each obstacle's slower speed
sets it must be attributed on the fastest.

Scores (per class): top-1 accuracy and the truth inside the reported ambiguity set for the
in-library cases whose effect is testable (the true effect at its true parameters, the factors
refitted, would pass the diagnosis's own bar: a held-out gain whose lower bound is above zero at
the level corrected for the library's size, and at least ``Options.min_gain``), the median
relative error of the fitted parameters, the held-out shrinkage against the true effect's, the
false-attribution rate on no-effect data, the rate at which out-of-library cases whose effect
is testable (the same test) are kept unexplained with cells holding the true effect's channel
and band (and, beside it, the rate over every out-of-library case, and the attributions made
where the effect is not testable), and the faults attributed to no physical effect.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

#: The classes, in the order cases cycle through them.
CLASSES = ("in_library", "none", "out_of_library", "fault")

#: Effect kinds that are physical (the ones a fault must never be attributed to).
PHYSICAL = ("drive", "chassis", "tire", "terrain")


#: The known effect of the built-in checks: the thesis's own drive (sections 3.2-3.6).
KNOWN_EFFECT = "constant_throttle"


def draw(seed: int, klass: str, library: Sequence[str] | None = None) -> dict[str, Any]:
    """The cause of case ``seed`` of class ``klass`` (or ``known``: :data:`KNOWN_EFFECT` at its
    default): effects (name, params), faults, the effects left out of the library, and the
    twin's seed. Effects are drawn from ``library`` (default: the whole registry)."""
    from rough_terrain_env.sim2real import twin

    rng = np.random.default_rng([seed, 0xB11D])
    registry = [e for e in twin.effect_registry() if library is None or e["name"] in library]
    if not registry:
        raise ValueError(f"library: no known effect among {list(library or [])}")
    effects: list[dict[str, Any]] = []
    faults: list[dict[str, Any]] = []
    exclude: list[str] = []
    if klass in ("in_library", "out_of_library"):
        e = registry[int(rng.integers(len(registry)))]
        params = {}
        for p in e["params"]:
            lo, hi, default = float(p["min"]), float(p["max"]), float(p["default"])
            if p["unit"] == "Hz":
                v = float(rng.uniform(35.0, 85.0))
            else:
                v = default * float(np.exp(rng.uniform(math.log(0.5), math.log(2.0))))
                if lo < 0.0 and rng.random() < 0.5:
                    v = -v
            params[p["name"]] = float(np.clip(v, lo, hi))
        effects.append({"name": e["name"], "params": params})
        if klass == "out_of_library":
            exclude.append(e["name"])
    elif klass == "fault":
        name = list(twin.FAULTS)[int(rng.integers(len(twin.FAULTS)))]
        values = dict(twin.FAULTS[name])
        for k, v in values.items():
            if isinstance(v, float):
                values[k] = v if k == "frequency" else (
                    1.0 + (v - 1.0) * float(rng.uniform(0.7, 1.3)) if k == "factor"
                    else v * float(rng.uniform(0.7, 1.3)))
        if name == "scale":
            values["channel"] = ("ax", "az")[int(rng.integers(2))]
        faults.append({"name": name, "params": values})
    elif klass == "known":
        e = next(e for e in twin.effect_registry() if e["name"] == KNOWN_EFFECT)
        effects.append({"name": KNOWN_EFFECT,
                        "params": {p["name"]: float(p["default"]) for p in e["params"]}})
    elif klass != "none":
        raise ValueError(f"unknown class {klass!r}; expected one of {(*CLASSES, 'known')}")
    return {"class": klass, "effects": effects, "faults": faults, "exclude": exclude,
            "twin_seed": int(rng.integers(0, 2**31))}


def write_case(seed: int, klass: str, out: Path, truth: Path, library: Path,
               experiment: str = "thesis", candidates: Sequence[str] | None = None) -> None:
    """The separate process's job: draw the case, write the dataset, the truth, the library."""
    from rough_terrain_env.sim2real import twin

    case = draw(seed, klass, candidates)
    effects = [twin.EffectChoice(e["name"], e["params"]) for e in case["effects"]]
    faults = [twin.FaultChoice(f["name"], f["params"]) for f in case["faults"]]
    t = twin.make(out, seed=case["twin_seed"], experiment=experiment, effects=effects,
                  faults=faults)
    truth.write_text(json.dumps({"case": case, "twin": t.to_dict()}, indent=1))
    library.write_text(json.dumps({"exclude": case["exclude"]}))


@dataclass
class CaseScore:
    """How the diagnosis did on one case."""

    seed: int
    klass: str
    truth: list[str]
    accepted: list[str]
    ambiguous: list[str]
    unexplained: bool
    top1: bool | None
    in_ambiguity: bool | None
    param_error: float | None
    shrinkage_ratio: float | None
    testable: bool | None
    right_cells: bool | None
    false_attribution: bool | None
    wall_time: float
    #: The diagnosis's error, for a case it could not finish.
    error: str | None = None
    #: The diagnosis's systematic gap and its lower bound.
    systematic_gap: tuple[float, float] | None = None
    #: Out of library and attributed: the accepted effects follow the held-out trials as
    #: closely as the true effect does (their per-trial gaps' paired difference is not
    #: significantly above 0): a stand-in these data cannot tell from the cause.
    lookalike: bool | None = None
    #: Out of library: a candidate for the left-out effect would pass the acceptance bar
    #: (the in-library class's testability; the rule for this class until 2026-12-25).
    candidate_testable: bool | None = None


def _true_effects(truth: dict[str, Any]) -> dict[str, float]:
    """The case's effects as model overrides."""
    return {f"unmodelled.{e['name']}.{k}": v for e in truth["case"]["effects"]
            for k, v in e["params"].items()}


def _true_cell(truth: dict[str, Any], folder: Path, opts: Any) -> tuple[str, tuple[float, float]]:
    """Channel and band of the largest cell of the true effect's change of the traces."""
    from rough_terrain_env.sim2real import cells
    from rough_terrain_env.sim2real.diagnose import engine_for
    from rough_terrain_env.sim2real.model import Point

    eng = engine_for(folder, opts)
    idx = eng.test
    base = eng.simulate(Point(), idx)
    moved = eng.simulate(Point(effects=_true_effects(truth)), idx)
    total = np.zeros((3, len(cells.BANDS_HZ)))
    for b, m, i in zip(base, moved, idx, strict=True):
        diff = (m.x - b.x) / np.sqrt(eng.scale(i))
        total += np.einsum("bct->cb", cells.band_components(diff, eng.dt) ** 2)
    c, k = np.unravel_index(int(np.argmax(total)), total.shape)
    lo, hi = cells.band_label(cells.BANDS_HZ[k], eng.dt)
    return ("ax", "ay", "az")[c], (lo, hi)


def score_case(seed: int, klass: str, folder: Path, truth: dict[str, Any], result: Any,
               opts: Any, wall: float) -> CaseScore:
    """Scores one diagnosed case against its truth."""
    from rough_terrain_env.sim2real import gap, twin
    from rough_terrain_env.sim2real.diagnose import heldout_gap

    kinds = {e["name"]: e["kind"] for e in twin.effect_registry()}
    true_names = [e["name"] for e in truth["case"]["effects"]]
    amb: list[str] = next((s for s in result.ambiguous
                           if result.accepted and result.accepted[0] in s), [])
    s = CaseScore(seed, klass, true_names, list(result.accepted), list(amb),
                  bool(result.unexplained), None, None, None, None, None, None, None, wall)
    if result.systematic_gap is not None:
        s.systematic_gap = (result.systematic_gap.value, result.systematic_gap.interval[0])
    if klass == "none":
        s.false_attribution = bool(result.accepted)
    elif klass == "fault":
        s.false_attribution = any(kinds.get(n) in PHYSICAL for n in result.accepted)
    # Testable: the true effect, known exactly, would pass the diagnosis's own bar against a
    # library of this size (with the effect in it).
    tests = len(kinds) - len(set(result.excluded_effects) - set(true_names))
    if klass == "in_library":
        true = truth["case"]["effects"][0]
        known = heldout_gap(folder, _true_effects(truth), opts, tests)
        s.testable = known.passes
        s.top1 = bool(result.accepted) and result.accepted[0] == true["name"]
        s.in_ambiguity = s.top1 or true["name"] in amb
        fitted = next((a for a in result.attribution if a.effect == true["name"]), None)
        if fitted is not None:
            errs = [abs(fitted.params[k] - v) / max(abs(v), 1e-12)
                    for k, v in true["params"].items()]
            s.param_error = float(np.median(errs))
        shrink_true = known.control.value - known.with_effect.value
        shrink = result.gap_control.value - result.gap_after.value
        s.shrinkage_ratio = float(shrink / shrink_true) if shrink_true > 0 else None
    elif klass == "out_of_library":
        # Testable: the departure the left-out effect leaves once the factors are refitted
        # (the control's gap or systematic gap less the true model's) clears the unexplained
        # verdict's bar on either scale. Below it, the effect hides in what the field's
        # repeatability and the robot's own parameter scatter leave, and "no significant
        # gap" is the right answer. Whether a candidate with its signature would find it
        # (the in-library rule) is not the question here: the library lacks it.
        known = heldout_gap(folder, _true_effects(truth), opts, tests)
        s.candidate_testable = known.passes
        shared = (known.systematic_control.value - known.systematic_with_effect.value
                  if known.systematic_control and known.systematic_with_effect else 0.0)
        s.testable = bool(known.control.value - known.with_effect.value > opts.unexplained_gap
                          or shared > opts.unexplained_systematic)
        channel, band = _true_cell(truth, folder, opts)
        kept = not result.accepted and result.unexplained
        s.false_attribution = bool(result.accepted)
        if result.accepted:
            files = sorted(result.gap_after.per_trial)
            worse = np.array([result.gap_after.per_trial[f] - known.with_effect.per_trial[f]
                              for f in files])
            _, lo, _ = gap.bootstrap_mean(worse, level=opts.level, resamples=opts.resamples,
                                          seed=opts.seed)
            s.lookalike = bool(lo <= 0.0)
        cells_ = result.unexplained_cells[:3]
        s.right_cells = kept and any(c.channel == channel and tuple(c.band) == band
                                     for c in cells_)
    return s


def failed_case(seed: int, klass: str, truth: dict[str, Any], exc: Exception,
                wall: float) -> CaseScore:
    """A case whose diagnosis raised: scored as a miss (no attribution, nothing unexplained)
    with the error kept."""
    names = [e["name"] for e in truth["case"]["effects"]]
    miss = False if klass in ("in_library", "out_of_library") else None
    s = CaseScore(seed, klass, names, [], [], False, miss, miss, None, None, None, miss, None,
                  wall)
    s.error = f"{type(exc).__name__}: {exc}"
    return s


def _rate(values: Sequence[bool | None]) -> dict[str, Any]:
    v = [x for x in values if x is not None]
    return {"rate": (sum(v) / len(v)) if v else None, "n": len(v)}


def summarise(scores: Sequence[CaseScore]) -> dict[str, Any]:
    """Per-class rates against the issue's targets."""
    by = {k: [s for s in scores if s.klass == k] for k in CLASSES}
    testable = [s for s in by["in_library"] if s.testable]
    ool_testable = [s for s in by["out_of_library"] if s.testable]
    errs = [s.param_error for s in testable if s.param_error is not None and s.top1]
    shrink = [s.shrinkage_ratio for s in testable if s.shrinkage_ratio is not None and s.top1]
    return {
        "cases": len(scores),
        "in_library": {"cases": len(by["in_library"]), "testable": len(testable),
                       "top1": _rate([s.top1 for s in testable]),
                       "in_ambiguity_set": _rate([s.in_ambiguity for s in testable]),
                       "median_param_error": float(np.median(errs)) if errs else None,
                       "median_shrinkage_ratio": float(np.median(shrink)) if shrink else None},
        "none": {"false_attribution": _rate([s.false_attribution for s in by["none"]])},
        "out_of_library": {
            "cases": len(by["out_of_library"]), "testable": len(ool_testable),
            "kept_unexplained": _rate([(not s.accepted) and s.unexplained
                                       for s in ool_testable]),
            "right_cells": _rate([s.right_cells for s in ool_testable]),
            "kept_unexplained_all": _rate([(not s.accepted) and s.unexplained
                                           for s in by["out_of_library"]]),
            "attributed_not_testable": _rate([bool(s.accepted) for s in by["out_of_library"]
                                              if s.testable is False]),
            "attributed_to_lookalike": _rate([s.lookalike is True for s in ool_testable]),
            "kept_unexplained_candidate_testable": _rate(
                [(not s.accepted) and s.unexplained for s in by["out_of_library"]
                 if s.candidate_testable])},
        "fault": {"attributed_to_physical": _rate([s.false_attribution for s in by["fault"]])},
        "targets": {"false_attribution_max": 0.05, "top1_min": 0.9, "in_ambiguity_min": 0.98,
                    "param_error_max": 0.15, "shrinkage_min": 0.8,
                    "kept_unexplained_min": 0.8, "right_cells_min": 0.8},
        "errors": [{"seed": s.seed, "class": s.klass, "error": s.error}
                   for s in scores if s.error is not None],
        "details": [asdict(s) for s in scores],
    }


def _write(root: Path, case_seed: int, klass: str, experiment: str,
           library: Sequence[str] | None) -> tuple[Path, Path, list[str]]:
    """Has a separate process draw and write one case; returns its folder, its truth file and
    the effects left out of its candidate library."""
    out = root / f"case_{klass}_{case_seed}"
    truth_file = root / f"truth_{klass}_{case_seed}.json"
    lib_file = root / f"library_{klass}_{case_seed}.json"
    cmd = [sys.executable, "-m", "rough_terrain_env.sim2real.blind", "draw", "--seed",
           str(case_seed), "--class", klass, "--out", str(out), "--truth", str(truth_file),
           "--library", str(lib_file), "--experiment", experiment]
    for name in library or ():
        cmd += ["--candidate", name]
    # From the temporary folder: `-m` puts the working directory first on sys.path, and a
    # source checkout there (without the compiled extension) would shadow the installed package.
    subprocess.run(cmd, check=True, cwd=root)
    return out, truth_file, json.loads(lib_file.read_text())["exclude"]


def _excluded(library: Sequence[str] | None) -> list[str]:
    """The registry's effects outside ``library`` (None: none)."""
    from rough_terrain_env.sim2real import twin

    if library is None:
        return []
    names = [e["name"] for e in twin.effect_registry()]
    unknown = sorted(set(library) - set(names))
    if unknown:
        raise ValueError(f"library: unknown effects {unknown}")
    return [n for n in names if n not in library]


def known_effect_checks(root: Path, *, seed: int, opts: Any, experiment: str,
                        library: Sequence[str] | None, progress: bool) -> dict[str, Any]:
    """The built-in checks on data made with :data:`KNOWN_EFFECT`: left out of the library,
    the gap must stay unexplained in ``ax`` after the contact; restored, it must be attributed;
    fitted on each obstacle's slower sets, it must be attributed on the fastest."""
    from dataclasses import replace

    from rough_terrain_env.sim2real.diagnose import diagnose

    base = _excluded(library)
    out, _, _ = _write(root, seed * 100_003 + 99_991, "known", experiment, library)
    runs = {"left_out": (base + [KNOWN_EFFECT], opts),
            "restored": ([n for n in base if n != KNOWN_EFFECT], opts),
            "held_out_speed": ([n for n in base if n != KNOWN_EFFECT],
                               replace(opts, split="speed"))}
    checks: dict[str, Any] = {}
    for name, (exclude, o) in runs.items():
        t0 = time.perf_counter()
        r = diagnose(out, exclude=exclude, options=o)
        if name == "left_out":
            cells_ = r.unexplained_cells[:3]
            passed = (not r.accepted and r.unexplained
                      and any(c.channel == "ax" and c.window[0] >= 0.0 for c in cells_))
        else:
            passed = bool(r.accepted) and r.accepted[0] == KNOWN_EFFECT
        checks[name] = {"passed": bool(passed), "accepted": list(r.accepted),
                        "unexplained": bool(r.unexplained),
                        "cells": [[c.channel, c.phase, list(c.window), list(c.band)]
                                  for c in r.unexplained_cells[:3]],
                        "gap_after": r.gap_after.value, "wall_time": time.perf_counter() - t0}
        if progress:
            print(f"[blind check {name}] accepted {r.accepted or '-'}, unexplained "
                  f"{r.unexplained}: {'pass' if passed else 'FAIL'}", file=sys.stderr)
    return checks


def run(*, cases: int, seed: int = 0, threads: int | None = None, progress: bool = True,
        classes: Sequence[str] = CLASSES, experiment: str = "thesis",
        library: Sequence[str] | None = None, checks: bool = True) -> dict[str, Any]:
    """``cases`` per class, every case drawn and written by a separate process, diagnosed from
    its files only with the candidate ``library`` (default: every effect) less the case's
    left-out effect; then the known-effect checks (:func:`known_effect_checks`)."""
    from rough_terrain_env.sim2real.diagnose import Options, diagnose

    opts = Options(threads=threads, seed=seed)
    base = _excluded(library)
    scores: list[CaseScore] = []
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="rt-blind-") as tmp:
        root = Path(tmp)
        for k in range(cases):
            for klass in classes:
                case_seed = seed * 100_003 + k * len(CLASSES) + CLASSES.index(klass)
                out, truth_file, exclude = _write(root, case_seed, klass, experiment, library)
                t0 = time.perf_counter()
                truth = json.loads(truth_file.read_text())
                try:
                    result = diagnose(out, exclude=base + exclude, options=opts)
                    score = score_case(case_seed, klass, out, truth, result, opts,
                                       time.perf_counter() - t0)
                except (ValueError, RuntimeError) as exc:
                    # One case that fails is a result of the check, not the end of it.
                    score = failed_case(case_seed, klass, truth, exc, time.perf_counter() - t0)
                scores.append(score)
                if progress:
                    s = scores[-1]
                    print(f"[blind {len(scores)}/{cases * len(classes)}] {klass}: truth "
                          f"{s.truth or '-'}, accepted {s.accepted or '-'}, unexplained "
                          f"{s.unexplained} ({s.wall_time:.0f} s)"
                          + (f"; error: {s.error}" if s.error else ""), file=sys.stderr)
        summary = summarise(scores)
        summary["experiment"] = experiment
        summary["library"] = list(library) if library is not None else "all"
        if checks:
            summary["checks"] = known_effect_checks(root, seed=seed, opts=opts,
                                                    experiment=experiment, library=library,
                                                    progress=progress)
    summary["wall_time"] = time.perf_counter() - start
    return summary


def format_text(summary: dict[str, Any]) -> str:
    """The summary against the targets."""
    def r(d: dict[str, Any]) -> str:
        return "n/a" if d["rate"] is None else f"{d['rate']:.0%} of {d['n']}"
    il = summary["in_library"]
    ol = summary["out_of_library"]
    return "\n".join([
        f"blind check: {summary['cases']} cases in {summary.get('wall_time', 0):.0f} s",
        f"  in-library ({il['testable']} testable of {il['cases']}): top-1 {r(il['top1'])} "
        f"(target 90 %), truth in ambiguity set {r(il['in_ambiguity_set'])} (98 %), median "
        f"parameter error {il['median_param_error']} (15 %), median shrinkage ratio "
        f"{il['median_shrinkage_ratio']} (0.8)",
        f"  no effect: false attribution {r(summary['none']['false_attribution'])} (5 %)",
        f"  out of library ({ol['testable']} testable of {ol['cases']}): kept unexplained "
        f"{r(ol['kept_unexplained'])} (80 %), right cells {r(ol['right_cells'])} (80 %); "
        f"of the testable, attributed to a stand-in that follows the trials as the cause does "
        f"{r(ol['attributed_to_lookalike'])}; of all, kept unexplained "
        f"{r(ol['kept_unexplained_all'])}, where a candidate for the effect would pass "
        f"{r(ol['kept_unexplained_candidate_testable'])}; attributed where not testable "
        f"{r(ol['attributed_not_testable'])}",
        *([f"  {len(summary['errors'])} cases the diagnosis could not finish: "
            + "; ".join(f"{e['class']} {e['seed']}: {e['error']}" for e in summary["errors"])]
          if summary.get("errors") else []),
        f"  faults: attributed to a physical effect "
        f"{r(summary['fault']['attributed_to_physical'])}",
        *[f"  check {name}: {'pass' if c['passed'] else 'FAIL'} (accepted "
          f"{', '.join(c['accepted']) or '-'}, unexplained {c['unexplained']})"
          for name, c in summary.get("checks", {}).items()]])


def _main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m rough_terrain_env.sim2real.blind")
    sub = parser.add_subparsers(dest="cmd", required=True)
    d = sub.add_parser("draw", help="draw and write one case (the separate process)")
    d.add_argument("--seed", type=int, required=True)
    d.add_argument("--class", dest="klass", choices=(*CLASSES, "known"), required=True)
    d.add_argument("--out", type=Path, required=True)
    d.add_argument("--truth", type=Path, required=True)
    d.add_argument("--library", type=Path, required=True)
    d.add_argument("--experiment", default="thesis")
    d.add_argument("--candidate", action="append", default=None,
                   help="an effect of the candidate library (repeatable; default: all)")
    args = parser.parse_args(argv)
    write_case(args.seed, args.klass, args.out, args.truth, args.library, args.experiment,
               args.candidate)
    return 0


if __name__ == "__main__":
    raise SystemExit(_main())
