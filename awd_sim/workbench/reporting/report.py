"""Report of a comparison: PNG plots (matplotlib, Agg), a self-contained HTML page and the JSON result.

``write_report(result, out_dir, extra_sections=[...])`` writes into ``out_dir``::

    index.html          summary table, failing windows, per-signal plots, regime heat map, extra sections
    result.json         CompareResult.to_json()
    signal_<name>.png   measured vs simulated, residual with its tolerance corridor, failing windows shaded
    regimes.png/.csv    NRMSE per (regime x signal), see awd_sim.workbench.reporting.where (no .png for a log with one
                        regime per kind: a uniform map compares nothing)

One vocabulary: a signal or the comparison is PASS or FAIL (``verdict`` in the JSON, the summary's ``verdict``
column, the plot titles, the CLI); a check that failed without deciding (the noise regime) has its own column.

Later steps (diagnosis, apply loop) add content through :class:`ReportSection`: an HTML fragment, tables
and figures; a figure is ``(file_name, writer)`` where ``writer(path)`` saves a PNG to ``path``, e.g.
``ReportSection("Iterations", figures=[("iter.png", lambda p: plot_error_vs_iteration(results, p))])``.
"""

from __future__ import annotations

import html
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from awd_sim.conventions import conventions  # noqa: E402
from awd_sim.workbench.reporting.where import regime_breakdown  # noqa: E402
from awd_sim.workbench.residual.compare import CompareResult, SignalResult, verdict_word  # noqa: E402

__all__ = [
    "ReportSection", "plot_signal", "plot_signals", "plot_regime_heatmap", "plot_error_vs_iteration", "write_report",
    "write_page",
]  # fmt: skip

_PNG_META = {"Software": None}


@dataclass(frozen=True)
class ReportSection:
    """Extra report content: ``html`` is a trusted fragment; tables are (caption, DataFrame); figures are
    (png file name relative to the report directory, writer called with the full path)."""

    title: str
    html: str = ""
    tables: Sequence[tuple[str, pd.DataFrame]] = ()
    figures: Sequence[tuple[str, Callable[[Path], object]]] = ()


def _unit(name: str) -> str:
    s = conventions().signals.get(name)
    return s.unit if s else ""


def _fmt(v: float | None, digits: int = 4) -> str:
    return "n/a" if v is None or not np.isfinite(v) else f"{v:.{digits}g}"


def plot_signal(result: CompareResult, name: str, path: str | Path) -> Path:
    """Measured vs simulated (top) and residual sim - meas with its tolerance corridor (bottom) [PNG]."""
    sr = result.signals[name]
    t = result.t
    y, s = result.measured[name].to_numpy(), result.simulated[name].to_numpy()
    fig, (ax0, ax1) = plt.subplots(2, 1, sharex=True, figsize=(10, 5.5), height_ratios=(2, 1))
    ax0.plot(t, y, color="k", lw=1.0, label="measured")
    ax0.plot(t, s, color="tab:orange", lw=1.0, label="simulated")
    ax1.plot(t, s - y, color="tab:blue", lw=0.8, label="residual sim - meas")
    ax1.fill_between(t, -sr.tolerance, sr.tolerance, color="tab:green", alpha=0.15, label="tolerance corridor")
    if sr.centre:  # the log fails everywhere: its windows are where it leaves its median +- the half-width
        for k, edge in enumerate((sr.centre - sr.tolerance, sr.centre + sr.tolerance)):
            label = "corridor about the log-wide offset" if k == 0 else None
            ax1.axhline(edge, color="tab:red", ls="--", lw=0.8, label=label)
    for k, w in enumerate(sr.windows):
        for ax in (ax0, ax1):
            ax.axvspan(w.t_start, w.t_end, color="tab:red", alpha=0.15, label="failing window" if k == 0 else None)
    m = sr.metrics
    ax0.set_title(
        f"{name}  [{verdict_word(sr.passed)}]  r={_fmt(m.r)}  NRMSE={_fmt(m.nrmse, 3)}  "
        f"fit={_fmt(m.fit_percent, 3)} %  ISO={_fmt(m.iso18571.total, 3)}"
    )
    unit = _unit(name)
    ax0.set_ylabel(f"{name} [{unit}]")
    ax1.set_ylabel(f"residual [{unit}]")
    ax1.set_xlabel("t [s]")
    ax0.legend(loc="upper right", fontsize=8)
    ax1.legend(loc="upper right", fontsize=8)
    for ax in (ax0, ax1):
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=90, metadata=_PNG_META)
    plt.close(fig)
    return path


