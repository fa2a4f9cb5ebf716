"""The thesis scorecard: each headline finding of chapters 3 and 4, the thesis's statement or
value, this project's on the same design, and a verdict; for each departure, the cause found by
switching one unstated assumption at a time, with how far the departure shrinks.

The switches (:data:`SWITCHES`) are the assumptions the thesis leaves open: the tire model's
combined-slip weights and how friction enters it, the study terrain's amplitude, grid and how D
enters eq. 2.3's noise (:data:`~rough_terrain_env.analysis.study_engine.PIVOT_PASS`), and the
factor ranges. Each
finding that departs is rerun with every switch alone; :data:`PRESETS` names the closest joint
set, which the scorecard evaluates on every finding too. Nothing here changes a default.

A departure is measured in the finding's own unit (``departure``: 0 or less where the
finding holds), so that "shrinks" has one meaning: the switch's departure against the
default's. Verdicts: ``reproduced`` (departure <= 0), ``departs`` otherwise.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from rough_terrain_env import maneuvers
from rough_terrain_env.analysis import obstacle_runs

# The studies' modules (SALib, scipy) load in the functions that run them, so that the
# command-line parser can read PRESETS quickly.

Verdict = Literal["reproduced", "departs"]


@dataclass(frozen=True)
class Sizes:
    """Sample sizes of one scorecard."""

    sobol_n: int
    band_n: int
    convergence_repeats: int


QUICK = Sizes(sobol_n=64, band_n=100, convergence_repeats=10)
FULL = Sizes(sobol_n=512, band_n=300, convergence_repeats=50)


@dataclass(frozen=True)
class Switch:
    """One unstated assumption changed: what it is, and the study options that change it."""

    name: str
    what: str
    effects: Mapping[str, bool] = field(default_factory=dict)
    terrain: Mapping[str, Any] = field(default_factory=dict)
    factor_range: float | Mapping[str, float] | None = None

    def sobol_options(self) -> dict[str, Any]:
        """Keyword arguments of :func:`sobol.maneuver_study`."""
        out: dict[str, Any] = {"effects": dict(self.effects),
                               "terrain_settings": dict(self.terrain)}
        if self.factor_range is not None:
            out["factor_range"] = self.factor_range
        return out

    def uncertainty_options(self) -> dict[str, Any]:
        """Keyword arguments of :func:`uncertainty.study` (factor ranges do not enter it)."""
        return {"effects": dict(self.effects), "terrain_settings": dict(self.terrain)}


def combine(name: str, switches: Sequence[Switch]) -> Switch:
    """Several switches at once (later ones win where two change the same setting)."""
    effects: dict[str, bool] = {}
    terrain: dict[str, Any] = {}
    ranges: dict[str, float] = {}
    single: float | None = None
    for s in switches:
        effects.update(s.effects)
        terrain.update(s.terrain)
        if isinstance(s.factor_range, Mapping):
            ranges.update(s.factor_range)
        elif s.factor_range is not None:
            single = s.factor_range
    if single is not None and ranges:
        raise ValueError(f"{name}: one range for all factors and per-factor ranges together")
    fr: float | Mapping[str, float] | None = ranges or single
    return Switch(name, "; ".join(s.what for s in switches), effects, terrain, fr)


NOMINAL = Switch("default", "the project's defaults")

#: The assumptions switched one at a time.
SWITCHES: tuple[Switch, ...] = (
    Switch("pure_slip", "tire model: the Magic Formula's combined-slip weights off (a locked "
           "tire keeps its side force)", effects={"combined_slip": False}),
    Switch("amplitude_0.02", "study terrain amplitude 0.02 m (default 0.05 m)",
           terrain={"amplitude": 0.02}),
    Switch("grid_12cm", "study grid spacing 12.5 cm, 6 passes (default 3.1 cm, 8 passes)",
           terrain={"iterations": 6}),
    Switch("d_pivot_6", "D tilts the terrain's spectrum about the wheel's scale (pass 6, "
           "12.5 cm) instead of adding roughness below the first pass", terrain={"pivot_pass": 6}),
    Switch("mu_curve", "tire model: friction scales the slip stiffnesses too (the whole force "
           "curve), not only the peaks", effects={"friction_peak_only": False}),
    Switch("ranges_10", "factor ranges 10 % of the mean (default 20 %)", factor_range=0.1),
    Switch("cg_range_2", "the CG position's range 2 % of its mean (the others 20 %)",
           factor_range={"body_cg": 0.02}),
)

_BY_NAME = {s.name: s for s in SWITCHES}

#: Named joint sets of the switches: ``thesis`` is the closest to the thesis's findings
#: (docs/validation.md's scorecard says which findings it reproduces and which it does not).
PRESETS: dict[str, tuple[str, ...]] = {"thesis": ("pure_slip", "d_pivot_6", "cg_range_2")}


def preset(name: str) -> Switch:
    """The switches of :data:`PRESETS` ``name`` as one."""
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}; expected one of {', '.join(PRESETS)}")
    return combine(f"preset {name}", [_BY_NAME[s] for s in PRESETS[name]])


# --- one variant's study results -------------------------------------------------------------

@dataclass
class VariantResult:
    """The Sobol totals and the u = 0.02 bands of one variant."""

    name: str
    what: str
    braking_totals: dict[str, float]
    braking_conf: dict[str, float]
    turning_totals: dict[str, float]
    turning_conf: dict[str, float]
    braking_band: dict[str, float]
    turning_band: dict[str, float]
    runs: int
    wall_time: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return dict(self.__dict__)


def run_variant(switch: Switch, sizes: Sizes, *, seed: int = 0,
                threads: int | None = None) -> VariantResult:
    """Both Sobol studies (new terrain per run, the thesis's design) and both uncertainty
    studies at u = 0.02 under ``switch``, each also on one fixed terrain (the spread the
    parameters alone give)."""
    from rough_terrain_env.analysis import sobol, uncertainty

    start = time.perf_counter()
    out: dict[str, Any] = {}
    runs = 0
    for m in ("braking", "turning"):
        r = sobol.maneuver_study(m, sizes.sobol_n, seed=seed, progress=False, threads=threads,
                                 **switch.sobol_options())
        out[f"{m}_totals"] = dict(zip(r.names, map(float, r.total), strict=True))
        out[f"{m}_conf"] = dict(zip(r.names, map(float, r.total_conf), strict=True))
        u = uncertainty.study(m, levels=[0.02], n=sizes.band_n, seed=seed, progress=False,
                              decompose=True, threads=threads, **switch.uncertainty_options())
        lv = u.levels[0].to_dict()
        out[f"{m}_band"] = {"three_sigma": lv["three_sigma"], "width_99": lv["width_99"],
                            "mean": lv["mean"], "ks_pvalue": lv["ks_pvalue"],
                            "fixed_terrain_ratio": lv["fixed_terrain_std"] / lv["std"]}
        runs += r.runs + u.runs
    return VariantResult(switch.name, switch.what, runs=runs,
                         wall_time=time.perf_counter() - start, **out)


# --- findings ----------------------------------------------------------------------------------

@dataclass
class Finding:
    """One headline finding: the thesis's statement, this project's value, the verdict, and
    for a departure each switch's departure (the cause is the switch that shrinks it most)."""

    key: str
    source: str
    thesis: str
    measure: str
    ours: str
    departure: float
    verdict: Verdict
    switched: dict[str, float] = field(default_factory=dict)
    preset: float | None = None
    preset_plus: dict[str, float] = field(default_factory=dict)
    data: dict[str, Any] = field(default_factory=dict)

    @property
    def cause(self) -> str | None:
        """The switch that shrinks the departure most, if any shrinks it."""
        if self.verdict == "reproduced" or not self.switched:
            return None
        best = min(self.switched, key=lambda k: self.switched[k])
        return best if self.switched[best] < self.departure else None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {**self.__dict__, "cause": self.cause}


def _verdict(departure: float) -> Verdict:
    return "reproduced" if departure <= 0.0 else "departs"


def _first_margin(totals: Mapping[str, float], conf: Mapping[str, float],
                  name: str = "ground_friction") -> float:
    """How far ``name``'s total index falls short of leading the largest other's by its own
    interval's half-width (<= 0: first beyond its estimate's uncertainty)."""
    return max(v for k, v in totals.items() if k != name) - totals[name] + conf[name]


def _between(totals: Mapping[str, float], name: str) -> float:
    """How far ``name``'s total index lies outside the others' range (<= 0: inside it,
    neither the most nor the least sensitive)."""
    others = [v for k, v in totals.items() if k != name]
    return max(totals[name] - max(others), min(others) - totals[name])


def _top(totals: Mapping[str, float], k: int = 3) -> str:
    order = sorted(totals, key=lambda n: -totals[n])[:k]
    return ", ".join(f"{n} {totals[n]:.2f}" for n in order)


#: The thesis's values (section 4.4.2): the braking 3σ and the turning 99 % interval as u -> 0.
THESIS_BRAKING_BAND = 0.25
THESIS_TURNING_BAND = 0.055
#: The window of the rear wheels' impact on the bump traces aligned at 0.5 s, s.
REAR_IMPACT = (0.55, 0.7)
#: Scatter of the dominant index left at n = 1024 that counts as "some error" (figure 4.6).
CONVERGENCE_ERROR = 0.01
#: Relative tolerance of a band to count as reproduced: the thesis reads its values off a curve
#: extrapolated to u = 0 ("about").
BAND_TOLERANCE = 0.2


@dataclass(frozen=True)
class _Rule:
    """How a finding reads from a variant's results."""

    key: str
    source: str
    thesis: str
    measure: str
    departure: Callable[[VariantResult], float]
    ours: Callable[[VariantResult], str]


def _rel(value: float, target: float) -> float:
    return abs(value / target - 1.0) - BAND_TOLERANCE


_FRICTION_MEASURE = ("largest other total index minus friction's, plus the half-width of "
                     "friction's 95 % interval (<= 0: friction first beyond its uncertainty)")


def _span(totals: Mapping[str, float], name: str) -> str:
    others = [v for k, v in totals.items() if k != name]
    return f"{min(others):.2f}-{max(others):.2f}"

_VARIANT_RULES: tuple[_Rule, ...] = (
    _Rule("fig_4_7_friction_first", "figure 4.7, section 4.3.3",
          "braking: tire-ground friction significantly more sensitive than the other factors",
          _FRICTION_MEASURE,
          lambda v: _first_margin(v.braking_totals, v.braking_conf),
          lambda v: f"friction {v.braking_totals['ground_friction']:.2f} "
                    f"± {v.braking_conf['ground_friction']:.2f}; top: {_top(v.braking_totals)}"),
    _Rule("fig_4_7_roughness_moderate", "figure 4.7, section 4.3.3",
          "braking: terrain roughness only moderately sensitive",
          "how far D's total index lies outside the range of the others' (<= 0: neither first "
          "nor last)",
          lambda v: _between(v.braking_totals, "terrain_roughness"),
          lambda v: f"D {v.braking_totals['terrain_roughness']:.2f}, the others "
                    + _span(v.braking_totals, "terrain_roughness")),
    _Rule("fig_4_7_tire_damping_least", "figure 4.7, section 4.3.3",
          "braking: tire damping the least sensitive factor",
          "tire damping's total index minus the smallest other's (<= 0: least)",
          lambda v: v.braking_totals["tire_damping"] - min(
              x for k, x in v.braking_totals.items() if k != "tire_damping"),
          lambda v: f"tire damping {v.braking_totals['tire_damping']:.2f}, least: "
                    f"{min(v.braking_totals, key=lambda k: v.braking_totals[k])}"),
    _Rule("fig_4_8_friction_first", "figure 4.8, section 4.3.3",
          "turning: friction again the most sensitive factor, the others about equal",
          _FRICTION_MEASURE,
          lambda v: _first_margin(v.turning_totals, v.turning_conf),
          lambda v: f"friction {v.turning_totals['ground_friction']:.2f} "
                    f"± {v.turning_conf['ground_friction']:.2f}; top: {_top(v.turning_totals)}"),
    _Rule("fig_4_10_normal", "figure 4.10, section 4.4.2",
          "braking stopping distances normally distributed",
          "0.05 minus the Kolmogorov-Smirnov p-value of the normal fit at u = 0.02 (<= 0: "
          "normal at the 5 % level)",
          lambda v: 0.05 - v.braking_band["ks_pvalue"],
          lambda v: f"KS p = {v.braking_band['ks_pvalue']:.3f}"),
    _Rule("fig_4_11_band", "figure 4.11, section 4.4.2",
          "braking: 3σ of the stopping distance tends to about 0.25 m as u -> 0",
          f"|3σ at u = 0.02 / 0.25 m - 1| - {BAND_TOLERANCE}",
          lambda v: _rel(v.braking_band["three_sigma"], THESIS_BRAKING_BAND),
          lambda v: f"3σ = {v.braking_band['three_sigma']:.3f} m (99 % interval "
                    f"{v.braking_band['width_99']:.3f} m)"),
    _Rule("fig_4_14_band", "figure 4.14, section 4.4.2",
          "turning: the path error's 99 % interval tends to about 0.055 m/m as u -> 0",
          f"|99 % beta interval at u = 0.02 / 0.055 - 1| - {BAND_TOLERANCE}",
          lambda v: _rel(v.turning_band["width_99"], THESIS_TURNING_BAND),
          lambda v: f"{v.turning_band['width_99']:.4f} m/m"),
    _Rule("sec_4_4_terrain_limit", "section 4.4.2",
          "the bands' finite asymptote comes from the stochastic terrain: a deterministic "
          "terrain would not show it",
          "larger ratio (braking, turning) of the spread on one fixed terrain to the spread "
          "with a new terrain per run at u = 0.02, minus 0.5 (<= 0: one terrain removes most "
          "of the spread)",
          lambda v: max(v.braking_band["fixed_terrain_ratio"],
                        v.turning_band["fixed_terrain_ratio"]) - 0.5,
          lambda v: f"braking {v.braking_band['fixed_terrain_ratio']:.2f}, turning "
                    f"{v.turning_band['fixed_terrain_ratio']:.2f}"),
)


def _variant_findings(default: VariantResult, switched: Mapping[str, VariantResult],
                      joint: VariantResult | None,
                      joint_plus: Mapping[str, VariantResult] | None = None) -> list[Finding]:
    out = []
    for rule in _VARIANT_RULES:
        d = rule.departure(default)
        f = Finding(rule.key, rule.source, rule.thesis, rule.measure, rule.ours(default), d,
                    _verdict(d))
        if f.verdict == "departs":
            f.switched = {name: rule.departure(v) for name, v in switched.items()}
            f.data["switched_ours"] = {name: rule.ours(v) for name, v in switched.items()}
        if joint is not None:
            f.preset = rule.departure(joint)
            f.data["preset_ours"] = rule.ours(joint)
        for name, v in (joint_plus or {}).items():
            f.preset_plus[name] = rule.departure(v)
        out.append(f)
    return out


def _chapter_3(threads: int | None) -> list[Finding]:
    """Table 3.2 and the statements of section 3.5 about figures 3.10-3.16."""
    out = []
    rows = obstacle_runs.ditch_study(threads)
    wrong = sum(not r["agrees"] for r in rows)
    out.append(Finding(
        "table_3_2", "Table 3.2, section 3.5.1",
        "negative obstacle: crossed at 1.4 m/s, failed at 3.2 m/s, crossed at 7.4 m/s",
        "speeds whose outcome differs from the table's",
        ", ".join(f"{r['speed']} m/s {'crossed' if r['success'] else 'failed'}" for r in rows),
        float(wrong), _verdict(float(wrong)), data={"rows": rows}))

    # Both statements of section 3.5.2 read off the bump study: its mean-speed runs (the eq.
    # 3.2 controller) and its runs at each of Table 3.3's trial speeds.
    study = obstacle_runs.obstacle_study("bump", threads=threads)

    # The eq. 3.2 controller accelerates the robot after the front wheels pass the bump
    # (t = 0.65-0.8 s on the traces); the constant-torque drive does not.
    speeds = [g.mean_speed for g in study.groups]
    cases = [maneuvers.case("traverse", {"speed": v, "drive": "constant_throttle", "seed": 0,
                                         "obstacle_x": 0.0},
                            terrain=maneuvers.obstacle("bump", 0.0)) for v in speeds]
    after = (study.t >= 0.6) & (study.t <= 1.0)
    hold = [float(np.nanmax(g.ax[after])) for g in study.groups]
    throttle = []
    for r in maneuvers.run_batch(cases, threads):
        if isinstance(r, BaseException):
            raise r
        throttle.append(float(np.nanmax(np.interp(study.t[after], r.accel_t, r.accel_x))))
    margin = min(h - c for h, c in zip(hold, throttle, strict=True))
    out.append(Finding(
        "fig_3_10_speed_control", "figures 3.10-3.12 and 3.14-3.16, section 3.5",
        "the model's proportional speed control adds forward-acceleration peaks after the "
        "wheels pass the obstacle that the robot's constant-torque drive lacks",
        "smallest excess of the speed control's largest a_x over the constant throttle's, "
        "0.6-1.0 s on the aligned bump traces, m/s² (negated: <= 0 when it exceeds)",
        "; ".join(f"{v} m/s: {h:.1f} against {c:.1f}"
                  for v, h, c in zip(speeds, hold, throttle, strict=True)),
        -margin, _verdict(-margin), data={"speeds": speeds, "speed_control": hold,
                                          "constant_throttle": throttle}))

    # "The large spike in simulation data at t = 0.6 seconds ... is due to the averaging of
    # temporally-spaced peaks": the rear wheels' impact comes 0.25 m / v after the front's
    # (0.57-0.64 s on the aligned traces at these speeds), so ten trials at Table 3.3's
    # scattered speeds spread it, while the front impact, aligned at 0.5 s, stays.
    window = (study.t >= REAR_IMPACT[0]) & (study.t <= REAR_IMPACT[1])
    rows_avg = []
    for g in study.groups:
        averaged = float(np.nanmax(np.nanmean(g.trial_az, axis=0)[window]) - 9.81)
        single = float(np.nanmax(g.az[window]) - 9.81)
        rows_avg.append((g.name, g.mean_speed, averaged, single))
    ratio = max(a / s for _, _, a, s in rows_avg)
    out.append(Finding(
        "fig_3_11_averaging", "figures 3.11-3.12, section 3.5.2",
        "the simulation's vertical spike at the rear wheels' impact (t = 0.6 s) is missing "
        "from the averaged experiment because the ten trials' peaks come at different times",
        f"largest ratio over the sets of the ten-trial average's peak a_z - g to the "
        f"mean-speed run's, {REAR_IMPACT[0]}-{REAR_IMPACT[1]} s, minus 0.9 (<= 0: averaging "
        "lowers the spike by 10 % or more in every set)",
        "; ".join(f"{v} m/s: {a:.1f} against {s:.1f} m/s²" for _, v, a, s in rows_avg),
        ratio - 0.9, _verdict(ratio - 0.9),
        data={"sets": [{"set": n, "speed": v, "averaged_peak": a, "single_peak": s}
                       for n, v, a, s in rows_avg]}))
    return out


def _closed_form_findings(sizes: Sizes, threads: int | None) -> list[Finding]:
    """Figures 4.5 and 4.6."""
    from rough_terrain_env.analysis import sobol

    cf = sobol.closed_form_study(1024)
    stiff = sobol.stiff_simulation_study(max(sizes.sobol_n, 64), progress=False, threads=threads)
    rows = {}
    for name, r in (("closed_form", cf), ("stiff_simulation", stiff)):
        rows[name] = dict(zip(r.names, map(float, r.total), strict=True))
    worst = max(max(v for k, v in t.items() if k != "ground_friction") - t["ground_friction"]
                for t in rows.values())
    out = [Finding(
        "fig_4_5", "figure 4.5, section 4.3.2",
        "analytic and simulated braking: friction's total index dominates, the masses and the "
        "wheel inertia negligible",
        "largest other total minus friction's, worse of the two (<= 0: friction first)",
        "; ".join(f"{k}: friction {t['ground_friction']:.2f}, others <= "
                  f"{max(v for n, v in t.items() if n != 'ground_friction'):.2f}"
                  for k, t in rows.items()),
        worst, _verdict(worst), data=rows)]
    spreads = {}
    for sampler in ("sobol", "random"):
        conv = sobol.convergence(sizes=(256, 1024, 4096), repeats=sizes.convergence_repeats,
                                 sampler=sampler)
        j = conv.names.index("ground_friction")
        spreads[sampler] = [float(np.std(conv.total[a, :, j], ddof=1)) for a in range(3)]

    def departure(spread: list[float]) -> float:
        # "Even at 1000 samples some error exists": a scatter of 0.01 or more left at n = 1024
        # in the dominant index.
        return CONVERGENCE_ERROR - spread[1]

    def text(spread: list[float]) -> str:
        return (f"std of friction's total index {spread[0]:.4f} (n = 256), {spread[1]:.4f} "
                f"(1024), {spread[2]:.4f} (4096)")

    d = departure(spreads["sobol"])
    out.append(Finding(
        "fig_4_6", "figure 4.6, section 4.3.2",
        "at n = 1000 the indices still scatter; larger n would not improve them dramatically",
        f"{CONVERGENCE_ERROR} minus the scatter (std over repeats) of friction's total index "
        "at n = 1024 (<= 0: an error of that size remains)",
        text(spreads["sobol"]) + " (scrambled Sobol' points)", d, _verdict(d),
        switched={"monte_carlo": departure(spreads["random"])},
        data={"sizes": [256, 1024, 4096], "std": spreads,
              "switched_ours": {"monte_carlo": text(spreads["random"])}}))
    return out


def _uncertainty_findings(sizes: Sizes, threads: int | None) -> list[Finding]:
    """Figure 4.13: the beta fit and its widening."""
    from rough_terrain_env.analysis import uncertainty

    turn = uncertainty.study("turning", levels=[0.02, 0.1, 0.3], n=sizes.band_n,
                             progress=False, threads=threads)
    widths = [lv.width for lv in turn.levels]
    pvals = [lv.to_dict()["ks_pvalue"] for lv in turn.levels]
    widen = 0.0 if bool(np.all(np.diff(widths) > 0)) else 1.0
    fit = 0.05 - min(pvals)
    out = [Finding(
        "fig_4_13", "figure 4.13, section 4.4.2",
        "turning path errors follow beta distributions that widen with u",
        "0 if the 99 % interval grows from u = 0.02 to 0.1 to 0.3, else 1; plus (0.05 minus "
        "the smallest KS p of the beta fits) when positive",
        "99 % intervals " + ", ".join(f"{w:.4f}" for w in widths) + " m/m; beta KS p "
        + ", ".join(f"{p:.2f}" for p in pvals),
        widen + max(fit, 0.0), _verdict(widen + max(fit, 0.0)),
        data={"levels": [0.02, 0.1, 0.3], "width_99": widths, "ks_pvalue": pvals})]
    return out


@dataclass
class Scorecard:
    """Every finding, every variant run, and the sizes."""

    findings: list[Finding]
    variants: dict[str, VariantResult]
    preset: str
    sizes: Sizes
    wall_time: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {"format": "rough-terrain-scorecard/1", "sizes": self.sizes.__dict__,
                "preset": {"name": self.preset, "switches": list(PRESETS[self.preset])},
                "switches": [{"name": s.name, "what": s.what} for s in SWITCHES],
                "findings": [f.to_dict() for f in self.findings],
                "variants": {k: v.to_dict() for k, v in self.variants.items()},
                "reproduced": sum(f.verdict == "reproduced" for f in self.findings),
                "preset_reproduced": sum(f.preset is not None and f.preset <= 0
                                         for f in self.findings),
                "wall_time": self.wall_time}

    def markdown(self) -> str:
        """The scorecard as Markdown tables."""
        lines = ["| finding | thesis | this project | verdict | cause (departure: default -> "
                 "switched) | preset `thesis` |", "|---|---|---|---|---|---|"]
        for f in self.findings:
            cause = ""
            if f.verdict == "departs" and not f.switched:
                cause = "not rerun under the switches"
            elif f.verdict == "departs":
                c = f.cause
                cause = (f"{c}: {f.departure:.3g} -> {f.switched[c]:.3g}" if c is not None
                         else "none of the switches shrinks it")
            pre = ""
            if f.preset is not None:
                pre = ("reproduced" if f.preset <= 0 else "departs") + f" ({f.preset:.3g})"
            lines.append(f"| {f.key} ({f.source}) | {f.thesis} | {f.ours} | {f.verdict} | "
                         f"{cause} | {pre} |")
        lines += ["", "Departure of each finding under each switch alone (<= 0: reproduced):",
                  "", "| finding | default | " + " | ".join(s.name for s in SWITCHES)
                  + f" | preset `{self.preset}` |",
                  "|---|---|" + "---|" * (len(SWITCHES) + 1)]
        for f in self.findings:
            if not all(s.name in f.switched for s in SWITCHES):
                continue  # reproduced, or switched otherwise (figure 4.6: the sampler)
            cells = [f"{f.switched[s.name]:.3g}" for s in SWITCHES]
            pre = "" if f.preset is None else f"{f.preset:.3g}"
            lines.append(f"| {f.key} | {f.departure:.3g} | " + " | ".join(cells) + f" | {pre} |")
        plus = next((list(f.preset_plus) for f in self.findings if f.preset_plus), [])
        if plus:
            lines += ["", f"The preset `{self.preset}` with one more switch (what each finding "
                      "gains or loses; <= 0: reproduced):", "",
                      f"| finding | preset `{self.preset}` | " + " | ".join(f"+ {n}" for n in plus)
                      + " |", "|---|---|" + "---|" * len(plus)]
            for f in self.findings:
                if f.preset is None:
                    continue
                lines.append(f"| {f.key} | {f.preset:.3g} | "
                             + " | ".join(f"{f.preset_plus[n]:.3g}" for n in plus) + " |")
        return "\n".join(lines) + "\n"


def scorecard(sizes: Sizes = QUICK, *, seed: int = 0, threads: int | None = None,
              preset_name: str = "thesis",
              progress: Callable[[str], None] | None = None) -> Scorecard:
    """Runs every finding, the switches of the departing ones, and the preset."""
    start = time.perf_counter()
    say = progress or (lambda _msg: None)
    findings = _chapter_3(threads)
    say("chapter 3")
    findings += _closed_form_findings(sizes, threads)
    say("figures 4.5-4.6")
    variants = {"default": run_variant(NOMINAL, sizes, seed=seed, threads=threads)}
    for s in SWITCHES:
        variants[s.name] = run_variant(s, sizes, seed=seed, threads=threads)
        say(f"switch {s.name}")
    joint = preset(preset_name)
    variants[joint.name] = run_variant(joint, sizes, seed=seed, threads=threads)
    say(f"preset {preset_name}")
    # The preset with each other switch: which findings trade against which.
    plus = {}
    for s in SWITCHES:
        if s.name in PRESETS[preset_name]:
            continue
        members = [_BY_NAME[n] for n in PRESETS[preset_name]]
        if isinstance(s.factor_range, float) and any(m.factor_range for m in members):
            continue  # one range for all and the preset's per-factor range do not combine
        both = combine(f"{joint.name} + {s.name}", [*members, s])
        plus[s.name] = variants[both.name] = run_variant(both, sizes, seed=seed,
                                                         threads=threads)
        say(f"preset {preset_name} + {s.name}")
    switched = {s.name: variants[s.name] for s in SWITCHES}
    findings += _variant_findings(variants["default"], switched, variants[joint.name], plus)
    findings += _uncertainty_findings(sizes, threads)
    say("figure 4.13, section 4.4")
    order = ["table_3_2", "fig_3_10_speed_control", "fig_3_11_averaging", "fig_4_5", "fig_4_6",
             "fig_4_7_friction_first", "fig_4_7_roughness_moderate",
             "fig_4_7_tire_damping_least", "fig_4_8_friction_first", "fig_4_10_normal",
             "fig_4_11_band", "fig_4_13", "fig_4_14_band", "sec_4_4_terrain_limit"]
    findings.sort(key=lambda f: order.index(f.key))
    return Scorecard(findings, variants, preset_name, sizes, time.perf_counter() - start)
