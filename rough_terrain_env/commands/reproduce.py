"""``rough-terrain reproduce``: the thesis's studies into one folder, with a Markdown report.

Runs on the bundled defaults with no input and writes ``report.md``, one JSON file per study and
PNG figures comparable to the thesis's figures 3.10-3.16 and 4.5-4.14 into ``--out``. Sizes
default to a quick run (a few minutes on a 2-core machine); ``--full`` uses the thesis's sizes
(n = 1024 Sobol base samples, 1000 runs per uncertainty level, 100 prediction samples), which
take hours at today's simulator speed. Finished chunks of every study's runs are kept under
``<out>/chunks/<study>``.

The folder is never cleared. ``reproduce-manifest.json`` records every file the command writes
there (with its SHA-256) and every chunk folder, as it goes; before any work it checks the
files the chosen studies are going to write:

* none of them exists: the run starts;
* ``--resume``: the run continues an earlier one, taking every finished chunk from disk, and
  replaces the earlier run's report, JSON and figures (it names them first); a file of those
  names that the earlier run did not write (or that changed since) is refused unless
  ``--force`` is given;
* ``--force``: the earlier run's chunk folders of the chosen studies are removed (only the
  files the manifests list) and the run starts afresh, replacing the files of the chosen
  studies (each is named first); a chunk folder the command did not write is refused;
* otherwise: refused, naming what exists.

Files of other names, and the outputs of studies not chosen this time, are left alone.
After Ctrl-C the finished chunks stay: run the same command with ``--resume`` to continue.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from rough_terrain_env.analysis._files import write_text_atomically
from rough_terrain_env.commands import _args
from rough_terrain_env.commands._output import (
    OutputExistsError,
    add_force_argument,
    check_folder,
    make_folder,
    note,
    write_json,
)
from rough_terrain_env.commands.validate import closed_form_rows

Maneuver = Literal["braking", "turning"]


@dataclass(frozen=True)
class Sizes:
    """Sample sizes of one reproduction."""

    trials_unique: bool
    stiff_n: int
    convergence_sizes: tuple[int, ...]
    convergence_repeats: int
    sobol_n: int
    sobol_terrain_runs: int
    uncertainty_n: int
    uncertainty_terrain_runs: int
    decompose: bool
    turn_paths: int
    predict_samples: int


QUICK = Sizes(trials_unique=True, stiff_n=32, convergence_sizes=(32, 64, 128, 256, 512, 1024),
              convergence_repeats=50, sobol_n=64, sobol_terrain_runs=64, uncertainty_n=100,
              uncertainty_terrain_runs=100, decompose=False, turn_paths=100, predict_samples=50)
FULL = Sizes(trials_unique=False, stiff_n=1024,
             convergence_sizes=(32, 64, 128, 256, 512, 1024, 2048, 4096),
             convergence_repeats=100, sobol_n=1024, sobol_terrain_runs=1000, uncertainty_n=1000,
             uncertainty_terrain_runs=1000, decompose=True, turn_paths=1000,
             predict_samples=100)


#: The record of what the command wrote into its folder.
MANIFEST = "reproduce-manifest.json"
MANIFEST_FORMAT = "rough-terrain-reproduce/1"

#: Figure 3.13's file (the other figures are named by their study, below).
RAMP_SEQUENCE = "fig_3_13_ramp.png"

Study = Literal["validation", "closed-form", "sobol-check", "sobol", "uncertainty",
                "braking-gap", "scorecard", "predict", "diagnosis"]
STUDIES: tuple[Study, ...] = ("validation", "closed-form", "sobol-check", "sobol",
                              "uncertainty", "braking-gap", "scorecard", "predict", "diagnosis")


#: Prefix of the diagnosis's figures under ``figures/``.
DIAGNOSIS_PREFIX = "diagnosis_"


def _diagnosis_figures() -> tuple[str, ...]:
    from rough_terrain_env.sim2real import report

    return report.FIGURES


def _sobol_figure(maneuver: str, figure: str) -> str:
    return f"fig_{figure.replace('.', '_')}_sobol_{maneuver}.png"


def _uncertainty_figure(maneuver: str, figure: str, kind: str) -> str:
    return f"fig_{figure.replace('.', '_')}_{maneuver}_{kind}.png"


def _validation_figures() -> list[str]:
    from rough_terrain_env.analysis import figures, obstacle_runs

    return [figures.obstacle_figure_name(kind, group, fig)
            for (kind, group), fig in obstacle_runs.FIGURES.items()] + [RAMP_SEQUENCE]


def planned_outputs(study: Study) -> tuple[list[str], list[str], list[str]]:
    """What ``study`` writes: its files in the folder, its figures (under ``figures/``) and its
    chunk folders (under ``chunks/``)."""
    plan: dict[Study, Callable[[], tuple[list[str], list[str], list[str]]]] = {
        "validation": lambda: (["validation.json"], _validation_figures(), []),
        "closed-form": lambda: (["closed_form.json"], [], []),
        "sobol-check": lambda: (["sobol_check.json", "sobol_convergence.json"],
                                ["fig_4_5_sobol_check.png", "fig_4_6_convergence.png"],
                                ["sobol_stiff"]),
        "sobol": lambda: (["sobol_maneuvers.json"],
                          [_sobol_figure("braking", "4.7"), _sobol_figure("turning", "4.8")],
                          ["sobol_braking", "sobol_turning"]),
        "uncertainty": lambda: (["uncertainty.json"],
                                ["fig_4_9_inputs.png",
                                 _uncertainty_figure("braking", "4.10", "distributions"),
                                 _uncertainty_figure("braking", "4.11", "width"),
                                 _uncertainty_figure("turning", "4.13", "distributions"),
                                 _uncertainty_figure("turning", "4.14", "width"),
                                 "fig_4_12_turn_paths.png"],
                                ["uncertainty_braking", "uncertainty_turning"]),
        "braking-gap": lambda: (["braking_gap.json"], [], ["braking_gap_0", "braking_gap_1"]),
        "scorecard": lambda: (["scorecard.json"], [], []),
        "predict": lambda: (["prediction.json"], ["prediction_bands.png"], []),
        "diagnosis": lambda: (["diagnosis.json"], [DIAGNOSIS_PREFIX + f for f in
                                                   _diagnosis_figures()], []),
    }
    return plan[study]()


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


@dataclass
class _Record:
    """``reproduce-manifest.json``: the files the command wrote into the folder (path
    relative to it, SHA-256 when written) and the chunk folders it made, saved after each."""

    folder: Path
    files: dict[str, str] = field(default_factory=dict)
    chunk_folders: list[str] = field(default_factory=list)

    @classmethod
    def load(cls, folder: Path) -> _Record:
        path = folder / MANIFEST
        if not path.exists():
            return cls(folder)
        try:
            data = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            raise ValueError(f"--out: `{path}` is unreadable ({exc}); it records what an "
                             f"earlier run wrote: move it away or use another folder") from exc
        if not (isinstance(data, dict) and data.get("format") == MANIFEST_FORMAT
                and isinstance(data.get("files"), dict)
                and isinstance(data.get("chunk_folders"), list)):
            raise ValueError(f"--out: `{path}` is not a manifest of `rough-terrain reproduce` "
                             f"({MANIFEST_FORMAT}): use another folder")
        return cls(folder, dict(data["files"]), list(data["chunk_folders"]))

    def save(self) -> None:
        write_text_atomically(self.folder / MANIFEST, json.dumps(
            {"format": MANIFEST_FORMAT, "files": dict(sorted(self.files.items())),
             "chunk_folders": sorted(self.chunk_folders)}, indent=2) + "\n")

    def owns(self, rel: str) -> bool:
        """Whether the file ``rel`` is one this command wrote, unchanged since."""
        path = self.folder / rel
        return rel in self.files and path.is_file() and _sha256(path) == self.files[rel]

    def wrote(self, rel: str) -> None:
        self.files[rel] = _sha256(self.folder / rel)
        self.save()

    def made_chunk_folder(self, rel: str) -> None:
        if rel not in self.chunk_folders:
            self.chunk_folders.append(rel)
            self.save()

    def remove_chunk_folder(self, rel: str) -> int:
        """Removes the chunk folders the study engine wrote under ``rel`` (only the files their
        manifests list) and the folders left empty; returns the files removed."""
        from rough_terrain_env.analysis.study_engine import is_chunk_folder, remove_chunk_folder

        root = self.folder / rel
        removed = 0
        for sub in sorted({p.parent for p in root.rglob("manifest.json")}, reverse=True):
            if is_chunk_folder(sub):
                removed += len(remove_chunk_folder(sub))
                # The folders between it and the root were made for it: drop them if empty.
                parent = sub.parent
                while parent != root.parent and parent.is_dir() and not any(parent.iterdir()):
                    parent.rmdir()
                    parent = parent.parent
        if not root.exists():
            self.chunk_folders.remove(rel)
            self.save()
        return removed


def _names(paths: list[str], limit: int = 6) -> str:
    shown = ", ".join(f"`{p}`" for p in paths[:limit])
    return shown + (f" and {len(paths) - limit} more" if len(paths) > limit else "")


class _Report:
    def __init__(self, out: Path, record: _Record, planned: set[str], threads: int | None,
                 backend: str, quiet: bool) -> None:
        self.out = out
        self.record = record
        self.planned = planned
        self.lines: list[str] = []
        self.timings: list[tuple[str, float]] = []
        self.resumed: list[tuple[str, dict[str, int]]] = []
        self.engine: dict[str, Any] = {"threads": threads, "backend": backend,
                                       "progress": not quiet}

    def _check(self, rel: str) -> Path:
        if rel not in self.planned:
            # Every file is checked before the run starts; one that was not would escape it.
            raise RuntimeError(f"reproduce: `{rel}` is not among the planned outputs")
        return self.out / rel

    def chunks(self, name: str) -> dict[str, Any]:
        rel = f"chunks/{name}"
        self._check(rel)
        self.record.made_chunk_folder(rel)
        return {**self.engine, "out_dir": str(self.out / rel)}

    def count_resumed(self, name: str, result: dict[str, Any]) -> None:
        chunks = result.get("chunks")
        if chunks and (chunks["resumed_runs"] or chunks["damaged_chunks_rerun"]):
            self.resumed.append((name, chunks))

    def write_json(self, rel: str, payload: Any) -> None:
        write_json(self._check(rel), payload)
        self.record.wrote(rel)

    def fig_dir(self) -> Path:
        return self.out / "figures"

    def figure_path(self, name: str) -> Path:
        return self._check(f"figures/{name}")

    def add(self, *lines: str) -> None:
        self.lines.extend(lines)

    def figure(self, path: Path, caption: str) -> None:
        rel = f"figures/{path.name}"
        self._check(rel)
        self.record.wrote(rel)
        self.add(f"![{caption}]({rel})", "")

    def time(self, name: str, start: float) -> None:
        self.timings.append((name, time.perf_counter() - start))


def _validation(rep: _Report, sizes: Sizes) -> None:
    from rough_terrain_env.analysis import figures, obstacle_runs

    start = time.perf_counter()
    rep.add("## Chapter 3: validation runs", "",
            "Bump and ramp traversals under the eq. 3.2 proportional speed controller at the "
            "mean approach speeds of Tables 3.3 and 3.4, accelerometer traces aligned so that "
            "first contact is at 0.5 s and saturated at the sensor's ±4 g, with the band over "
            + ("the distinct trial speeds" if sizes.trials_unique else "the ten trial speeds")
            + " of each set.", "",
            "| obstacle | set | mean speed (m/s) | crossed | trials crossed | peak ax (m/s²) "
            "| peak az - g (m/s²) | figure |", "|---|---|---|---|---|---|---|---|")
    record = {}
    all_paths = []
    for kind in ("bump", "ramp"):
        study = obstacle_runs.obstacle_study(kind, unique_trials=sizes.trials_unique)
        record[kind] = study.to_dict()
        for g in study.to_dict()["groups"]:
            rep.add(f"| {kind} | {g['group']} | {g['mean_speed']} | "
                    f"{'yes' if g['success'] else 'no (' + str(g['failure']) + ')'} | "
                    f"{sum(g['trial_success'])}/{len(g['trial_success'])} | "
                    f"{g['peak_ax']:.1f} | {g['peak_az']:.1f} | {g['figure']} |")
        paths = figures.obstacle_figures(study, rep.fig_dir())
        if kind == "ramp":
            paths.append(figures.ramp_sequence_figure(study, rep.figure_path(RAMP_SEQUENCE)))
        record[kind]["figures"] = [p.name for p in paths]
        all_paths += paths
    rep.add("")
    for p in sorted(all_paths):
        rep.figure(p, p.stem)
    rows = obstacle_runs.ditch_study(rep.engine["threads"])
    record["ditch"] = rows  # type: ignore[assignment]
    rep.write_json("validation.json", record)
    rep.add("### Negative obstacle (Table 3.2)", "", "| speed (m/s) | thesis | simulation | "
            "cause |", "|---|---|---|---|")
    for r in rows:
        rep.add(f"| {r['speed']} | {'success' if r['thesis_success'] else 'failure'} | "
                f"{'success' if r['success'] else 'failure'} | {r['failure'] or ''} |")
    rep.add("")
    rep.time("validation (chapter 3)", start)


def _closed_form_rows(rep: _Report) -> None:
    start = time.perf_counter()
    rows = closed_form_rows()
    rep.write_json("closed_form.json", rows)
    rep.add("## Emergency braking against the closed form", "",
            "Stiff springs, flat ground, rear wheels locked (section 4.3.2). `mu` is the locked "
            "tire's sliding friction ratio as the Magic Formula realises it at the rear load. "
            "The closed form locks the wheels at once; the simulated stop is longer by the "
            "brake's application transient (the wheels take milliseconds to stop, the robot "
            "pitches up off its rear tires), which the sliding deceleration (from 0.8 V0 to "
            "0.2 V0) leaves out.", "",
            "| peak friction | mu | V0 (m/s) | simulated (m) | closed form (m) | error "
            "| sliding decel. (m/s²) | closed form (m/s²) | error |",
            "|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        rep.add(f"| {r['peak_friction']:.2f} | {r['mu']:.4f} | {r['v0']:.1f} | "
                f"{r['simulated']:.4f} | {r['closed_form']:.4f} | "
                f"{100 * r['relative_error']:+.2f} % | {r['simulated_deceleration']:.4f} | "
                f"{r['closed_form_deceleration']:.4f} | {100 * r['deceleration_error']:+.2f} % |")
    rep.add("")
    rep.time("closed-form braking comparison", start)


def _index_table(rep: _Report, results: list[Any]) -> None:
    rep.add("| factor | " + " | ".join(f"{r.model} total" for r in results) + " |",
            "|---|" + "---|" * len(results))
    for i, sym in enumerate(results[0].symbols):
        cells = [f"{r.total[i]:.4f} ± {r.total_conf[i]:.4f}" for r in results]
        rep.add(f"| {sym} | " + " | ".join(cells) + " |")
    rep.add("")


def _sobol_check(rep: _Report, sizes: Sizes) -> None:
    from rough_terrain_env.analysis import figures, sobol

    start = time.perf_counter()
    exact = sobol.closed_form_study(1024, model="exact")
    thesis = sobol.closed_form_study(1024, model="thesis")
    stiff = sobol.stiff_simulation_study(sizes.stiff_n, **rep.chunks("sobol_stiff"))
    rep.count_resumed("Sobol check (stiff simulation)", stiff.to_dict())
    ref_first, ref_total = sobol.reference_indices(per_sample_friction=True, nodes=6)
    results = [exact, thesis, stiff]
    rep.write_json("sobol_check.json",
               {"results": [r.to_dict() for r in results],
                "reference_total": ref_total.tolist(), "reference_first": ref_first.tolist()})
    rep.add("## Section 4.3.2: Sobol check against the closed form", "",
            f"Factors m_v, m_t, I_t, mu uniform over ±10 % of nominal, V0 = 4 m/s. Analytic "
            f"models at n = 1024 ({exact.runs} evaluations each); the simulation with "
            f"near-rigid springs at n = {stiff.n} ({stiff.runs} runs, "
            f"{stiff.wall_time:.0f} s). ± are 95 % bootstrap half-widths (SALib).", "")
    _index_table(rep, results)
    rep.add("Exact total indices of the analytic model (Gauss-Legendre quadrature): "
            + ", ".join(f"{s} {t:.4g}" for s, t in zip(exact.symbols, ref_total, strict=True))
            + ".", "")
    rep.figure(figures.sobol_comparison_figure(results, rep.figure_path("fig_4_5_sobol_check.png"),
                                               ref_total), "figure 4.5")
    rep.time("Sobol check (figure 4.5)", start)
    start = time.perf_counter()
    conv = sobol.convergence(sizes.convergence_sizes, repeats=sizes.convergence_repeats)
    rep.write_json("sobol_convergence.json", conv.to_dict())
    d = conv.to_dict()
    rep.add("### Convergence (figure 4.6)", "",
            f"{conv.total.shape[1]} independent scramblings per base size; RMS error of the "
            f"total index of mu against the exact value:", "",
            "| n | " + " | ".join(f"RMSE {s}" for s in conv.symbols) + " |",
            "|---|" + "---|" * len(conv.symbols))
    for row in d["sizes"]:
        rep.add(f"| {row['n']} | " + " | ".join(f"{v:.2e}" for v in row["total_rmse"]) + " |")
    rep.add("")
    rep.figure(figures.convergence_figure(conv, rep.figure_path("fig_4_6_convergence.png")),
               "figure 4.6")
    rep.time("Sobol convergence (figure 4.6)", start)


def _sobol_maneuvers(rep: _Report, sizes: Sizes) -> None:
    from rough_terrain_env.analysis import figures, sobol

    rep.add("## Section 4.3.3: total sensitivity of the eleven factors", "",
            f"Table 4.1 factors uniform over ±10 % of nominal (D about 2.5), V0 = 4 m/s, "
            f"n = {sizes.sobol_n}, on fractal terrain. The thesis drew a new terrain "
            f"realisation for every run, which adds the realisation's variance to every total "
            f"index; here the realisation is a twelfth factor (`terrain`, its seed drawn from "
            f"the Sobol sample), so its own indices say how much of the variance it carries "
            f"(`rough-terrain sobol --terrain random` gives the thesis's design). The terrain "
            f"share is also measured directly: the variance of the nominal robot over "
            f"{sizes.sobol_terrain_runs} realisations over the study's output variance (a ratio "
            f"of two sample variances, so it can exceed 100 % by its sampling error). "
            f"± are 95 % bootstrap half-widths; for a scrambled Sobol' sample they overstate "
            f"the spread over repeated runs (compare the convergence study).", "")
    record = {}
    plan: tuple[tuple[Maneuver, str], ...] = (("braking", "4.7"), ("turning", "4.8"))
    for maneuver, fig in plan:
        start = time.perf_counter()
        r = sobol.maneuver_study(maneuver, sizes.sobol_n, terrain="factor",
                                 terrain_runs=sizes.sobol_terrain_runs,
                                 **rep.chunks(f"sobol_{maneuver}"))
        record[maneuver] = r.to_dict()
        rep.count_resumed(f"Sobol {maneuver}", record[maneuver])
        order = np.argsort(-r.total)
        rep.add(f"### {maneuver.capitalize()} ({r.runs} runs, {r.wall_time:.0f} s, "
                f"{r.extra['runs_per_second']:.1f} runs/s)", "",
                f"Output {r.extra['output']}: mean {r.extra['output_mean']:.4g}, std "
                f"{r.extra['output_std']:.4g}; terrain realisation alone: "
                f"{100 * r.extra['terrain_share']:.0f} % of the variance.", "",
                "| factor | first | total |", "|---|---|---|")
        for i in order:
            rep.add(f"| {r.symbols[i]} | {r.first[i]:.3f} ± {r.first_conf[i]:.3f} | "
                    f"{r.total[i]:.3f} ± {r.total_conf[i]:.3f} |")
        rep.add("")
        rep.figure(figures.sobol_figure(r, rep.figure_path(_sobol_figure(maneuver, fig)), fig),
                   f"figure {fig}")
        rep.time(f"Sobol {maneuver} (figure {fig})", start)
    rep.write_json("sobol_maneuvers.json", record)


def _uncertainty(rep: _Report, sizes: Sizes) -> None:
    from rough_terrain_env.analysis import figures, uncertainty
    from rough_terrain_env.analysis.study_engine import factor_table

    rep.add("## Section 4.4: uncertainty", "",
            f"Every factor normal with σ = u·mean/3 (eq. 4.11), n = {sizes.uncertainty_n} per "
            f"level, a new terrain per run; the nominal robot on "
            f"{sizes.uncertainty_terrain_runs} terrains gives the terrain-only spread.", "")
    infos = factor_table()
    x = uncertainty.sample_inputs(1000, 0.2, np.random.default_rng(0), infos[:2])
    rep.figure(figures.uncertainty_inputs_figure(
        x, (f"{infos[0].symbol} ({infos[0].unit})", f"{infos[1].symbol} (scale)"), 0.2,
        rep.figure_path("fig_4_9_inputs.png")), "figure 4.9")
    record = {}
    plan: tuple[tuple[Maneuver, tuple[str, str]], ...] = (("braking", ("4.10", "4.11")),
                                                           ("turning", ("4.13", "4.14")))
    for maneuver, figs in plan:
        start = time.perf_counter()
        r = uncertainty.study(maneuver, n=sizes.uncertainty_n,
                              terrain_runs=sizes.uncertainty_terrain_runs,
                              decompose=sizes.decompose, **rep.chunks(f"uncertainty_{maneuver}"))
        d = r.to_dict()
        record[maneuver] = d
        rep.count_resumed(f"uncertainty {maneuver}", d)
        a = d["asymptote"]
        unit = "m" if maneuver == "braking" else "m/m"
        rep.add(f"### {maneuver.capitalize()} ({r.runs} runs, {r.wall_time:.0f} s)", "",
                f"| u | mean | std | 99 % interval ({r.fit_kind} fit) | width | KS p | "
                "terrain share |", "|---|---|---|---|---|---|---|")
        for i, lv in enumerate(d["levels"]):
            share = a.get("terrain_share", [float("nan")] * len(d["levels"]))[i]
            lo, hi = lv["fit_interval_99"]
            rep.add(f"| {lv['u']} | {lv['mean']:.4g} | {lv['std']:.3g} | [{lo:.4g}, {hi:.4g}] "
                    f"| {lv['width_99']:.3g} | {lv['ks_pvalue']:.2f} | {100 * share:.0f} % |")
        rep.add("", f"Asymptote of the 99 % width as u -> 0 (fit w² = w0² + c²u²): "
                f"{a['w0']:.3g} {unit}; the nominal robot on new terrains alone: "
                f"{a.get('terrain_width_99', float('nan')):.3g} {unit} (thesis: "
                f"{'about 0.25 m' if maneuver == 'braking' else 'about 0.055 m/m'}).", "")
        for fig, kind in zip(figs, ("distributions", "width"), strict=True):
            path = rep.figure_path(_uncertainty_figure(maneuver, fig, kind))
            if kind == "distributions":
                figures.uncertainty_distributions_figure(r, path, fig)
            else:
                figures.uncertainty_width_figure(r, path, fig)
            rep.figure(path, f"figure {fig}")
        if maneuver == "turning":
            paths, nominal = uncertainty.turn_paths(sizes.turn_paths, 0.2,
                                                    threads=rep.engine["threads"])
            rep.figure(figures.turn_paths_figure(paths, nominal, 0.2,
                                                 rep.figure_path("fig_4_12_turn_paths.png")),
                       "figure 4.12")
        rep.time(f"uncertainty {maneuver}", start)
    rep.write_json("uncertainty.json", record)


def _braking_gap(rep: _Report, sizes: Sizes) -> None:
    """Where the braking study departs from the thesis: the same u = 0.02 runs with and
    without the Magic Formula's combined-slip weights (``Effects::combined_slip``)."""
    from rough_terrain_env.analysis import uncertainty

    start = time.perf_counter()
    rep.add("## Where the braking band departs from the thesis", "",
            "The thesis finds normal stopping distances with a band of about 0.25 m as u -> 0 "
            "(figures 4.10-4.11). The same u = 0.02 braking runs (same samples and terrain "
            f"seeds, n = {sizes.uncertainty_n}) with the full MF 5.2 tire and with its "
            "combined-slip weights G_xα, G_yκ switched off (a locked tire keeping its full side "
            "force):", "",
            "| tire model | mean (m) | std (m) | 99 % width (m) | KS p (normal) |",
            "|---|---|---|---|---|")
    record: dict[str, Any] = {}
    for label, effects in (("MF 5.2, combined slip (default)", {}),
                           ("combined-slip weights off", {"combined_slip": False})):
        r = uncertainty.study("braking", levels=[0.02], n=sizes.uncertainty_n, effects=effects,
                              **rep.chunks(f"braking_gap_{len(record)}"))
        rep.count_resumed(f"braking gap ({label})", r.to_dict())
        lv = r.to_dict()["levels"][0]
        record[label] = lv
        rep.add(f"| {label} | {lv['mean']:.4g} | {lv['std']:.3g} | {lv['width_99']:.3g} | "
                f"{lv['ks_pvalue']:.2f} |")
    rep.add("", "With the weights the sliding rear tires lose their side force and the stop "
            "turns into a spin whose outcome the terrain decides; without them the robot stops "
            "straight and the distribution is the thesis's. Its ADAMS runs behave as if the "
            "locked tires kept their lateral grip.", "")
    rep.write_json("braking_gap.json", record)
    rep.time("braking gap", start)