#: fewest signal plots per process worth a forked process (one plot: ~0.16 s; a fork and the result's pickle: ~0.05 s)
PLOTS_PER_PROCESS = 4


def plot_signals(result: CompareResult, out_dir: Path, processes: int | None = None) -> list[Path]:
    """:func:`plot_signal` of every signal of ``result`` into ``out_dir/signal_<name>.png``, in signal order, on up
    to ``processes`` processes forked from this one (default: this machine's cores; 0 or 1: in this process). Each plot
    is its own figure, so the PNGs are the same bytes either way (tests/test_workbench_report.py); matplotlib
    holds the GIL, so threads would not share the work."""
    names = list(result.signals)
    paths = [out_dir / f"signal_{n}.png" for n in names]
    cores = (os.cpu_count() or 1) if processes is None else max(processes, 1)
    n_proc = min(cores, len(names) // PLOTS_PER_PROCESS)
    if n_proc <= 1:
        return [plot_signal(result, n, p) for n, p in zip(names, paths, strict=True)]
    from awd_sim.resident import forked_pool

    chunks = [(result, names[k::n_proc], paths[k::n_proc]) for k in range(n_proc)]
    with forked_pool(n_proc) as pool:
        list(pool.map(_plot_chunk, chunks))
    return paths


def _plot_chunk(job: tuple[CompareResult, list[str], list[Path]]) -> None:
    result, names, paths = job
    for n, p in zip(names, paths, strict=True):
        plot_signal(result, n, p)


def plot_regime_heatmap(breakdown: pd.DataFrame, path: str | Path) -> Path:
    """Heat map of NRMSE (rows: regime, columns: signal) from :func:`regime_breakdown` [PNG]."""
    rows = list(dict.fromkeys(zip(breakdown["regime_kind"], breakdown["regime"], strict=True)))
    cols = list(dict.fromkeys(breakdown["signal"]))
    grid = np.full((len(rows), len(cols)), np.nan)
    ri = {r: i for i, r in enumerate(rows)}
    ci = {c: j for j, c in enumerate(cols)}
    for kind, reg, sig, v in zip(
        breakdown["regime_kind"], breakdown["regime"], breakdown["signal"], breakdown["nrmse"], strict=True
    ):
        grid[ri[(kind, reg)], ci[sig]] = v
    fig, ax = plt.subplots(figsize=(max(6, 0.55 * len(cols) + 3), max(3, 0.3 * len(rows) + 1.5)))
    im = ax.imshow(np.ma.masked_invalid(grid), aspect="auto", cmap="viridis")
    ax.set_xticks(range(len(cols)), cols, rotation=60, ha="right", fontsize=8)
    ax.set_yticks(range(len(rows)), [f"{k}: {r}" for k, r in rows], fontsize=8)
    vmax = float(np.nanmax(grid)) if np.isfinite(grid).any() else 0.0
    if grid.size <= 800:
        for i in range(len(rows)):
            for j in range(len(cols)):
                if np.isfinite(grid[i, j]):
                    colour = "k" if grid[i, j] > 0.6 * vmax else "w"
                    ax.text(j, i, f"{grid[i, j]:.2g}", ha="center", va="center", fontsize=6, color=colour)
    # on two lines: on one, the label is longer than a heat map of a few rows is tall and was cut at both ends
    fig.colorbar(im, ax=ax).set_label("NRMSE (RMSE / range\nof measured over the run)", fontsize=8)
    ax.set_title("Error by operating regime")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=90, metadata=_PNG_META)
    plt.close(fig)
    return path


_METRIC_GET: dict[str, Callable] = {
    "nrmse": lambda m: m.nrmse,
    "r": lambda m: m.r,
    "fit_percent": lambda m: m.fit_percent,
    "iso": lambda m: m.iso18571.total,
    "max_abs_error": lambda m: m.max_abs_error,
    "bias": lambda m: m.bias,
}


