"""The independent-truth test set (truthsim, written without reading awd_sim): per case the hierarchy table
(each part replayed on its measured boundary) and, with --diagnose, the diagnosis scored strictly.

    python bench/bench_independent_truth.py [--short] [--diagnose] [--campaign] [--cases NAME,NAME] [--out DIR]

Strict score (issue 17): missing/parameter/two_effect -> confident, naming an expected parameter, fitted within
15 % of the truth; alike (or a case whose log leaves its effect alike by physics: ``alike`` set) -> ambiguous
naming the alike set, or confident and right; control -> consistent;
foreign -> unexplained (never confident); a foreign effect with a parameter error (CommonRoad's tyre with its
sign(camber) force, ``cr_foreign_camber_*``) -> nothing confident, or the expected parameter found within 15 %.
Every case is printed, found or not.

--campaign: every alike case diagnosed as a campaign with the manoeuvre that separates the pair, taken from the
test set by its data: a case of the same truth car (the truth's edits but the road's grade) whose sidecar states
the grade; scored strictly (confident, the expected parameter within 15 %; a per-log value read on its own log).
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
from awd_sim.workbench.replay.conditions import apply_conditions, conditions_for_log  # noqa: E402
from awd_sim.workbench.replay.hierarchy import compare_subsystems  # noqa: E402
from awd_sim.workbench.replay.subsystems import SUBSYSTEMS  # noqa: E402
from awd_sim.workbench.residual.measurement import load_measurement  # noqa: E402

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


def _claimed(d) -> dict[str, float]:
    """The values the confident finding claims: those of _found but a secondary parameter whose 95 % interval spans
    at least 90 % of its range (the diagnosis states nothing about it: a missing lag's dead time at [0, 0.2] s)."""
    b, got = d.best, _found(d)[1]
    for p in b.hypothesis.params[1:]:
        lo, hi = b.interval.get(p.short, (p.low, p.high))
        if p.path in got and hi - lo >= 0.9 * (p.high - p.low) and not d.pair.get("applied"):
            del got[p.path]
    return got


def _families(names) -> set[str]:
    """The effects (or parameter groups) of hypothesis names ('rolling_resistance.coefficient': its effect)."""
    return {n.split(".")[0] for n in names}


def _family(p: str) -> str:
    """An effect's parameters are one family (a switched-on effect's fixed ones are not a wrong claim)."""
    return ".".join(p.split(".")[:2]) if p.startswith("effects.") else p


def _false_claim(case: dict, got: dict[str, float]) -> bool:
    """Whether confident findings ``got`` ({parameter path: value}) claim something false: anything on a control
    or a foreign log without a parameter error; else a parameter the truth did not change, or an expected one more
    than 15 % off (a right but incomplete claim, one of two effects, is not false)."""
    if not got:
        return False
    cat, exp = case["category"], {e["parameter"]: e["value"] for e in case.get("expected", [])}
    if cat == "control" or (cat == "foreign" and not exp):
        return True
    fam = {_family(p) for p in exp}
    off = [p for p in got if p in exp and abs(got[p] - exp[p]) > 0.15 * abs(exp[p])]
    return bool(off) or any(_family(p) not in fam for p in got)


def _hierarchy_claims(hd) -> dict[str, float]:
    """Every confident finding of a hierarchical diagnosis, of a part or the vehicle: {parameter path: value}."""
    got: dict[str, float] = {}
    for pv in hd.part_verdicts:
        if pv.verdict == "confident":
            got.update(pv.best.values)
    if hd.system is not None and hd.system.verdict == "confident":
        got.update(_claimed(hd.system))
    return got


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
    if cat == "foreign" and (hd.verdict != "confident" or not exp):  # with a parameter error: found, or nothing
        return hd.verdict != "confident", text
    if case.get("alike") and hd.verdict == "ambiguous":
        return set(case.get("alike", [])) <= _families(amb), text
    hits = [p for p in exp if p in got and abs(got[p] - exp[p]) <= 0.15 * abs(exp[p])]
    # a confident finding about something the truth did not change (another parameter of an expected effect, such
    # as a switched-on effect's fixed ones, is not one)
    fam = {_family(p) for p in exp}
    extra = [p for p in got if _family(p) not in fam]
    ok = hd.verdict == "confident" and bool(hits) and not extra and (cat != "two_effect" or len(hits) == len(exp))
    return ok, text


def _score(case: dict, d) -> tuple[bool, str]:
    cat, exp = case["category"], {e["parameter"]: e["value"] for e in case.get("expected", [])}
    if cat == "control":
        return d.verdict == "consistent", d.verdict
    if cat == "foreign" and (d.verdict != "confident" or not exp):  # with a parameter error: found, or nothing
        return d.verdict != "confident", d.verdict
    if d.verdict == "ambiguous":
        alike = set(case.get("alike", []))
        return bool(alike) and alike <= _families(d.ambiguous), "{" + ",".join(d.ambiguous) + "}"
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


def _car(case: dict) -> dict:
    """The truth car of a case: its datasheet edits without the road's grade (a property of the test)."""
    return {k: v for k, v in case["truth"]["datasheet_edits"].items() if k != "effects.road_grade"}


def _campaign(case: dict, manifest: list[dict], out: Path) -> tuple[bool, str]:
    """``case`` diagnosed with the same car's known-grade log as a campaign, scored strictly."""
    from awd_sim.workbench.campaign import diagnose_campaign

    partner = next((c for c in manifest if c is not case and _car(c) == _car(case)
                    and "grade_angle" in c.get("conditions", {})), None)  # fmt: skip
    if partner is None:
        return False, "no known-grade log of the same car in the set"
    veh = load_vehicle(out / case["vehicle"])
    logs = []
    for c in (case, partner):
        cond = conditions_for_log(out / c["log"])
        logs.append((c["name"], load_measurement(out / c["log"]), cond))
    t0 = time.perf_counter()
    cp = diagnose_campaign(logs, veh, processes=2, parts=False)
    b, exp = cp.best, {e["parameter"]: e["value"] for e in case.get("expected", [])}
    got = {}
    if b is not None:
        p = b.hypothesis.params[0]
        v = b.values.get(p.short, b.per_log.get(case["name"], {}).get(p.short))
        got = {p.path: v} if v is not None else {}
    hits = [k for k in exp if k in got and abs(got[k] - exp[k]) <= 0.15 * abs(exp[k])]
    text = (
        f"+ {partner['name']}: {cp.verdict} {b.name if b else '-'} "
        + ", ".join(f"{k.split('.')[-1]}={got[k]:.4g} (truth {exp[k]:.4g})" for k in got if k in exp)
        + f" ({time.perf_counter() - t0:.0f} s)"
    )
    return cp.verdict == "confident" and bool(hits), text


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--short", action="store_true")
    ap.add_argument("--diagnose", action="store_true", help="the whole-vehicle diagnosis, scored")
    ap.add_argument("--hierarchy", action="store_true", help="the hierarchical diagnosis (parts first), scored")
    ap.add_argument("--campaign", action="store_true", help="alike cases as a campaign with the separating log")
    ap.add_argument("--cases", default="")
    ap.add_argument("--out", default="out/independent_truth")
    a = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    from truthsim.make_cases import main as make

    out = Path(a.out)
    make([str(out), *(["--short"] if a.short else [])])
    manifest = yaml.safe_load((out / "cases.yaml").read_text())["cases"]
    want = set(filter(None, a.cases.split(",")))
    print(f"parts: {' | '.join(s.name for s in SUBSYSTEMS)} (status, worst output in floors)")
    right = n = hright = hn = cright = cn = wrong = hwrong = n_sims = 0
    for case in manifest:
        if want and case["name"] not in want:
            continue
        meas = load_measurement(out / case["log"])
        veh = apply_conditions(load_vehicle(out / case["vehicle"]), conditions_for_log(out / case["log"]))
        line = f"{case['name']:28s} {case['category']:10s} {_parts(meas, veh)}"
        if a.diagnose:
            from awd_sim.workbench.diagnosis import diagnose

            t0 = time.perf_counter()
            d = diagnose(meas, veh, processes=2)
            ok, text = _score(case, d)
            right, n = right + ok, n + 1
            false = d.verdict == "confident" and _false_claim(case, _claimed(d))
            wrong += false
            text += " [FALSE CLAIM]" if false else ""
            best = d.best.name if d.best is not None else "-"
            line += f"  || {'RIGHT' if ok else 'wrong'}: {text} (best {best}; {time.perf_counter() - t0:.0f} s, "
            line += f"{d.n_simulations} sims)"
            n_sims += d.n_simulations
        if a.hierarchy:
            from awd_sim.workbench.diagnose_hierarchy import diagnose_hierarchy

            t0 = time.perf_counter()
            hd = diagnose_hierarchy(meas, veh, processes=2)
            ok, text = _score_hierarchy(case, hd)
            hright, hn = hright + ok, hn + 1
            false = _false_claim(case, _hierarchy_claims(hd))
            hwrong += false
            text += " [FALSE CLAIM]" if false else ""
            line += f"  || by part {'RIGHT' if ok else 'wrong'}: {text} ({time.perf_counter() - t0:.0f} s)"
        if a.campaign and case["category"] == "alike":
            ok, text = _campaign(case, manifest, out)
            cright, cn = cright + ok, cn + 1
            line += f"  || campaign {'RIGHT' if ok else 'wrong'}: {text}"
        print(line, flush=True)
    if a.campaign:
        print(f"alike cases as a campaign strictly right: {cright} of {cn}")
    if a.diagnose:
        print(f"whole-vehicle diagnosis strictly right: {right} of {n}; false confident claims: {wrong}; {n_sims} sims")
    if a.hierarchy:
        print(f"hierarchical diagnosis strictly right: {hright} of {hn}; false confident claims: {hwrong}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