def _scorecard(rep: _Report, sizes: Sizes) -> None:
    """Every headline finding against the thesis, and the cause of each departure."""
    from rough_terrain_env.analysis import scorecard

    start = time.perf_counter()
    card = scorecard.scorecard(scorecard.Sizes(sobol_n=sizes.sobol_n,
                                               band_n=sizes.uncertainty_n,
                                               convergence_repeats=sizes.convergence_repeats),
                               threads=rep.engine["threads"])
    rep.write_json("scorecard.json", card.to_dict())
    d = card.to_dict()
    rep.add("## Scorecard: the thesis's findings", "",
            f"Each headline finding with the thesis's statement, this project's value on the "
            f"same design and a verdict; each departure rerun with every unstated assumption "
            f"switched alone (`rough-terrain scorecard`; Sobol n = {card.sizes.sobol_n}, "
            f"{card.sizes.band_n} runs per band). {d['reproduced']} of {len(card.findings)} "
            f"findings reproduced on the defaults; preset `{card.preset}` "
            f"({', '.join(scorecard.PRESETS[card.preset])}) reproduces "
            f"{d['preset_reproduced']} of the {sum(f.preset is not None for f in card.findings)}"
            f" it changes.", "", card.markdown())
    rep.time("scorecard", start)


def _prediction(rep: _Report, sizes: Sizes) -> None:
    from rough_terrain_env.analysis import figures, outcome_bands

    start = time.perf_counter()
    snap = outcome_bands.run_up_snapshot(3.0)
    samples = outcome_bands.parameter_samples(sizes.predict_samples, 0.1, include_nominal=True)
    obstacle = outcome_bands.Obstacle(3.2, 0.0, 0.25)
    pred = outcome_bands.predict(snap, outcome_bands.default_candidates(), samples,
                                 obstacles=[obstacle], horizon=2.0,
                                 threads=rep.engine["threads"])
    rep.write_json("prediction.json", pred.to_dict())
    rep.add("## Maneuver outcome prediction", "",
            f"From a snapshot at 3 m/s on flat ground, 8 candidates x {len(samples)} parameter "
            f"samples (u = 0.1) over 2 s, with a 0.25 m obstacle 1.7 m ahead: "
            f"{pred.steps} steps in {pred.wall_time:.2f} s.", "",
            "| candidate | travel 5 / 50 / 95 % (m) | P(stop) | P(rollover) | P(strike) | "
            "P(collision) |", "|---|---|---|---|---|---|")
    for b in pred.bands:
        lo, mid, hi = b.travel_band
        rep.add(f"| {b.label} | {lo:.2f} / {mid:.2f} / {hi:.2f} | {b.p_stopped:.2f} | "
                f"{b.p_rollover:.2f} | {b.p_strike:.2f} | {b.p_collision[0]:.2f} |")
    rep.add("")
    rep.figure(figures.prediction_figure(pred, rep.figure_path("prediction_bands.png")),
               "prediction")
    rep.time("prediction", start)


