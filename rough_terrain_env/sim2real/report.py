"""The diagnosis as text and as a Markdown report with figures."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from rough_terrain_env.sim2real.diagnose import GapSummary, Result


def _interval(v: float, iv: tuple[float, float]) -> str:
    return f"{v:.3f} [{iv[0]:.3f}, {iv[1]:.3f}]"


def verdict(result: Result) -> str:
    """One sentence: what explains the gap, or that nothing does."""
    if result.accepted:
        names = " + ".join(result.accepted)
        first = result.accepted[0]
        amb = next((s for s in result.ambiguous if first in s), None)
        extra = (f" (these data cannot tell it from {', '.join(x for x in amb if x != first)})"
                 if amb else "")
        control = _interval(result.gap_control.value, result.gap_control.interval)
        after = _interval(result.gap_after.value, result.gap_after.interval)
        return (f"explained by {names}{extra}: held-out gap {control} after retuning the "
                f"factors, {after} with the effect")
    if result.unexplained and result.partial:
        return ("unexplained: " + " + ".join(result.partial) + " reduce the held-out gap "
                "beyond retuning the factors but leave it above the trials' repeatability "
                "(partial candidates, perhaps stand-ins for an effect the library lacks)")
    if result.unexplained:
        return ("unexplained: no candidate effect reduces the held-out gap beyond retuning the "
                "factors, and the gap, or its part common to the repeats, stays above the trials' "
                "repeatability")
    return ("no significant gap: the simulation is as close to the trials as their "
            "repeatability allows, after retuning the factors")


def _corrections(result: Result) -> list[str]:
    """The line naming how many trials' time stamps were put back on the sensor's rate, and by
    how much (none when no trial's were)."""
    if not result.corrections:
        return []
    errors = [c["clock_error"] for c in result.corrections]
    lo, hi = f"{min(errors):+.2%}", f"{max(errors):+.2%}"
    return [f"  time stamps of {len(errors)} trials ran {lo if lo == hi else f'{lo} to {hi}'} "
            "against the sensor's nominal rate (a logger clock): put back on the sensor's "
            "rate before the comparison"]


def format_text(result: Result) -> str:
    """A plain-text summary for the terminal."""
    def g(x: GapSummary) -> str:
        return _interval(x.value, x.interval)

    sg = result.systematic_gap
    lines = [f"dataset {result.dataset}: {result.trials} trials"
             + (f", {len(result.left_out)} left out" if result.left_out else ""),
             *_corrections(result),
             "gap (repeatability units, 0 = as close as the repeats allow):",
             f"  nominal model, all trials    {g(result.gap_before)}",
             f"  factors refitted, held out   {g(result.gap_control)}",
             f"  with the diagnosis, held out {g(result.gap_after)}",
             "  its part common to the repeats " + (
                 f"{_interval(sg.value, sg.interval)} (the systematic gap; sets "
                 f"{min(sg.per_set.values()):.2f} to {max(sg.per_set.values()):.2f})"
                 if sg is not None else "not measured (no set has two held-out repeats)"),
             "where (nominal residual):"]
    for c in result.localization[:5]:
        lines.append(f"  {c.share:5.1%}  {c.channel} {c.phase:13s} {c.window[0]:+.3f}.."
                     f"{c.window[1]:+.3f} s {c.band[0]:.0f}-{c.band[1]:.0f} Hz")
    lines.append("candidates (held-out gain over the refitted factors, interval):")
    for a in result.attribution:
        mark = "*" if a.accepted else " "
        lines.append(f" {mark} {a.effect:22s} {a.gap_reduction:+.3f} [{a.interval[0]:+.3f}, "
                     f"{a.interval[1]:+.3f}]  {a.reason}")
    if result.not_testable:
        lines.append(f"not testable on these data: {', '.join(result.not_testable)}")
    if result.confounded:
        lines.append("confounded with a factor: " + ", ".join(
            f"{c['effect']} ~ {c['with']} (R² {c['r2']})" for c in result.confounded))
    if result.parameter_drift:
        lines.append("factor drift (prior sigmas): " + ", ".join(
            f"{d['factor']} {d['shift_sigma']:+.1f}" for d in result.parameter_drift))
    lines.append(f"verdict: {verdict(result)}")
    lines.append(f"({result.runs} simulations, {result.wall_time:.1f} s)")
    return "\n".join(lines)


#: The report's figures (``ranking`` only when there are candidates).
FIGURES = ("trials.png", "residuals.png", "ranking.png")


def write_figures(result: Result, folder: Path, prefix: str = "") -> list[tuple[str, str]]:
    """Writes the figures of :data:`FIGURES` (names prefixed) into ``folder``; returns each
    written figure's file name and caption."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figs = []
    held = [t for t in result.traces if t.after is not None]
    show = held[:6] if held else result.traces[:6]
    names = ("ax", "ay", "az")
    fig, axes = plt.subplots(len(show), 2, figsize=(11, 2.2 * len(show)), squeeze=False)
    for row, tr in zip(axes, show, strict=True):
        for ax_, c in zip(row, (0, 2), strict=True):
            ax_.plot(tr.tau, tr.data[c], color="k", lw=0.8, label="trial")
            ax_.plot(tr.tau, tr.before[c], color="tab:red", lw=0.8, label="nominal")
            if tr.after is not None:
                ax_.plot(tr.tau, tr.after[c], color="tab:blue", lw=0.8, label="diagnosed")
            ax_.set_title(f"{tr.file} ({tr.group}) {names[c]}", fontsize=8)
            ax_.tick_params(labelsize=7)
    axes[0][0].legend(fontsize=7)
    for ax_ in axes[-1]:
        ax_.set_xlabel("time after the front contact (s)")
    fig.tight_layout()
    p = folder / f"{prefix}trials.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    figs.append((p.name, "Held-out trials (black) against the nominal simulation (red) and the "
                 "diagnosed model (blue)"))

    fig, axes = plt.subplots(3, 1, figsize=(9, 6), sharex=True)
    for c, ax_ in enumerate(axes):
        for tr in result.traces:
            ax_.plot(tr.tau, tr.data[c] - tr.before[c], color="tab:red", lw=0.4, alpha=0.4)
            if tr.after is not None:
                ax_.plot(tr.tau, tr.data[c] - tr.after[c], color="tab:blue", lw=0.4,
                         alpha=0.5)
        ax_.set_ylabel(f"{names[c]} residual (m/s²)", fontsize=8)
    for cell in result.localization[:3]:
        axes[names.index(cell.channel)].axvspan(cell.window[0], cell.window[1],
                                                color="orange", alpha=0.25)
    axes[-1].set_xlabel("time after the front contact (s)")
    fig.tight_layout()
    p = folder / f"{prefix}residuals.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    figs.append((p.name, "Residuals (trial minus simulation): nominal (red), diagnosed (blue); "
                 "the three largest cells shaded"))

    if result.attribution:
        fig, ax_ = plt.subplots(figsize=(7, 0.4 * len(result.attribution) + 1.2))
        ys = np.arange(len(result.attribution))[::-1]
        for y, a in zip(ys, result.attribution, strict=True):
            ax_.errorbar(a.gap_reduction, y, xerr=[[a.gap_reduction - a.interval[0]],
                                                   [a.interval[1] - a.gap_reduction]],
                         fmt="o", color="tab:green" if a.accepted else "tab:gray")
        ax_.axvline(0.0, color="k", lw=0.6)
        ax_.set_yticks(ys, [a.effect for a in result.attribution], fontsize=8)
        ax_.set_xlabel("held-out gap reduction over the refitted factors")
        fig.tight_layout()
        p = folder / f"{prefix}ranking.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        figs.append((p.name, "Candidates ranked by held-out gap reduction (accepted in green)"))
    return figs


def write(result: Result, out: str | Path, dataset: str | Path) -> Path:
    """Writes ``report.md`` and its figures into the folder ``out`` (created)."""
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    figs = write_figures(result, folder)
    names = ("ax", "ay", "az")
    md = ["# Sim-to-real diagnosis", "", f"Dataset: `{dataset}`; {result.trials} trials "
          f"({len(result.left_out)} left out).", "", f"**Verdict:** {verdict(result)}.", "",
          "## Gap", "", "| model | trials | gap | ax | ay | az |", "|---|---|---|---|---|---|"]
    for label, g in (("nominal", result.gap_before), ("factors refitted (held out)",
                                                        result.gap_control),
                     ("diagnosed (held out)", result.gap_after)):
        md.append(f"| {label} | {g.trials} | {_interval(g.value, g.interval)} | "
                  + " | ".join(f"{g.per_channel[c]:.3f}" for c in names) + " |")
    sg = result.systematic_gap
    md += ["", "Gap in repeatability units: 0 means the simulation is as close to a trial as "
           "the repeated trials' own scatter allows (docs/sim2real.md).", "",
           "Part of the diagnosed model's held-out residual common to the repeats (the "
           "systematic gap, 0 when what is left differs from trial to trial): " + (
               f"{_interval(sg.value, sg.interval)}; per set "
               + ", ".join(f"{g} {v:.3f}" for g, v in sg.per_set.items())
               if sg is not None else "not measured, no set has two held-out repeats") + ".",
           "",
           "## Where", "", "| share | channel | phase | window (s) | band (Hz) |",
           "|---|---|---|---|---|"]
    for cell in result.localization:
        md.append(f"| {cell.share:.1%} | {cell.channel} | {cell.phase} | "
                  f"{cell.window[0]:+.3f} to {cell.window[1]:+.3f} | "
                  f"{cell.band[0]:.0f}-{cell.band[1]:.0f} |")
    md += ["", "## Which", "", "| effect | fitted parameters | held-out gain | interval | "
           "signature coefficient | cell drop | verdict |", "|---|---|---|---|---|---|---|"]
    for a in result.attribution:
        params = ", ".join(f"{k} = {v:.4g}" for k, v in a.params.items())
        md.append(f"| {a.effect} | {params} | {a.gap_reduction:+.3f} | [{a.interval[0]:+.3f}, "
                  f"{a.interval[1]:+.3f}] | {a.signature['coefficient']:.2f} | "
                  f"{a.signature['cell_drop']:.2f} | {a.reason} |")
    md += ["", f"Not testable on these data: {', '.join(result.not_testable) or 'none'}.",
           "Confounded with a factor: " + (", ".join(f"{c['effect']} with {c['with']} (R² "
                                                    f"{c['r2']})" for c in result.confounded)
                                           or "none") + ".",
           "Ambiguous: " + ("; ".join(" / ".join(s) for s in result.ambiguous) or "none") + ".",
           "Factor drift in the control refit: " + (", ".join(
               f"{d['factor']} {d['nominal']:.4g} -> {d['fitted']:.4g} "
               f"({d['shift_sigma']:+.1f} sigma)" for d in result.parameter_drift) or "none")
           + ".", ""]
    if result.unexplained_cells:
        md += ["Unexplained cells after the diagnosis:", ""]
        md += [f"- {c.channel}, {c.phase}, {c.window[0]:+.3f} to {c.window[1]:+.3f} s, "
               f"{c.band[0]:.0f}-{c.band[1]:.0f} Hz: {c.share:.1%}" for c in
               result.unexplained_cells]
        md.append("")
    md += ["## For comparison with the literature", "",
           "The first trial of each set against its nominal simulation, and (in brackets) "
           "the set's second trial against its first, the scale repeats allow.", "",
           "| channel | ISO/TS 18571 rating | Sprague-Geers M | Sprague-Geers P |",
           "|---|---|---|---|"]

    def rated(v: dict[str, float], key: str, fmt: str) -> str:
        rep = v.get("repeat_" + key)
        return format(v[key], fmt) + ("" if rep is None else f" ({format(rep, fmt)})")

    for ch, v in result.literature.items():
        md.append(f"| {ch} | {rated(v, 'iso18571_rating', '.3f')} | "
                  f"{rated(v, 'sprague_geers_magnitude', '+.3f')} | "
                  f"{rated(v, 'sprague_geers_phase', '.3f')} |")
    if result.corrections:
        md += ["", "## Corrections", ""] + [f"- {line.strip()}" for line in _corrections(result)]
    md += ["", "## Figures", ""]
    md += [f"![{cap}]({name})\n\n{cap}.\n" for name, cap in figs]
    if result.left_out:
        md += ["## Left out", ""] + [f"- `{x.file}`: {x.reason}" for x in result.left_out]
    (folder / "report.md").write_text("\n".join(md) + "\n")
    return folder / "report.md"
