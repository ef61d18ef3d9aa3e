"""The workbench commands' text: the comparison table, the diagnosis' ranking and verdict, and the diagnosis'
sections of the HTML report."""

from __future__ import annotations

import numpy as np
import pandas as pd

from awd_sim.workbench.residual.compare import CompareResult, verdict_word

__all__ = ["format_result", "format_diagnosis"]


def _num(v: float, fmt: str) -> str:
    return "n/a" if v is None or not np.isfinite(v) else format(v, fmt)


def _verdict_text(s) -> str:
    """PASS/FAIL with why: the noise regime (error in multiples of the noise floor) or the failed checks."""
    if s.status in ("flat", "checks"):
        failed = [k for k, c in s.checks.items() if not c["pass"]]
        flat = " (flat)" if s.status == "flat" else ""
        return f"PASS{flat}" if s.passed else f"FAIL{flat} (" + ", ".join(failed) + ")"
    ratio = f"{s.error_to_noise:.1f}x noise"
    return f"{verdict_word(s.passed)} ({s.status}: {ratio})"


def format_result(result: CompareResult) -> str:
    """Per-signal text table (r, NRMSE, fit %, ISO 18571 total, noise floor, verdict), the time offset, the verdict.

    A flat (constant) measured signal shows ``flat`` instead of the undefined normalised metrics; a signal without
    data shows ``no data`` and its reason; r, fit and ISO of a signal that is not excited beyond its noise show
    ``-`` (not judged)."""
    lines = [f"{'signal':18s} {'r':>8s} {'nrmse':>8s} {'fit%':>8s} {'iso':>6s} {'noise':>9s}  verdict"]
    for name, s in result.signals.items():
        m = s.metrics
        noise = f"{s.noise.sigma:9.3g}" if s.noise.measurable else f"{'-':>9s}"
        if s.status == "flat":
            cols = f"{'flat':>8s} {'flat':>8s} {'flat':>8s} {'flat':>6s}"
        elif s.excited is False:
            cols = f"{'-':>8s} {'-':>8s} {'-':>8s} {'-':>6s}"
        else:
            cols = (
                f"{_num(m.r, '8.4f')} {_num(m.nrmse, '8.4f')} {_num(m.fit_percent, '8.1f')} "
                f"{_num(m.iso18571.total, '6.3f')}"
            )
        lines.append(f"{name:18s} {cols} {noise}  {_verdict_text(s)}")
    for name, why in result.skipped.items():
        req = "  FAIL (required signal)" if name in result.missing_required else ""
        lines.append(f"{name:18s} no data ({why}){req}")
    off = "not estimated" if result.time_offset is None else f"{result.time_offset:+.3f} s"
    lines.append(f"time offset: {off}  (measured(t) = simulated(t - offset))")
    n_fail = sum(not s.passed for s in result.signals.values())
    if result.passed:
        verdict = "PASS"
    else:
        parts = [f"{n_fail} of {len(result.signals)} compared signals fail"] if n_fail else []
        if result.missing_required:
            parts.append(f"required signal(s) without data: {', '.join(result.missing_required)}")
        verdict = f"FAIL ({'; '.join(parts)})"
    lines.append(f"overall: {verdict}")
    return "\n".join(lines)


def _html(text: str) -> str:
    import html

    return html.escape(str(text))


def _param_text(values: dict[str, float], sigma: dict[str, float], units: dict[str, str]) -> str:
    parts = []
    for k, v in values.items():
        s = sigma.get(k)
        pm = f" +- {s:.2g}" if s is not None and np.isfinite(s) else ""
        parts.append(f"{k}={v:.4g}{pm} {units.get(k, '')}".rstrip())
    return ", ".join(parts) or "(no parameter)"


def _candidate_params(c, units: dict[str, str]) -> str:
    """Fitted values +- 1 sigma; an effect whose parameters were not fitted shows its values as 'not fitted'."""
    if c.fitted:
        return _param_text({k: c.values[k] for k in c.fitted}, c.uncertainty, units)
    if not c.params:
        return "(no parameter)"
    return "not fitted (no influence on the residual): " + _param_text({k: c.values[k] for k in c.params}, {}, units)


