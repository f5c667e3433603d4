"""The validation report's tables (Markdown)."""

from __future__ import annotations

from mjcable.validation import cases as C
from mjcable.validation.report.common import _find_order, _is_main, _method, _pct, _rows

_SWEPT = (
    "1-cantilever-small-load",
    "2-cantilever-large-load",
    "2-cantilever-large-load-shape",
    "3-buckling",
    "4-frequency-1",
    "4-frequency-2",
)


def summary_table(records: list[dict], resolutions: list[int]) -> str:
    """Markdown: case x model x end treatment, one column per N, the fitted order and the
    done-when bound and verdict at N = 20."""
    head = (
        "| Case | Model | Ends | "
        + " | ".join(f"N={n}" for n in resolutions)
        + " | Order | Bound at N=20 | Pass |\n"
        + "|---|---|---|"
        + "---:|" * len(resolutions)
        + "---:|---:|:---:|\n"
    )
    lines = []
    for case in _SWEPT:
        for model in ("mass-spring", "mujoco", "mujoco-flex"):
            for end in ("paper", "corrected"):
                rs = [
                    r
                    for r in _rows(records, case, model=model, end_treatment=end)
                    if r["bending_law"] == "continuum" and _is_main(r)
                ]
                if not rs:
                    continue
                by_n = {r["n"]: r for r in rs}
                cells = [_pct(by_n[n]["error"]) if n in by_n else "" for n in resolutions]
                o = _find_order(records, case, model, end)
                checked = by_n.get(C.CHECK_N)
                bound = _pct(checked["tolerance"]) if checked and checked["tolerance"] else ""
                verdicts = [r["passed"] for r in rs if r["passed"] is not None]
                if o is not None and o["passed"] is not None:
                    verdicts.append(o["passed"])
                    bound += f"{'; ' if bound else ''}order >= {C.MIN_ORDER}"
                verdict = "" if not verdicts else ("yes" if all(verdicts) else "**NO**")
                order = f"{o['error']:.2f}" if o is not None else ""
                unit = " (of L)" if rs[0]["unit"] == "of L" else ""
                lines.append(
                    f"| {case}{unit} | {model} | {end} | "
                    + " | ".join(cells)
                    + f" | {order} | {bound} | {verdict} |"
                )
    return head + "\n".join(lines) + "\n"


def extras_table(records: list[dict]) -> str:
    rows = [
        r
        for r in records
        if r["case"].startswith("4-frequency") and r["model"] == "mujoco" and not _is_main(r)
    ]
    if not rows:
        return ""
    lines = [
        "| Case | Ends | Method | N | Error | Bound | Pass |",
        "|---|---|---|---:|---:|---:|:---:|",
    ]
    for r in sorted(rows, key=lambda r: (r["case"], _method(r), r["end_treatment"], r["n"])):
        verdict = "" if r["passed"] is None else ("yes" if r["passed"] else "**NO**")
        lines.append(
            f"| {r['case']} | {r['end_treatment']} | {_method(r)} | {r['n']} | "
            f"{_pct(r['value'])} | {_pct(r['tolerance'])} | {verdict} |"
        )
    return "\n".join(lines) + "\n"


def stretch_table(st: list[dict]) -> list[str]:
    """Case 5: the largest strain per task and plant."""
    out = []
    out.append("| Task | mass-spring | MuJoCo |\n|---|---:|---:|")
    for t in sorted({r["task"] for r in st}):
        cells = []
        for m in ("mass-spring", "mujoco"):
            rr = [r for r in st if r["task"] == t and r["model"] == m]
            cells.append(
                "" if not rr else (_pct(rr[0]["error"]) + ("" if rr[0]["passed"] else " **NO**"))
            )
        out.append(f"| {t} | {cells[0]} | {cells[1]} |")
    return out


def law_table(law: list[dict]) -> list[str]:
    """Case 7: the signed errors per model and law."""
    out = []
    keys = sorted({r["of_case"] for r in law})
    out.append("| Model | Law | " + " | ".join(keys) + " |")
    out.append("|---|---|" + "---:|" * len(keys))
    for m in ("mass-spring", "mujoco"):
        for lw in ("continuum", "paper"):
            cells = []
            for key in keys:
                rr = [
                    r
                    for r in law
                    if r["model"] == m and r["bending_law"] == lw and r["of_case"] == key
                ]
                cells.append(_pct(rr[0]["value"]) if rr else "")
            out.append(f"| {m} | {lw} | " + " | ".join(cells) + " |")
    return out


def cross_table(cross: list[dict]) -> list[str]:
    """Case 8: the models' difference and each one's distance from the rod, per task."""
    out = []
    out.append(
        "| Task | diff, paper ends | diff, corrected ends | from rod: mass-spring, paper | "
        "MuJoCo, paper | mass-spring, corrected | MuJoCo, corrected |\n"
        "|---|---:|---:|---:|---:|---:|---:|"
    )

    def mm(x):
        return "" if x is None else f"{1e3 * x:.2f} mm"

    for t in sorted({r["task"] for r in cross}):
        cells = []
        by_end = {}
        for end in ("paper", "corrected"):
            rr = [r for r in cross if r["task"] == t and r["end_treatment"] == end]
            by_end[end] = rr[0] if rr else None
            cells.append(mm(rr[0]["error"]) if rr else "")
        for end in ("paper", "corrected"):
            r = by_end[end]
            for m in ("mass-spring", "mujoco"):
                cells.append("" if r is None else mm(r["from_rod_m"][m]))
        out.append(f"| {t} | " + " | ".join(cells) + " |")
    return out
