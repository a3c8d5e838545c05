"""The report of a sweep: ``summary.md`` and figures, from ``results.parquet``.

Per case (mission x current x method): the number of runs, the completion rate, and the median
and 5-95 % band of propulsion energy (J, ``energy_J``), travel time (s) and 3D cross-track
error (m) over the completed runs; with a vehicle that has a hotel load (``hotel_load_W``),
also of the total energy (J, ``total_energy_J`` = propulsion + hotel). Per method other than
LOS: the paired saving against LOS, per sample ``100 (E_los - E_method) / E_los`` (%), over
the samples in which both runs completed -- the methods saw the same disturbance realisation
in a sample, so this is a paired comparison --, of the propulsion energy, and with a hotel
load of the total energy too.

Figures (:class:`matplotlib.figure.Figure`, no pyplot), one pair per mission:
``cases_<mission>.png`` (median and 5-95 % band of the three metrics per current and method)
and ``savings_<mission>.png`` (the distribution of the paired saving per current: box
quartiles, whiskers 5-95 %).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from ..io import write_text_atomic
from ..methods import method_label
from .spec import SweepSpec
from .store import writing

#: Metrics of the case table: column, label, unit, decimals.
METRICS = (("energy_J", "propulsion energy", "J", 1), ("travel_time_s", "travel time", "s", 1),
           ("cross_track_m", "cross-track", "m", 3))
#: The metric added when the vehicle has a hotel load.
TOTAL_ENERGY = ("total_energy_J", "total energy", "J", 1)
#: The energies a saving can be of: column, what the tables call it.
ENERGIES = {"energy_J": "propulsion energy", "total_energy_J": "total energy (propulsion + "
                                                               "hotel)"}
#: The benchmark the savings are measured against.
BASELINE = "los"


def _band(values) -> tuple[float, float, float]:
    """Median, 5 % and 95 % percentiles of the finite values (NaN if there are none)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if len(v) == 0:
        return math.nan, math.nan, math.nan
    p5, p50, p95 = np.percentile(v, [5.0, 50.0, 95.0])
    return float(p50), float(p5), float(p95)


def has_hotel_load(df) -> bool:
    """Whether any run of ``df`` has a hotel energy (the vehicle has a ``hotel_load_W``)."""
    return "hotel_energy_J" in df and bool((df["hotel_energy_J"] != 0.0).any())


def metrics_of(df) -> tuple:
    """The metrics reported for ``df``: :data:`METRICS`, and :data:`TOTAL_ENERGY` with a hotel
    load."""
    return (*METRICS, TOTAL_ENERGY) if has_hotel_load(df) else METRICS


def case_table(df):
    """One row per case (mission, current, method) in the results' order: n, completion
    rate, and median / p5 / p95 of each metric (:func:`metrics_of`) over the completed runs."""
    import pandas as pd

    metrics = metrics_of(df)
    rows = []
    for (mission, current, method), g in df.groupby(["mission", "current", "method"],
                                                    sort=False):
        done = g[g["completed"]]
        row = {"mission": mission, "current": current, "method": method, "runs": len(g),
               "completed": len(done), "completion_rate": len(done) / len(g)}
        for col, *_ in metrics:
            row[f"{col}_median"], row[f"{col}_p5"], row[f"{col}_p95"] = _band(done[col])
        rows.append(row)
    return pd.DataFrame(rows)


def paired_savings(df, baseline: str = BASELINE, energy: str = "energy_J"):
    """Per sample and method: ``100 (E_baseline - E_method) / E_baseline`` (%).

    ``energy``: the column ``E`` is (:data:`ENERGIES`: propulsion ``energy_J``, the default,
    or ``total_energy_J``). Only the samples in which both runs completed. Columns: mission,
    current, sample, method, saving_pct.
    """
    import pandas as pd

    done = df[df["completed"]]
    base = done[done["method"] == baseline][["mission", "current", "sample", energy]]
    base = base.rename(columns={energy: "baseline_J"})
    other = done[done["method"] != baseline]
    paired = other.merge(base, on=["mission", "current", "sample"], how="inner", sort=False)
    paired["saving_pct"] = 100.0 * (paired["baseline_J"] - paired[energy]) \
        / paired["baseline_J"]
    return pd.DataFrame(paired[["mission", "current", "sample", "method", "saving_pct"]])


def saving_table(df, baseline: str = BASELINE, energy: str = "energy_J"):
    """Per mission, current and method: pairs, median and 5-95 % of the saving (of
    ``energy``, see :func:`paired_savings`), the share of samples with a positive saving."""
    import pandas as pd

    savings = paired_savings(df, baseline, energy)
    rows = []
    for (mission, current, method), g in savings.groupby(["mission", "current", "method"],
                                                         sort=False):
        median, p5, p95 = _band(g["saving_pct"])
        rows.append({"mission": mission, "current": current, "method": method,
                     "pairs": len(g), "saving_median_pct": median, "saving_p5_pct": p5,
                     "saving_p95_pct": p95, "saving_mean_pct": float(g["saving_pct"].mean()),
                     "positive_share": float((g["saving_pct"] > 0).mean())})
    return pd.DataFrame(rows)