def _diagnosis(rep: _Report, sizes: Sizes) -> None:
    """The sim-to-real diagnosis of the example field dataset the package ships."""
    from rough_terrain_env.commands.diagnose import example_dataset
    from rough_terrain_env.sim2real import diagnose, report

    del sizes  # one size: the dataset is what it is
    start = time.perf_counter()
    folder = example_dataset()
    result = diagnose.diagnose(folder, options=diagnose.Options(threads=rep.engine["threads"]))
    rep.write_json("diagnosis.json", result.to_dict())
    rep.add("## Sim-to-real diagnosis of the example dataset", "",
            f"`rough-terrain diagnose` on the field dataset shipped in the package "
            f"({result.trials} bump and ramp traversals written by the field twin with one "
            f"unmodelled effect, its truth not shipped; docs/sim2real.md): "
            f"{result.runs} simulations in {result.wall_time:.0f} s.", "",
            f"**Verdict:** {report.verdict(result)}.", "", "```",
            report.format_text(result), "```", "")
    for name, caption in report.write_figures(result, rep.fig_dir(), DIAGNOSIS_PREFIX):
        rep.figure(rep.fig_dir() / name, caption)
    rep.time("diagnosis", start)


def _prepare(out: Path, chosen: list[Study], args: argparse.Namespace) -> tuple[_Record,
                                                                                set[str]]:
    """Checks the folder against the rules of the module's docs before any work; removes the
    earlier run's chunk folders under ``--force``. Returns the record and the planned files."""
    record = _Record.load(out) if out.is_dir() else _Record(out)
    for sub in ("figures", "chunks"):
        if (out / sub).exists() and not (out / sub).is_dir():
            raise OSError(f"--out: `{out / sub}` exists and is not a folder")
    files, chunk_folders = ["report.md"], []
    for study in chosen:
        top, figs, chunks = planned_outputs(study)
        files += top + [f"figures/{f}" for f in figs]
        chunk_folders += [f"chunks/{c}" for c in chunks]
    ours = [f for f in files if (out / f).exists() and record.owns(f)]
    foreign = [f for f in files if (out / f).exists() and f not in ours]
    our_chunks = [c for c in chunk_folders if (out / c).exists() and c in record.chunk_folders]
    foreign_chunks = [c for c in chunk_folders
                      if (out / c).exists() and c not in record.chunk_folders]
    if args.resume:
        if foreign and not args.force:
            raise OutputExistsError(
                f"--out: {_names(foreign)} in `{out}` were not written by an earlier run (or "
                f"changed since); pass --force to replace them")
        if foreign_chunks:
            note("reproduce", f"resuming from chunk folders the manifest does not list: "
                              f"{_names(foreign_chunks)} (their chunks are used only if they "
                              f"belong to the same studies)")
    else:
        earlier = ours + foreign + our_chunks + foreign_chunks
        if earlier and not args.force:
            raise OutputExistsError(
                f"--out: `{out}` holds outputs of an earlier run ({_names(earlier)}); pass "
                f"--resume to continue it or --force to replace it")
        if foreign_chunks:
            raise OutputExistsError(
                f"--out: {_names(foreign_chunks)} in `{out}` were not made by "
                f"`rough-terrain reproduce` (no record in {MANIFEST}): remove them yourself, "
                f"or pass --resume to use their chunks")
        for c in our_chunks:
            removed = record.remove_chunk_folder(c)
            note("reproduce", f"removed the earlier run's chunk folder `{out / c}` "
                              f"({removed} files)")
    replaced = ours + foreign
    if replaced:
        whose = "an earlier run" if not foreign else "an earlier run or not written by it"
        note("reproduce", f"replacing {len(replaced)} files ({whose}) in `{out}`: "
                          f"{_names(replaced)}")
    return record, set(files) | set(chunk_folders)


