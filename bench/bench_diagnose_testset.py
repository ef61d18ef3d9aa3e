"""The diagnosis on the test set without the inverse crime (awd_sim.workbench.testset): one table row per case.

    .venv/bin/python bench/bench_diagnose_testset.py [--short] [--cases NAME,...] [--json OUT] [--seed-base N]

Columns: case | signature (testset.signature, an oracle that knows the change: does the log carry it, and the
criterion gain of the true model over the starting one) | verdict(s) per round | hypothesis named | right |
fitted value [95 % interval] vs truth | NRMSE before/after/true model of the applied hypothesis' observables
against the noise-free truth | wall [s] | simulations (all rounds) | best hypothesis per round. Two-effect cases
run up to 3 rounds of diagnose/apply (what ``awd-sim loop`` does). Summary lines: missing-effect and parameter
cases split by what the log can show (a signature and nothing alike: right means confident on the truth; alike
another by physics: ambiguous naming both is right too; no signature: right means nothing claimed), parameter
cases within 15 %, interval coverage, NRMSE reduction, r of the motion signals.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings

import numpy as np

from awd_sim.workbench.testset import cases, make_case, score


def _split_summary(label: str, sel: list) -> None:
    """The summary lines of one category, split by what the log can show (module doc)."""
    plain = [s for s in sel if s.detectable and not s.alike]
    alike = [s for s in sel if s.detectable and s.alike]
    hidden = [s for s in sel if not s.detectable]
    n_ok = sum(s.found for s in plain)
    print(f"{label}, signature in the log, nothing alike: right and confident {n_ok} of {len(plain)}")
    n_conf = sum(s.found for s in alike)
    print(
        f"{label}, alike another by physics: right (confident, or ambiguous naming both) "
        f"{sum(s.right for s in alike)} of {len(alike)}, confident on the truth {n_conf}"
    )
    print(f"{label}, no signature in the log: nothing claimed in {sum(s.right for s in hidden)} of {len(hidden)}")
    n_all = sum(s.found for s in sel)
    print(f"{label}, all: right {sum(s.right for s in sel)} of {len(sel)}, confident on the truth {n_all}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--short", action="store_true", help="the CI lengths (about 60 %)")
    ap.add_argument("--cases", help="comma-separated case names (default: all)")
    ap.add_argument("--json", help="write the scores as JSON")
    ap.add_argument(
        "--seed-base", type=int, default=100, help="the first case's seed (default 100); another draws new truths"
    )
    args = ap.parse_args(argv)
    want = set(args.cases.split(",")) if args.cases else None
    warnings.simplefilter("ignore")
    rows = []
    print("| case | signature | verdict | named | right | fitted [95 %] vs true | NRMSE before/after/true ", end="")
    print("| wall s | sims | best |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    t0 = time.perf_counter()
    for c in cases(short=args.short, seed_base=args.seed_base):
        if want and c.name not in want:
            continue
        s = score(make_case(c), rounds=3 if c.category == "two" else 1)
        rows.append(s)
        print(f"{s.row()} {s.n_sims} | {'/'.join(s.bests)} |", flush=True)
        for k, part in s.interval_parts.items():
            print(
                f"    {k}: statistical sd {part.get('statistical_sd', np.nan):.4g} (offset fixed "
                f"{part.get('statistical_sd_offset_fixed', np.nan):.4g}), model-form bound "
                f"{part.get('model_form_bound', np.nan):.4g}"
                + "".join(f", {k2} {v2:.4g}" for k2, v2 in part.items() if k2.startswith("model_form_bound_")),
                flush=True,
            )
    miss = [s for s in rows if s.category == "missing"]
    par = [s for s in rows if s.category == "parameter"]
    cov = [v for s in rows for v in s.covered.values()]
    w15 = [v for s in par for v in s.within15.values()]
    red = [b / a if a > 0 else np.inf for s in rows for (b, a, _) in [(x[0], x[1], x[2]) for x in s.nrmse.values()]]
    vs_true = [a / t if t > 0 else np.inf for s in rows for (_, a, t) in s.nrmse.values()]
    rs = [r for s in rows for r in s.r_after.values()]
    r_pairs = [(r, s.r_true.get(k, np.nan)) for s in rows for k, r in s.r_after.items()]
    for label, sel in (("missing effects", miss), ("parameter errors", par)):
        _split_summary(label, sel)
    print(f"parameter errors within 15 %: {sum(w15)} of {len(w15)}")
    for cat in ("two", "foreign", "control"):
        sel = [s for s in rows if s.category == cat]
        print(f"{cat}: {sum(s.right for s in sel)} of {len(sel)} right")
    if cov:
        print(f"interval coverage: {sum(cov)} of {len(cov)} ({100 * np.mean(cov):.0f} %)")
        for kind, text in (
            ("total", "reported (statistical + model-form bound)"),
            ("statistical", "statistical part only, offset profiled"),
            ("offset-fixed", "statistical, offset fixed (the intervals before 2026-12)"),
        ):
            cw = [v for s in rows for v in s.coverage(kind).values()]
            hw = [w for _, w in cw]
            print(
                f"  {text}: covers {sum(c for c, _ in cw)} of {len(cw)}; relative half-width median "
                f"{100 * np.median(hw):.1f} %, max {100 * max(hw):.1f} %"
            )
    if red:
        print(
            f"NRMSE reduction (before/after) per affected signal: min {min(red):.1f}x, median {np.median(red):.1f}x;"
            f" after / true model: max {max(vs_true):.2f}, median {np.median(vs_true):.2f}"
        )
        # issue 8's "falls >= 3x and ends within 1.5x of the true model", strictly and where it can hold at all
        trip = [x for s in rows for x in s.nrmse.values()]
        both = [b >= 3.0 * a and a <= 1.5 * t for b, a, t in trip]
        able = [(b, a, t) for b, a, t in trip if b >= 3.0 * t]  # the true model itself gains >= 3x
        print(
            f"  falls >= 3x and ends within 1.5x of the true model: {sum(both)} of {len(trip)} affected signals; "
            f"of the {len(able)} where the true model itself gains >= 3x: "
            f"{sum(b >= 3.0 * a and a <= 1.5 * t for b, a, t in able)}; "
            f"ends within 1.5x of the true model: {sum(a <= 1.5 * t for _, a, t in trip)} of {len(trip)}"
        )
    if rs:
        print(
            f"r after (excited vx, ax, ay, yaw_rate): min {min(rs):.4f}; >= 0.99 in {sum(r >= 0.99 for r in rs)}"
            f" of {len(rs)}; where the true model reaches 0.99: {sum(r >= 0.99 for r, t in r_pairs if t >= 0.99)} of "
            f"{sum(t >= 0.99 for _, t in r_pairs)}"
        )
        for s in rows:
            for k, r in s.r_after.items():
                if r < 0.99:
                    print(f"    r {s.name} {k}: {r:.4f} (true model {s.r_true.get(k, np.nan):.4f})")
    print(f"simulations: {sum(s.n_sims for s in rows)} in all")
    print(
        f"wall time per diagnosed case: median {np.median([s.wall_s for s in rows]):.0f} s; "
        f"total {time.perf_counter() - t0:.0f} s",
        file=sys.stderr,
    )
    if args.json:
        with open(args.json, "w") as f:
            json.dump([s.__dict__ for s in rows], f, indent=1, default=float)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