def _fmt(value, decimals: int) -> str:
    return "n/a" if value is None or not math.isfinite(value) else f"{value:.{decimals}f}"


def _uncertainty_lines(spec: SweepSpec) -> list[str]:
    ident = spec.uncertainty.display()
    if not ident:
        return ["- uncertainty: none (the paper's perfect knowledge)"]
    return [f"- uncertainty, {name}: " + ", ".join(f"{k} = {v:g}" if isinstance(v, float)
                                                    else f"{k} = {v}" for k, v in d.items())
            for name, d in ident.items()]


def _fault_lines(spec: SweepSpec) -> list[str]:
    """The line of ``summary.md`` on the spec's thruster faults (none without faults)."""
    if not spec.faults:
        return []
    faults = ", ".join(f"{f.thruster} at {f.at_s:g} s" for f in spec.faults)
    plural = "s" if len(spec.faults) > 1 else ""
    return [f"- thruster fault{plural} in every run: {faults} (the allocation "
            f"re-plans without the failed thruster; a run whose layout left cannot follow the "
            f"path ends `uncontrollable`, not completed)"]


def uncertainty_text(spec: SweepSpec) -> str:
    """What the sweep varied, in one line for the figures' titles."""
    ident = spec.uncertainty.display()
    if not ident:
        return "no uncertainty (the paper's perfect knowledge)"
    return "; ".join(f"{name.replace('_', ' ')}: " + ", ".join(
        f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}" for k, v in d.items())
        for name, d in ident.items())


def summary_markdown(df, spec: SweepSpec) -> str:
    """The text of ``summary.md``."""
    cases = case_table(df)
    metrics = metrics_of(df)
    hotel = has_hotel_load(df)
    hotel_line = [f"- hotel load: {spec.vehicle.hotel_load_W:g} W (hotel energy = the load "
                  f"times the run's time; total energy = propulsion + hotel)"] if hotel else []
    lines = [f"# Sweep: {spec.name}", "",
             f"- runs: {len(df)} ({len(spec.missions)} mission(s) x {len(spec.methods)} method(s) "
             f"x {len(spec.currents)} current(s) x {spec.samples} sample(s)), seed {spec.seed}",
             f"- completed: {int(df['completed'].sum())} of {len(df)}",
             f"- vehicle: {spec.vehicle.name}", *hotel_line, *_fault_lines(spec),
             *_uncertainty_lines(spec),
             f"- spec hash: `{spec.spec_hash}`", "",
             "## Cases", "",
             "Median [5 %, 95 %] over the completed runs of each case.", "",
             "| mission | current (m/s) | method | completed | "
             + " | ".join(f"{label} ({unit})" for _, label, unit, _ in metrics) + " |",
             "|---|---|---|---:|" + "---:|" * len(metrics)]
    for _, r in cases.iterrows():
        cells = [f"{_fmt(r[f'{c}_median'], d)} [{_fmt(r[f'{c}_p5'], d)}, "
                 f"{_fmt(r[f'{c}_p95'], d)}]" for c, _, _, d in metrics]
        lines.append(f"| {r['mission']} | {r['current']} | {method_label(r['method'])} | "
                     f"{r['completed']}/{r['runs']} ({100 * r['completion_rate']:.0f} %) | "
                     + " | ".join(cells) + " |")
    if BASELINE in spec.methods and len(spec.methods) > 1:
        for energy in ("energy_J", "total_energy_J") if hotel else ("energy_J",):
            lines += _saving_lines(df, energy)
    return "\n".join(lines) + "\n"


def _saving_lines(df, energy: str) -> list[str]:
    """The section of ``summary.md`` on the paired saving of ``energy`` (a column)."""
    what = ENERGIES[energy]
    savings = saving_table(df, energy=energy)
    lines = ["", f"## Saving of {what} against {method_label(BASELINE)} (paired per sample)",
             "", f"Per sample `100 (E_{BASELINE} - E_method) / E_{BASELINE}` (%) with E the "
             f"{what} (`{energy}`), over the samples in which both runs completed; the "
             "methods of a sample saw the same disturbances.", "",
             "| mission | current (m/s) | method | pairs | median (%) | 5 % | 95 % "
             "| mean (%) | saving > 0 |",
             "|---|---|---|---:|---:|---:|---:|---:|---:|"]
    for _, r in savings.iterrows():
        lines.append(f"| {r['mission']} | {r['current']} | {method_label(r['method'])} | "
                     f"{r['pairs']} | {_fmt(r['saving_median_pct'], 2)} | "
                     f"{_fmt(r['saving_p5_pct'], 2)} | {_fmt(r['saving_p95_pct'], 2)} | "
                     f"{_fmt(r['saving_mean_pct'], 2)} | "
                     f"{100 * r['positive_share']:.0f} % |")
    if len(savings):
        overall = paired_savings(df, energy=energy)
        for method, g in overall.groupby("method", sort=False):
            median, p5, p95 = _band(g["saving_pct"])
            lines.append(f"\nAll cases, {method_label(method)}: median saving of {what} "
                         f"{_fmt(median, 2)} % [{_fmt(p5, 2)}, {_fmt(p95, 2)}] over "
                         f"{len(g)} pairs.")
    return lines