def _reproduce(args: argparse.Namespace) -> int:
    out = check_folder("--out", args.out)
    sizes = FULL if args.full else QUICK
    chosen: list[Study] = list(dict.fromkeys(args.only or STUDIES))
    record, planned = _prepare(out, chosen, args)
    make_folder("--out", out / "figures")
    record.save()
    args.on_interrupt = (f"the finished chunks are kept in `{out / 'chunks'}`: run the same "
                         f"command with --resume to continue")
    rep = _Report(out, record, planned, args.threads, args.backend, args.quiet)
    start = time.perf_counter()
    rep.add("# Reproduction of Golda's thesis studies", "",
            f"{'Full' if args.full else 'Quick'} sizes; {platform.machine()} with "
            f"{os.cpu_count()} cores. Every number below comes from this run"
            + (" (resumed: finished chunks of an earlier run were read from disk)."
               if args.resume else "."), "")
    steps: dict[Study, Callable[[_Report, Sizes], None]] = {
        "validation": _validation, "closed-form": lambda r, s: _closed_form_rows(r),
        "sobol-check": _sobol_check, "sobol": _sobol_maneuvers, "uncertainty": _uncertainty,
        "braking-gap": _braking_gap, "scorecard": _scorecard, "predict": _prediction,
        "diagnosis": _diagnosis}
    for name in chosen:
        steps[name](rep, sizes)
        if not args.quiet:
            print(f"{name}: done ({time.perf_counter() - start:.0f} s so far)", flush=True)
    total = time.perf_counter() - start
    if rep.resumed:
        rep.add("## Chunks read from disk", "",
                "| study | runs read from finished chunks | damaged chunks run again |",
                "|---|---|---|")
        for label, c in rep.resumed:
            rep.add(f"| {label} | {c['resumed_runs']} | {c['damaged_chunks_rerun']} |")
        rep.add("")
    rep.add("## Timings", "", "| study | wall time (s) |", "|---|---|")
    for label, t in rep.timings:
        rep.add(f"| {label} | {t:.1f} |")
    rep.add(f"| total | {total:.1f} |", "")
    write_text_atomically(rep._check("report.md"), "\n".join(rep.lines) + "\n")
    record.wrote("report.md")
    damaged = sum(c["damaged_chunks_rerun"] for _, c in rep.resumed)
    print(f"wrote {out / 'report.md'} ({total:.0f} s"
          + (f"; {damaged} damaged chunks were run again" if damaged else "") + ")")
    return 0


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Adds ``reproduce``."""
    parser = sub.add_parser("reproduce", help="run the thesis's studies into one folder")
    parser.add_argument("--out", default="reproduce", help="output folder (default ./reproduce)")
    parser.add_argument("--full", action="store_true", help="use the thesis's sample sizes")
    parser.add_argument("--only", nargs="+", metavar="STUDY", choices=STUDIES,
                        help="run only these studies")
    parser.add_argument("--threads", type=_args.threads, default=None,
                        help="workers (default: all cores)")
    parser.add_argument("--backend", choices=("local", "ray"), default="local")
    parser.add_argument("--resume", action="store_true",
                        help="continue an earlier run in OUT from its finished chunks")
    add_force_argument(parser)
    parser.add_argument("--quiet", action="store_true", help="no progress output")
    parser.set_defaults(func=_reproduce)
