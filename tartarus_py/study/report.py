"""What a study writes (docs/study.md, "Report"): claims.csv (one row per claim and condition,
sensitivity rows included), conditions.csv (each condition's means), sharing.csv, report.md
and its figures. Everything is computed from the runs on disk, so a resumed study writes the
same files as an uninterrupted one.
"""

from __future__ import annotations

import csv
from collections import Counter
from pathlib import Path
from statistics import fmean
from typing import Any

from tartarus_py.results.store import atomic
from tartarus_py.study.claims import COLUMNS, ClaimRow
from tartarus_py.study.figures import write_figures
from tartarus_py.study.paper import side_by_side
from tartarus_py.study.run import StudyResult

__all__ = ["write_power", "write_report"]

SUMMARY = {
    "learn": ("test_reward", "auc", "success", "antibodies", "energy_j"),
    "emulate": ("gamma", "eta", "eta_lineage", "t90", "solved_by_sharing", "converged"),
}


def _g(v: Any) -> str:
    if v is None:
        return "—"
    if isinstance(v, float):
        if v == 0:
            return "0"
        if abs(v) < 0.001 or abs(v) >= 10000:
            return f"{v:.2e}"
        if abs(v) >= 100:
            return f"{v:.0f}"
        # Three significant digits, trailing zeros kept: 1.997 is "2.00", never "2".
        return f"{v:#.3g}".rstrip(".")
    return str(v)


def _csv_value(v: Any) -> Any:
    return "" if v is None else (float(f"{v:.6g}") if isinstance(v, float) else v)


def _write_csv(path: Path, header: list[str], rows: list[list[Any]]) -> None:
    with atomic(path) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows([[_csv_value(v) for v in r] for r in rows])