def plot_error_vs_iteration(
    results: Sequence[CompareResult],
    path: str | Path,
    *,
    metric: str = "nrmse",
    signals: Sequence[str] | None = None,
    labels: Sequence[str] | None = None,
) -> Path:
    """``metric`` (nrmse, r, fit_percent, iso, max_abs_error, bias) per signal over a sequence of results [PNG]."""
    if metric not in _METRIC_GET:
        raise ValueError(f"unknown metric {metric!r}; expected one of {sorted(_METRIC_GET)}")
    if not results:
        raise ValueError("plot_error_vs_iteration needs at least one CompareResult")
    if signals is None:
        signals = list(dict.fromkeys(n for r in results for n in r.signals))
    x = np.arange(len(results))
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for name in signals:
        v = [_METRIC_GET[metric](r.signals[name].metrics) if name in r.signals else np.nan for r in results]
        ax.plot(x, v, marker="o", ms=3, lw=1, label=name)
    ax.set_xticks(x, labels if labels is not None else [r.label or str(i) for i, r in enumerate(results)])
    ax.set_xlabel("iteration")
    ax.set_ylabel(metric)
    ax.set_title(f"{metric} versus iteration")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=max(1, len(signals) // 12 + 1), loc="best")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=90, metadata=_PNG_META)
    plt.close(fig)
    return path


def _summary_table(result: CompareResult) -> pd.DataFrame:
    rows = []
    for n, s in result.signals.items():
        m = s.metrics
        rows.append(
            {
                "signal": n,
                "unit": _unit(n),
                "verdict": verdict_word(s.passed),
                "status": s.status,
                "noise floor": s.noise.sigma if s.noise.measurable else float("nan"),
                "rmse / noise": s.error_to_noise,
                "r": m.r,
                "nrmse": m.nrmse,
                "fit %": m.fit_percent,
                "bias": m.bias,
                "max |err|": m.max_abs_error,
                "t max err [s]": m.t_max_error,
                "ISO corridor": m.iso18571.corridor,
                "ISO phase": m.iso18571.phase,
                "ISO magnitude": m.iso18571.magnitude,
                "ISO slope": m.iso18571.slope,
                "ISO total": m.iso18571.total,
                "failed decisive checks": ", ".join(k for k, c in s.checks.items() if _decisive_fail(c)),
                "failed, not decisive (noise regime)": ", ".join(
                    k for k, c in s.checks.items() if not c["pass"] and c.get("decisive") is False
                ),
            }
        )
    return pd.DataFrame(rows)


def _decisive_fail(check: dict) -> bool:
    """A failed check that decides the verdict (in the noise regime only ``noise_k`` decides)."""
    return not check["pass"] and check.get("decisive", True) is not False


def one_regime(breakdown: pd.DataFrame) -> bool:
    """True when every regime kind of the log has a single regime: a heat map would be one uniform row per kind,
    comparing nothing with anything (the summary table says the same)."""
    return bool(len(breakdown)) and bool((breakdown.groupby("regime_kind")["regime"].nunique() <= 1).all())


def _offset_note(s: SignalResult) -> str:
    """Why a signal that fails everywhere has its windows about its median, in one sentence (HTML)."""
    unit = html.escape(_unit(s.name))
    rest = "its windows are where it leaves that offset" if s.windows else "it never leaves that offset"
    return (
        f"<li>{html.escape(s.name)}: outside its corridor (+-{s.tolerance:.4g} {unit}) over "
        f"{100 * s.outside_fraction:.0f} % of the log, about a log-wide offset of {s.centre:+.4g} {unit} (the "
        f"median residual); {rest} +- {s.tolerance:.4g} {unit}.</li>"
    )


def _windows_html(result: CompareResult) -> list[str]:
    """The failing windows of the failing signals: where the residual leaves its corridor (where.py)."""
    failing = [s for s in result.signals.values() if not s.passed]
    parts = ["<h2>Failing time windows (of the failing signals)</h2>"]
    if not failing:
        return [*parts, "<p>None: no signal fails.</p>"]
    offsets = [_offset_note(s) for s in failing if s.centre]
    if offsets:
        parts.append(f"<ul class='offsets'>{''.join(offsets)}</ul>")
    wins = [{**w.to_dict(), "corridor centre": s.centre} for s in failing for w in s.windows]
    if wins:
        parts.append(_table_html(pd.DataFrame(wins)))
    inside = [s.name for s in failing if not s.windows and not s.centre]
    if inside:
        parts.append(
            f"<p>{html.escape(', '.join(inside))}: in their corridors sample by sample; they fail on their "
            "overall metrics.</p>"
        )
    return parts


def _regimes_html(result: CompareResult, out: Path) -> list[str]:
    """The error by operating regime: regimes.csv, and a heat map unless the log has one regime per kind."""
    br = regime_breakdown(result.measured, result.simulated, list(result.signals))
    br.to_csv(out / "regimes.csv", index=False)
    parts = ["<h2>Error by operating regime</h2>"]
    if not len(br):
        return [*parts, "<p>No regime signals available.</p>"]
    if one_regime(br):
        kinds = ", ".join(f"{k}: {r}" for k, r in dict.fromkeys(zip(br["regime_kind"], br["regime"], strict=True)))
        return [
            *parts,
            f"<p class='one-regime'>One regime per kind only ({html.escape(kinds)}): no heat map, the summary above "
            "is that regime. Table: <a href='regimes.csv'>regimes.csv</a>.</p>",
        ]
    plot_regime_heatmap(br, out / "regimes.png")
    return [
        *parts,
        "<img src='regimes.png' alt='regime heat map'>",
        "<p>Table: <a href='regimes.csv'>regimes.csv</a> (n, RMSE, bias, NRMSE per regime and signal).</p>",
    ]


def _table_html(df: pd.DataFrame) -> str:
    return df.to_html(index=False, escape=True, float_format=lambda v: f"{v:.4g}", na_rep="n/a", border=0)


_CSS = """body{font-family:sans-serif;margin:1.5em;max-width:1200px}table{border-collapse:collapse;font-size:12px}
td,th{border:1px solid #ccc;padding:2px 6px;text-align:right}th{background:#eee}img{max-width:100%}
h2{border-bottom:1px solid #999}.pass{color:#070}.fail{color:#a00}"""


def _sections_html(sections: Sequence[ReportSection], out: Path) -> list[str]:
    parts = []
    for sec in sections:
        parts.append(f"<h2>{html.escape(sec.title)}</h2>{sec.html}")
        for caption, df in sec.tables:
            parts += [f"<h3>{html.escape(caption)}</h3>", _table_html(df)]
        for fname, writer in sec.figures:
            if Path(fname).name != fname:
                raise ValueError(f"report figure name must be a plain file name, got {fname!r}")
            writer(out / fname)
            parts.append(f"<img src='{html.escape(fname)}' alt='{html.escape(fname)}'>")
    return parts


def write_report(
    result: CompareResult,
    out_dir: str | Path,
    extra_sections: Sequence[ReportSection] = (),
    *,
    title: str = "awd_sim validation report",
    regimes: bool = True,
    first_sections: Sequence[ReportSection] = (),
    overall: str = "Overall",
    processes: int | None = None,
) -> Path:
    """Write plots, ``result.json`` and ``index.html`` into ``out_dir``; returns the HTML path. ``first_sections``
    come before the whole-vehicle summary (the per-subsystem table, a diagnosis), ``extra_sections`` after the
    signals; ``overall`` names what the comparison's PASS/FAIL line judges; ``processes``: see
    :func:`plot_signals`."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "result.json").write_text(result.to_json() + "\n")
    verdict = verdict_word(result.passed)
    offset = "not estimated" if result.time_offset is None else f"{result.time_offset:.4f} s"
    parts = [
        f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>",
        f"<style>{_CSS}</style></head><body><h1>{html.escape(title)}</h1>",
        f"<p>{html.escape(overall)}: <b class='{verdict.lower()}'>{verdict}</b>. Time span {result.t[0]:.3f} .. "
        f"{result.t[-1]:.3f} s, grid {result.dt:.4g} s, time offset {offset} "
        f"(measured(t) = simulated(t - offset)). Thresholds: {html.escape(result.thresholds.source)}. "
        "Data: <a href='result.json'>result.json</a>.</p>",
    ]
    parts += _sections_html(first_sections, out)
    parts += ["<h2>Summary (the whole vehicle)</h2>", _table_html(_summary_table(result))]
    if result.skipped:
        skipped = pd.DataFrame(
            {
                "signal": list(result.skipped),
                "data": "no data",
                "reason": list(result.skipped.values()),
                "required": ["yes: FAIL" if n in result.missing_required else "no" for n in result.skipped],
            }
        )
        parts += ["<h3>Signals without data (not compared)</h3>", _table_html(skipped)]
    parts += _windows_html(result)
    parts.append("<h2>Signals</h2>")
    for n, png in zip(result.signals, plot_signals(result, out, processes), strict=True):
        parts.append(f"<h3>{html.escape(n)}</h3><img src='{png.name}' alt='{html.escape(n)}'>")
    if regimes:
        parts += _regimes_html(result, out)
    parts += _sections_html(extra_sections, out)
    parts.append("</body></html>\n")
    index = out / "index.html"
    index.write_text("\n".join(parts))
    return index


def write_page(out_dir: str | Path, title: str, sections: Sequence[ReportSection], intro_html: str = "") -> Path:
    """One HTML page ``index.html`` in ``out_dir`` of ``sections`` (tables, figures), the reports' style; a page
    that is not about one log (a campaign). ``intro_html`` is a trusted fragment. Returns its path."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    parts = [
        f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>",
        f"<style>{_CSS}</style></head><body><h1>{html.escape(title)}</h1>{intro_html}",
        *_sections_html(sections, out),
        "</body></html>\n",
    ]
    index = out / "index.html"
    index.write_text("\n".join(parts))
    return index