def format_diagnosis(diag, top: int = 5) -> str:
    """Ranking of the candidate effects (explained fraction, BIC, fitted values +- 1 sigma) and the verdict."""
    lines = [f"{'rank':>4s} {'effect':26s} {'explained':>9s} {'BIC':>11s}  fitted parameters (+- 1 sigma)"]
    for i, c in enumerate(diag.effects[:top]):
        units = {p.name: p.unit for p in c.effect.params}
        state = "" if c.was_enabled else "switch on; "
        lines.append(
            f"{i:4d} {c.name:26s} {100 * c.explained_fraction:8.1f}% {c.bic:11.1f}  "
            f"{state}{_candidate_params(c, units)}"
        )
    lines.append(f"time offset: {diag.time_offset:+.3f} s; {diag.n_simulations} simulations")
    best = diag.best
    if getattr(diag, "verdict", ""):  # hypotheses + verdict (awd_sim.workbench.verdict)
        lines.extend(diag.verdict_lines())
    if best is None:
        lines.append("verdict: no candidate effect applies to this vehicle")
    elif diag.unexplained and getattr(diag, "verdict", "unexplained") in ("unexplained", "consistent"):
        if not getattr(diag, "verdict", ""):
            lines.append(
                f"verdict: UNEXPLAINED - the best candidate ({best.name}) explains "
                f"{100 * best.explained_fraction:.0f} % < {100 * diag.threshold:.0f} % of the residual; "
                "no effect is forced"
            )
        sig = diag.residual_signature
        for s in sig.get("strongest", [])[:3]:
            lines.append(f"  residual of {s['signal']} correlates with {s['regressor']}: r = {s['r']:+.2f}")
        delayed = sig.get("delayed_signals", {})
        for name, lag in delayed.items():
            gain = sig.get("lag_residual_gain", {}).get(name, float("nan"))
            lines.append(
                f"  {name} lags the model by {lag:+.3f} s (the shift removes {100 * gain:.0f} % of its residual)"
            )
        if not delayed:
            lines.append(
                "  per-signal time offset: no significant offset (every lag is below two samples or removes less "
                "than 10 % of the residual)"
            )
    elif not diag.unexplained and not getattr(diag, "verdict", ""):
        conf = diag.confirmed.get("explained_fraction")
        extra = f" (re-simulated: {100 * conf:.1f} %)" if conf is not None else ""
        lines.append(f"verdict: {best.name} explains {100 * best.explained_fraction:.1f} % of the residual{extra}")
    return "\n".join(lines)


def _diagnosis_sections(diag, before: CompareResult, after: CompareResult | None) -> list:
    """The diagnosis in the HTML report: the verdict first, the candidates, every 95 % interval, the residual
    signature of the starting model (correlations and lags), the error before/after."""
    from awd_sim.workbench.reporting.report import ReportSection, plot_error_vs_iteration

    rows = [
        {
            "rank": i,
            "effect": c.name,
            "explained %": 100 * c.explained_fraction,
            "BIC": c.bic,
            "was enabled": c.was_enabled,
            "fitted": _candidate_params(c, {}),
            "equation": c.effect.equation,
        }
        for i, c in enumerate(diag.effects)
    ]
    word = (diag.verdict or ("unexplained" if diag.unexplained else "confident")).upper()
    lines = format_diagnosis(diag, top=0).splitlines()[1:]  # after the ranking's header: offset, verdict, signature
    text = "".join(f"<li>{_html(line.strip())}</li>" for line in lines)
    figures = []
    if after is not None:
        results = [before, after]
        labels = ["model", f"+ {diag.best.name}"]
        figures = [("diagnosis_nrmse.png", lambda p: plot_error_vs_iteration(results, p, labels=labels))]
    intervals = pd.DataFrame(_interval_rows(diag))
    tables = [("Candidate effects", pd.DataFrame(rows))]
    if len(intervals):
        tables.append(("95 % intervals (every candidate with a fitted parameter; an applied pair's)", intervals))
    tables += _signature_tables(diag.residual_signature)
    note = "" if len(intervals) else "<p>No candidate has a 95 % interval (nothing was fitted).</p>"
    html = f"<p class='verdict'>Verdict: <b>{_html(word)}</b></p><ul>{text}</ul>{note}"
    return [ReportSection("Diagnosis", html=html, tables=tables, figures=figures)]


def _param_units(c) -> dict[str, str]:
    """Unit per parameter name of a candidate (a hypothesis' short names, or the catalogue effect's)."""
    h = getattr(c, "hypothesis", None)
    params = h.params if h is not None else c.effect.params
    return {getattr(p, "short", None) or p.name: p.unit for p in params}


def _interval_rows(diag) -> list[dict]:
    """One row per (candidate, parameter with a 95 % interval): value, unit, bounds; then an applied pair's."""
    rows = []
    for i, c in enumerate(diag.effects):
        units = _param_units(c)
        for k, (lo, hi) in getattr(c, "interval", {}).items():
            rows.append({"rank": i, "effect": c.name, "parameter": k, "unit": units.get(k, ""),
                         "value": c.values.get(k, float("nan")), "95 % low": lo, "95 % high": hi})  # fmt: skip
    pair = diag.pair or {}
    for path, (lo, hi) in (pair.get("intervals") or {}).items():  # {dotted path: (lo, hi)}
        rows.append({"rank": "pair", "effect": " + ".join(pair.get("names", [])), "parameter": path, "unit": "",
                     "value": (pair.get("values") or {}).get(path, float("nan")), "95 % low": lo,
                     "95 % high": hi})  # fmt: skip
    return rows


def _signature_tables(sig: dict) -> list[tuple[str, pd.DataFrame]]:
    """The residual signature of the starting model as tables: correlation per signal and regressor, lags."""
    if not sig:
        return []
    corr = pd.DataFrame.from_dict(sig.get("correlation", {}), orient="index")
    corr.insert(0, "signal", corr.index)
    lag = sig.get("lag_s", {})
    lags = pd.DataFrame(
        {
            "signal": list(lag),
            "lag [s]": list(lag.values()),
            "residual removed by the shift": [sig.get("lag_residual_gain", {}).get(c, float("nan")) for c in lag],
            "delayed": ["yes" if c in sig.get("delayed_signals", {}) else "no" for c in lag],
        }
    )
    return [
        ("Residual signature: correlation of measured - simulated with each regressor (starting model)", corr),
        ("Residual signature: lag of each signal behind the model (starting model)", lags),
    ]