def _table(header: list[str], rows: list[list[Any]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(_g(v) for v in r) + " |" for r in rows]
    return out


def _interval(lo: Any, hi: Any) -> str:
    if lo is None and hi is None:
        return "—"
    return f"[{_g(lo) if lo is not None else '−∞'}, {_g(hi) if hi is not None else '∞'}]"


def _claim_cells(r: ClaimRow) -> list[Any]:
    runs = f"{r.runs}" + (f" ({r.dropped} dropped)" if r.dropped else "")
    return [
        r.claim,
        r.condition,
        r.verdict,
        r.role,
        r.mean_a,
        r.mean_b,
        r.effect,
        _interval(r.ci_low, r.ci_high),
        r.hl,
        _interval(r.hl_low, r.hl_high) if r.hl is not None else "—",
        r.p,
        r.p_holm,
        runs,
        r.seeds_agree or "—",
        r.power,
    ]


def _conditions(res: StudyResult) -> list[dict[str, Any]]:
    """Each condition's runs, wall time and the means of its experiment's summary metrics."""
    from tartarus_py.analysis.measures import measure

    out = []
    for name, cond in sorted(res.conditions.items()):
        seen = [(u, r) for u in res.units[name] for r in u.rows() if r["run"] < cond.runs]
        means: dict[str, float | None] = {}
        for metric in SUMMARY[cond.experiment]:
            m = measure(metric, cond.experiment)
            vals = [m.of(r, u.events().get(r["run"], {}) if u.learn else {}) for u, r in seen]
            known = [float(v) for v in vals if v is not None]
            means[metric] = fmean(known) if known else None
        out.append(
            {
                "condition": name,
                "experiment": cond.experiment,
                "params": dict(cond.params),
                "runs": len(seen),
                "wall_s": round(sum(r.get("wall_s", 0.0) for _, r in seen), 1),
                "means": means,
            }
        )
    return out


def _slim(row: dict[str, Any]) -> dict[str, Any]:
    """A row for runs.jsonl.gz: all but each robot's repertoire, fitness curve and test path
    (their events.jsonl in runs/ holds those)."""
    keep = ("robot", "antibodies", "steps", "received", "adopted", "purged", "resets", "sources")
    if "robots_detail" in row:
        row = {**row, "robots_detail": [{k: d.get(k) for k in keep} for d in row["robots_detail"]]}
    return row


def _write_runs(res: StudyResult, path: Path) -> None:
    """Every run the claims read, a line each, labelled with its condition and base seed."""
    import gzip
    import json

    with atomic(path) as tmp, gzip.open(tmp, "wt") as fh:
        for name, cond in sorted(res.conditions.items()):
            for u in res.units[name]:
                for r in u.rows():
                    if r["run"] < cond.runs:
                        line = {"condition": name, "base_seed": u.seed, **_slim(r)}
                        fh.write(json.dumps(line, sort_keys=True) + "\n")


def _sharing_groups(table: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Base learning conditions by (scenario, robots, sharing): the value-of-sharing figure."""
    groups = []
    for c in table:
        p = c["params"]
        if c["experiment"] != "learn" or "robots" not in p or "[" in c["condition"]:
            continue
        groups.append(
            {
                "condition": c["condition"],
                "scenario": p.get("scenario", "s1"),
                "robots": p["robots"],
                "sharing": p.get("sharing", "none"),
                **{k: c["means"][k] for k in ("auc", "success", "test_reward", "energy_j")},
            }
        )
    return groups


SHARING_COLUMNS = ("condition", "scenario", "robots", "sharing", "auc", "success")
SHARING_COLUMNS += ("test_reward", "energy_j")


def _subtasks(res: StudyResult) -> list[str]:
    """Claim 4 on the paper's terms: every test measure of the conditions claim 4 compares,
    per light condition (exploratory beyond the claims that test them)."""
    from tartarus_py.analysis.measures import TEST_MEASURES, measure

    names = [n for c in res.protocol.claims if c.paper == "4" for n in (c.a, c.b) if n]
    names = list(dict.fromkeys(names))
    if not names:
        return []
    out = ["", "## Claim 4 on the paper's terms: the testing phase of each learner", ""]
    out.append(
        "Means over runs, light on (S3: and off). reward is per step; near_light, wall_time and "
        "holding are shares of the test; term_* are the reward's terms per step."
    )
    header = ["condition", "light", *TEST_MEASURES]
    rows = []
    for name in names:
        units = res.units[name]
        runs = res.conditions[name].runs
        for light in ("on", "off"):
            cells: list[Any] = [name, light]
            for m in TEST_MEASURES:
                measure_ = measure(f"test_{m}_{light}", "learn")
                vals = [measure_.of(r, {}) for u in units for r in u.rows() if r["run"] < runs]
                known = [v for v in vals if v is not None]
                cells.append(fmean(known) if known else None)
            if any(v is not None for v in cells[2:]):
                rows.append(cells)
    return [*out, "", *_table(header, rows)]


def _which_seeds(res: StudyResult) -> str:
    pr = res.protocol
    for name, seeds in (("confirmation", pr.confirmation), ("development", pr.development)):
        if tuple(res.seeds) == tuple(seeds):
            return name
    return "given (--seeds)"


def write_report(res: StudyResult, out: Path, wall_s: float | None = None) -> str:
    """Write the study's files into `out` (its CSVs, its figures, report.md); return the lines
    to print (the verdicts)."""
    table, groups = write_tables(res, out)
    figures = write_figures(res, groups, out)
    with atomic(out / "report.md") as tmp:
        tmp.write_text("\n".join(report_lines(res, table, figures, wall_s)) + "\n")
    head = [f"Every result is exploratory: {res.exploratory}."] if res.exploratory else []
    return "\n".join(head + [_console_line(r) for r in res.rows if r.seed == "pooled"])


def write_tables(res: StudyResult, out: Path) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """claims.csv, conditions.csv, runs.jsonl.gz and (with sharing conditions) sharing.csv;
    returns the conditions' table and the sharing groups the report and figures read."""
    all_rows = res.rows + [r for _, _, _, r in res.sensitivity]
    _write_csv(
        out / "claims.csv",
        list(COLUMNS),
        [[getattr(r, c) for c in COLUMNS] for r in all_rows],
    )
    table = _conditions(res)
    _write_csv(
        out / "conditions.csv",
        ["condition", "experiment", "runs", "wall_s", "metric", "mean"],
        [
            [c["condition"], c["experiment"], c["runs"], c["wall_s"], m, v]
            for c in table
            for m, v in c["means"].items()
        ],
    )
    _write_runs(res, out / "runs.jsonl.gz")
    groups = _sharing_groups(table)
    if groups:  # a protocol without sharing conditions gets no empty file
        _write_csv(
            out / "sharing.csv",
            list(SHARING_COLUMNS),
            [[g[k] for k in SHARING_COLUMNS] for g in groups],
        )
    return table, groups


def report_lines(
    res: StudyResult,
    table: list[dict[str, Any]],
    figures: list[Any],
    wall_s: float | None = None,
) -> list[str]:
    """report.md, line by line."""
    pr = res.protocol

    verdicts = Counter(
        r.verdict for r in res.rows if "control" not in r.role and r.seed == "pooled"
    )
    lines = [
        f"# Study: {pr.name}",
        "",
        pr.description,
        "",
        f"- Seeds: {_which_seeds(res)} base seeds "
        f"{', '.join(map(str, res.seeds))} (development seeds: "
        f"{', '.join(map(str, pr.development))}; confirmation seeds: "
        f"{', '.join(map(str, pr.confirmation))}).",
        f"- α = {pr.alpha}, one-sided tests as the protocol states; 95 % bootstrap CIs over "
        f"{pr.bootstrap} resamples; each condition's runs per seed as the protocol states "
        "(conditions.csv counts them).",
        "- Runs are paired by seed: run r of every condition uses the same derived seed where "
        "the swarm size is the same, and paired tests pair them.",
        f"- Verdicts: {', '.join(f'{k} {v}' for k, v in sorted(verdicts.items()))}.",
    ]
    every = {id(u): u for us in res.units.values() for u in us}.values()  # folders are shared
    broken = sum(u.incomplete() for u in every)
    if broken:
        lines.append(
            f"- **{broken} runs did not complete as planned** (docs/results.md, `complete`) "
            "and no claim uses them; the same command makes them again."
        )
    # the fewest pairs a claim of the protocol's own conditions tests (pooled over seeds)
    fewest = min(c.runs for c in pr.conditions.values()) * len(res.seeds)
    floor = 0.5**fewest
    if floor >= pr.alpha:
        lines.append(
            f"- **A quick look**: with {fewest} runs per condition no paired test can reach "
            f"p < {pr.alpha} (the smallest one-sided Wilcoxon p with n pairs is 2⁻ⁿ = "
            f"{floor:.3g}), so its verdicts say little; read the effects and their CIs."
        )
    if res.exploratory:
        lines.append(f"- **Every result here is exploratory**: {res.exploratory}.")
    total = sum(c["wall_s"] for c in table)
    made = f"this command: {wall_s:.0f} s, {res.ran} runs made; " if wall_s is not None else ""
    lines.append(f"- Time: {made}the study's runs took {total:.0f} s of their own, summed.")
    header = ["claim", "condition", "verdict", "role", "a", "b", "effect", "95 % CI", "HL"]
    header += [f"HL {100 * (1 - 2 * pr.alpha):.0f} % interval", "p", "p Holm", "runs"]
    header += ["seeds agree", "power"]
    pooled = [r for r in res.rows if r.seed == "pooled"]
    for status in ("confirmatory", "exploratory"):
        rows = [r for r in pooled if r.status == status]
        if not rows:
            continue
        lines += ["", f"## {status.capitalize()} claims", ""]
        if status == "exploratory":
            lines.append(
                "Exploratory: not fixed by the paper's claims, or run where the protocol did "
                "not fix (development or other seeds, a subset of its claims); a reader should "
                "treat them as hypotheses for the next study."
            )
            lines.append("")
        lines.append(
            "a, b: the mean of the metric in the first and second condition (an existence "
            "claim: the share of runs in which it holds; against a control, the control's); "
            "effect: a - b (a trend: Kendall's τ; against a constant: a - constant), with its "
            "95 % bootstrap CI; HL: the Hodges–Lehmann shift of the rank test, and the shifts "
            "its one-sided tests at α do not reject (so the interval excludes 0 on the claimed "
            "side exactly when the test holds); p Holm: adjusted across the confirmatory "
            "family, which decides a confirmatory verdict; seeds agree: base seeds whose own "
            "runs point the claimed way; power: the development runs' estimate at this run "
            "count (docs/study.md, 'Power')."
        )
        lines.append("")
        lines += _table(header, [_claim_cells(r) for r in rows])
        lines += ["", "Hypotheses:", ""]
        for r in rows:
            if r.role != "control":
                lines.append(f"- **{r.claim}** ({r.metric}, {r.test}): {r.hypothesis}")
    per_seed = [r for r in res.rows if r.seed != "pooled"]
    if per_seed:
        lines += ["", "## Each seed on its own", ""]
        lines.append(
            f"A pooled verdict holds only if at least {pr.seeds_agree} of the "
            f"{len(res.seeds)} seeds' own runs point the claimed way (the protocol's "
            "`verdict.seeds_agree`, fixed before the runs); each seed's own test is shown, "
            "unadjusted."
        )
        lines.append("")
        claims_order = list(dict.fromkeys(r.claim for r in per_seed))
        seeds = list(dict.fromkeys(r.seed for r in per_seed))
        by = {(r.claim, r.seed): r for r in per_seed}

        def cell(r: ClaimRow | None) -> str:
            if r is None:
                return "—"
            shift = r.hl if r.hl is not None else r.effect
            return f"{r.verdict} ({_g(shift)}, p {_g(r.p)})"

        cells = [[c] + [cell(by.get((c, sd))) for sd in seeds] for c in claims_order]
        lines += _table(["claim", *(f"seed {sd}" for sd in seeds)], cells)
    structural = [r for r in pooled if "structural" in r.role]
    if structural:
        lines += ["", "## Structural checks", ""]
        lines.append(
            "True by how the learner is built (a reset repertoire cannot re-select what it "
            "forgot; a task with more sensory states grows more antibodies): reported, never "
            "evidence."
        )
        lines += [""] + [f"- {r.claim}: {r.condition} ({r.verdict})" for r in structural]
    mech = [r for r in pooled if r.role == "mechanism check"]
    if mech:
        lines += ["", "## Mechanism checks", ""]
        lines.append(
            "These existence checks also pass under a negative control (evolution off or a "
            "reset repertoire): they show how the mechanism works, not that learning happened."
        )
        lines += [""] + [f"- {r.claim}: {r.condition}" for r in mech]
    if res.sensitivity:
        base = {r.claim: r.verdict for r in res.rows if r.role != "control" and r.seed == "pooled"}
        lines += ["", "## Sensitivity, one factor at a time (exploratory)", ""]
        lines.append("⚑ marks a verdict that differs from the claim's verdict above.")
        lines.append("")
        srows = []
        for param, cid, value, r in res.sensitivity:
            main = "control" not in r.role
            flip = " ⚑" if main and r.verdict != base.get(cid) else ""
            srows.append([cid, f"{param}={value}", r.verdict + flip, r.role, r.effect, r.p, r.runs])
        lines += _table(["claim", "factor", "verdict", "role", "effect", "p", "runs"], srows)
    lines += _subtasks(res)
    lines += side_by_side(res)
    lines += ["", "## Conditions", ""]
    lines.append(
        "Means over each condition's runs (censored η and t90 count as the cap + 1; "
        "docs/study.md defines each metric); wall s: the runs' own wall time, summed."
    )
    for exp, metrics in SUMMARY.items():
        rows = [c for c in table if c["experiment"] == exp]
        if rows:
            lines.append("")
            lines += _table(
                ["condition", "runs", "wall s", *metrics],
                [[c["condition"], c["runs"], c["wall_s"], *c["means"].values()] for c in rows],
            )
    lines += ["", "## Figures", ""]
    lines += [f"![{p.stem}]({p.name})" for p in figures if p is not None]
    return lines


def _console_line(r: ClaimRow) -> str:
    """A claim as the console shows it: verdict, claim, condition, and its effect with the
    bootstrap CI, p (Holm-adjusted where it is confirmatory) and runs."""
    role = f" ({r.role})" if r.role != "evidence" else ""
    p = f", p {_g(r.p)}" if r.p is not None else ""
    if r.p_holm is not None:
        p += f" (Holm {_g(r.p_holm)})"
    if r.effect is None:
        return f"[{r.verdict}] {r.claim} {r.condition}{role}: no effect measured, {r.runs} runs"
    numbers = f"effect {_g(r.effect)} {_interval(r.ci_low, r.ci_high)}{p}, {r.runs} runs"
    return f"[{r.verdict}] {r.claim} {r.condition}{role}: {numbers}"


POWER_COLUMNS = ("claim", "test", "dev_runs", "dev_effect", "alpha", "runs_per_seed", "power")
POWER_COLUMNS += ("power_at_protocol",)


def write_power(protocol: Any, rows: list[Any], path: Path) -> str:
    """power.csv (`tartarus study --plan-runs`) and the lines to print."""
    _write_csv(path, list(POWER_COLUMNS), [[getattr(r, c) for c in POWER_COLUMNS] for r in rows])
    seeds = len(protocol.confirmation)
    lines = [
        f"runs per confirmation seed ({seeds} seeds) for power {protocol.power_target:g} at "
        f"α/m = {rows[0].alpha:.3g} (m = {len(rows)} confirmatory claims), from the "
        "development runs:"
        if rows
        else "no confirmatory claim to plan"
    ]
    for r in rows:
        need = "beyond the cap" if r.runs_per_seed is None else str(r.runs_per_seed)
        lines.append(
            f"  {r.claim:<28} {need:>14} runs/seed  power {_g(r.power)}  (at the protocol's "
            f"runs: {_g(r.power_at_protocol)}; development shift {_g(r.dev_effect)}, "
            f"{r.dev_runs} runs)"
        )
    return "\n".join(lines)