# ---------------------------------------------------------------------- figures
def _stem(name: str) -> str:
    return re.sub(r"[^\w.-]", "_", str(name))


def cases_figure(cases, mission: str, spec: SweepSpec | None = None):
    """Median and 5-95 % band of energy, travel time and cross-track per current and method;
    the title names the uncertainty studied (``spec``)."""
    from ..plots import METHOD_COLORS, _new_figure

    sub = cases[cases["mission"] == mission]
    currents = list(dict.fromkeys(sub["current"]))
    methods = list(dict.fromkeys(sub["method"]))
    metrics = [m for m in (*METRICS, TOTAL_ENERGY) if f"{m[0]}_median" in sub]
    fig = _new_figure(3.2 * len(metrics), 3.2)
    axes = fig.subplots(1, len(metrics))
    width = 0.7 / max(len(methods), 1)
    for ax, (col, label, unit, _) in zip(axes, metrics, strict=True):
        for k, method in enumerate(methods):
            m = sub[sub["method"] == method].set_index("current").reindex(currents)
            x = np.arange(len(currents)) + (k - (len(methods) - 1) / 2) * width
            med = m[f"{col}_median"].to_numpy(float)
            err = np.vstack((med - m[f"{col}_p5"].to_numpy(float),
                             m[f"{col}_p95"].to_numpy(float) - med))
            ax.errorbar(x, med, yerr=err, fmt="o", capsize=3, ms=4,
                        color=METHOD_COLORS[k % len(METHOD_COLORS)],
                        label=method_label(method))
        ax.set_xticks(np.arange(len(currents)), currents, rotation=30, ha="right", fontsize=8)
        ax.set_ylabel(f"{label} ({unit})")
        ax.set_xlabel("current (m/s, north, east) or field")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    studied = f"\n{uncertainty_text(spec)}" if spec is not None else ""
    fig.suptitle(f"{mission}: median and 5-95 % band{studied}", fontsize=10)
    return fig


def savings_figure(savings, mission: str, spec: SweepSpec | None = None):
    """The paired saving against LOS per current (box: quartiles, whiskers: 5-95 %); the
    title names the uncertainty studied (``spec``)."""
    from ..plots import _new_figure

    sub = savings[savings["mission"] == mission]
    currents = list(dict.fromkeys(sub["current"]))
    methods = list(dict.fromkeys(sub["method"]))
    fig = _new_figure(max(4.0, 1.1 * len(currents) * len(methods) + 1.5), 3.2)
    ax = fig.subplots()
    data, labels = [], []
    for current in currents:
        for method in methods:
            v = sub[(sub["current"] == current) & (sub["method"] == method)]["saving_pct"]
            data.append(v.to_numpy(float))
            labels.append(current if len(methods) == 1 else f"{current}\n{method_label(method)}")
    ax.boxplot(data, whis=(5, 95), showfliers=False)
    for i, v in enumerate(data):
        ax.plot(np.full(len(v), i + 1.0), v, ".", alpha=0.3, color="0.3", ms=3)
    ax.set_xticks(np.arange(1, len(labels) + 1), labels, rotation=30, ha="right", fontsize=8)
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.set_ylabel(f"saving against {method_label(BASELINE)} (%)")
    ax.set_xlabel("current (m/s, north, east) or field" + (", method" if len(methods) > 1
                                                          else ""))
    studied = f"\n{uncertainty_text(spec)}" if spec is not None else ""
    ax.set_title(f"{mission}: paired propulsion-energy saving per sample{studied}",
                 fontsize=10)
    ax.grid(alpha=0.3, axis="y")
    return fig


def write_report(df, spec: SweepSpec, directory: str | Path) -> list[Path]:
    """Write ``summary.md`` and the figures into ``directory`` (each file atomically)."""
    from ..plots import save_figure

    directory = Path(directory)
    written = []
    cases = case_table(df)
    savings = paired_savings(df) if BASELINE in spec.methods else None
    for mission in dict.fromkeys(df["mission"]):
        path = directory / f"cases_{_stem(mission)}.png"
        with writing(path):
            written.append(save_figure(cases_figure(cases, mission, spec), path, dpi=120))
        if savings is not None and (savings["mission"] == mission).any():
            path = directory / f"savings_{_stem(mission)}.png"
            with writing(path):
                written.append(save_figure(savings_figure(savings, mission, spec), path,
                                           dpi=120))
    # summary.md last: its presence says the report is complete
    with writing(directory / "summary.md"):
        written.append(write_text_atomic(directory / "summary.md", summary_markdown(df, spec)))
    return written
