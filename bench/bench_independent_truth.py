"""The independent-truth test set (truthsim, written without reading awd_sim): per case the hierarchy table
(each part replayed on its measured boundary) and, with --diagnose, the diagnosis scored strictly.

    python bench/bench_independent_truth.py [--short] [--diagnose] [--cases NAME,NAME] [--out DIR]

Strict score (issue 17): missing/parameter/two_effect -> confident, naming an expected parameter, fitted within
15 % of the truth; alike -> ambiguous naming the alike set, or confident and right; control -> consistent;
foreign -> unexplained (never confident). Every case is printed, found or not.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from awd_sim.params import load_vehicle  # noqa: E402
from awd_sim.workbench.conditions import apply_conditions, conditions_for_log  # noqa: E402
from awd_sim.workbench.hierarchy import compare_subsystems  # noqa: E402
from awd_sim.workbench.measurement import load_measurement  # noqa: E402

SHORT = {"consistent": "ok", "failing": "FAIL", "not excited": "n/e", "not testable": "-", "diverged": "DIV"}


def _parts(meas, veh) -> str:
    rows = compare_subsystems(meas, veh)
    cells = []
    for r in rows:
        w = r.worst()
        cells.append(f"{SHORT.get(r.status, r.status)}{f' {w[1]:.1f}' if w and r.status != 'not excited' else ''}")
    return " | ".join(cells)


def _found(d) -> tuple[str, dict[str, float]]:
    """(name, {parameter path: value}) of the whole-vehicle diagnosis' confident finding."""
    b = d.best
    got = {p.path: b.values[p.short] for p in b.hypothesis.params}
    if d.pair.get("applied"):
        got.update(d.pair["values"])
    return b.name, got


def _score_hierarchy(case: dict, hd) -> tuple[bool, str]:
    """The strict score of a hierarchical diagnosis: every confident finding, of a part or the vehicle, counts."""
    cat, exp = case["category"], {e["parameter"]: e["value"] for e in case.get("expected", [])}
    got: dict[str, float] = {}
    named = []
    for pv in hd.part_verdicts:
        if pv.verdict == "confident":
            got.update(pv.best.values)
            named.append(f"{pv.subsystem.name}:{pv.best.hypothesis.name}")
        elif pv.verdict != "confident":
            named.append(f"{pv.subsystem.name}:{pv.verdict}")
    amb = []
    if hd.system is not None:
        if hd.system.verdict == "confident":
            n, g = _found(hd.system)
            got.update(g)
            named.append(f"vehicle:{n}")
        elif hd.system.verdict == "ambiguous":
            amb = list(hd.system.ambiguous)
            named.append("vehicle:{" + ",".join(amb) + "}")
        else:
            named.append(f"vehicle:{hd.system.verdict}")
    text = (
        f"{hd.verdict} "
        + " ".join(named)
        + " "
        + ", ".join(f"{p.split('.')[-1]}={got[p]:.4g} (truth {exp[p]:.4g})" for p in got if p in exp)
    )
    if cat == "control":
        return hd.verdict == "consistent", text
    if cat == "foreign":
        return hd.verdict != "confident", text
    if cat == "alike" and hd.verdict == "ambiguous":
        return set(case.get("alike", [])) <= set(amb), text
    hits = [p for p in exp if p in got and abs(got[p] - exp[p]) <= 0.15 * abs(exp[p])]
    ok = hd.verdict == "confident" and bool(hits) and (cat != "two_effect" or len(hits) == len(exp))
    return ok, text


def _score(case: dict, d) -> tuple[bool, str]:
    cat, exp = case["category"], {e["parameter"]: e["value"] for e in case.get("expected", [])}
    if cat == "control":
        return d.verdict == "consistent", d.verdict
    if cat == "foreign":
        return d.verdict != "confident", d.verdict
    if d.verdict == "ambiguous":
        alike = set(case.get("alike", []))
        return cat == "alike" and bool(alike) and alike <= set(d.ambiguous), "{" + ",".join(d.ambiguous) + "}"
    if d.verdict != "confident" or d.best is None:
        return False, d.verdict
    b = d.best
    got = {p.path: b.values[p.short] for p in b.hypothesis.params}
    if d.pair.get("applied"):
        got.update(d.pair["values"])
    hits = [p for p in exp if p in got and abs(got[p] - exp[p]) <= 0.15 * abs(exp[p])]
    text = f"{b.name} " + ", ".join(f"{p.split('.')[-1]}={got[p]:.4g} (truth {exp.get(p, float('nan')):.4g})"
                                    for p in got if p in exp or len(got) == 1)  # fmt: skip
    return bool(hits) and (cat != "two_effect" or len(hits) == len(exp)), text


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--short", action="store_true")
    ap.add_argument("--diagnose", action="store_true", help="the whole-vehicle diagnosis, scored")
    ap.add_argument("--hierarchy", action="store_true", help="the hierarchical diagnosis (parts first), scored")
    ap.add_argument("--cases", default="")
    ap.add_argument("--out", default="out/independent_truth")
    a = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    from truthsim.make_cases import main as make

    out = Path(a.out)
    make([str(out), *(["--short"] if a.short else [])])
    manifest = yaml.safe_load((out / "cases.yaml").read_text())["cases"]
    want = set(filter(None, a.cases.split(",")))
    print("parts: hydraulics | clutch_pack | powertrain | lateral | vehicle (status, worst output in floors)")
    right = n = hright = hn = 0
    for case in manifest:
        if want and case["name"] not in want:
            continue
        meas = load_measurement(out / case["log"])
        veh = apply_conditions(load_vehicle(out / case["vehicle"]), conditions_for_log(out / case["log"]))
        line = f"{case['name']:28s} {case['category']:10s} {_parts(meas, veh)}"
        if a.diagnose:
            from awd_sim.workbench.diagnose import diagnose

            t0 = time.perf_counter()
            d = diagnose(meas, veh, processes=2)
            ok, text = _score(case, d)
            right, n = right + ok, n + 1
            line += f"  || {'RIGHT' if ok else 'wrong'}: {text} ({time.perf_counter() - t0:.0f} s)"
        if a.hierarchy:
            from awd_sim.workbench.diagnose_hierarchy import diagnose_hierarchy

            t0 = time.perf_counter()
            hd = diagnose_hierarchy(meas, veh, processes=2)
            ok, text = _score_hierarchy(case, hd)
            hright, hn = hright + ok, hn + 1
            line += f"  || by part {'RIGHT' if ok else 'wrong'}: {text} ({time.perf_counter() - t0:.0f} s)"
        print(line, flush=True)
    if a.diagnose:
        print(f"whole-vehicle diagnosis strictly right: {right} of {n}")
    if a.hierarchy:
        print(f"hierarchical diagnosis strictly right: {hright} of {hn}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
