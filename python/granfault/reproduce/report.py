"""The reproduction report: ``report.md``, a self-contained ``report.html`` and ``report.json``.

The report follows the review's order. At the top a table lists every claim with its verdict;
then, per study, each claim with the review's statement and where it stands (section, figure,
equation), the verdict and the one-line summary, the numbers with their errors and sample sizes,
the protocol notes and the figures (each with its Parquet table beside it). The last section
lists the tasks with their wall times and the host.

``report.json`` holds the verdicts and numbers only (no wall times, no dates): two runs of one
level give the same file whether or not they were interrupted.
"""

from __future__ import annotations

import base64
import html
import json
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from granfault.reproduce.claims import CLAIMS, claim
from granfault.reproduce.plan import Study, Verdict

__all__ = ["Report", "publish", "write_report"]


@dataclass
class Report:
    """What the report shows: the ``level``, the ``verdicts`` by claim id (every claim), the
    studies run, the task records (``done.json``) and where it was made (``provenance``:
    commit, version, host)."""

    level: str
    verdicts: dict[str, Verdict]
    studies: Sequence[Study]
    records: Mapping[str, Mapping[str, Any]]
    provenance: Mapping[str, str]

    def data(self) -> dict[str, Any]:
        """The content of ``report.json``: level and verdicts in the review's order."""
        return {"level": self.level, "verdicts": [self.verdicts[c.id].as_dict() for c in CLAIMS]}

    # --- markdown -------------------------------------------------------------------------
    def header(self) -> list[str]:
        """Where the report comes from and what the verdict words mean."""
        p = self.provenance
        return [f"Made by `granfault reproduce --level {self.level}` (granfault {p.get('version', '?')}, "
                f"commit {p.get('commit', '?')}) on {p.get('host', '?')}; wall time {p.get('wall', '?')}. Every "
                "verdict and number is computed from the tables of that run by `granfault.reproduce`; the claims "
                "are those of `review-claims.md`.", "",
                "Verdicts: **reproduced** (the data show the claim beyond their scatter), **partly** (part of "
                "it holds, or it holds within the scatter only), **not reproduced** (the data contradict it or "
                "do not show it), **undecided** (too few data to decide: the summary says which), **not "
                "attempted** (no task of this level tests it).", ""]

    def table(self, link=lambda c: f"#{c.lower()}") -> list[str]:
        """The verdict of every claim, one row each; ``link(id)`` is the target of its id."""
        lines = ["| id | where | verdict | summary |", "|---|---|---|---|"]
        for c in CLAIMS:
            v = self.verdicts[c.id]
            lines.append(f"| [{c.id}]({link(c.id)}) | {c.where} | {v.verdict} | {_cell(v.summary)} |")
        return [*lines, ""]

    def study_section(self, study: Study, *, level: int = 2, prefix: str = "") -> list[str]:
        """The claims of ``study``: statement, verdict, numbers, rule and figures (paths prefixed
        by ``prefix``)."""
        lines = [f"{'#' * level} {study.title}", ""]
        for cid in study.claims:
            lines += _claim_md(self.verdicts[cid], level + 1, prefix)
        return lines

    def tasks(self) -> list[str]:
        """The tasks with their wall times."""
        lines = ["| task | wall [s] | threads |", "|---|---|---|"]
        for name, rec in sorted(self.records.items()):
            lines.append(f"| {name} | {rec.get('wall_seconds', float('nan')):.0f} | {rec.get('threads', '?')} |")
        total = sum(float(r.get("wall_seconds", 0)) for r in self.records.values())
        return [*lines, "", f"Sum of the task wall times: {total:.0f} s (2 tasks run at a time on 2 workers).", ""]

    def markdown(self, *, title: str = "Reproduction of the review") -> str:
        lines = [f"# {title}", "", *self.header(), *self.table()]
        for study in self.studies:
            lines += self.study_section(study)
        skipped = [c.id for c in CLAIMS if not any(c.id in s.claims for s in self.studies)]
        if skipped:
            lines += ["## Not run here", "", f"{', '.join(skipped)}: their studies were not selected.", ""]
        lines += ["## Tasks", "", *self.tasks()]
        return "\n".join(lines)

    # --- html -----------------------------------------------------------------------------
    def html(self, root: Path, *, title: str = "Reproduction of the review") -> str:
        """The markdown as HTML with every figure embedded (base64 PNG): one file to mail."""
        body = _md_to_html(self.markdown(title=title), root)
        return ("<!DOCTYPE html><html><head><meta charset='utf-8'><title>" + html.escape(title) + "</title><style>"
                "body{font-family:sans-serif;max-width:70em;margin:2em auto;line-height:1.4}"
                "table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:2px 6px;vertical-align:top}"
                "img{max-width:100%}code{background:#f3f3f3}</style></head><body>" + body + "</body></html>")


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _claim_md(v: Verdict, level: int = 3, prefix: str = "") -> list[str]:
    c = claim(v.claim)
    lines = [f"{'#' * level} {c.id}", "", f"> {c.text} ({c.where})", "", f"**{v.verdict}**: {v.summary}", ""]
    if v.numbers:
        lines += ["| quantity | value | n |", "|---|---|---|"]
        lines += [f"| {_cell(n.name)} | {n.text()} | {'' if n.n is None else n.n} |" for n in v.numbers]
        lines.append("")
    for d in v.details:
        lines += [d, ""]
    for f in v.figures:
        lines += [f"![{f.caption}]({prefix}{f.png})", "", f"*{f.caption}* (table: `{prefix}{f.table}`)", ""]
    return lines


_IMG = re.compile(r"!\[([^\]]*)\]\(([^)]+)\)")
_LINK = re.compile(r"\[([^\]]+)\]\(([^)]+)\)")
_CODE = re.compile(r"`([^`]+)`")
_BOLD = re.compile(r"\*\*([^*]+)\*\*")
_EM = re.compile(r"(?<![*\w])\*([^*]+)\*(?![*\w])")


def _inline(text: str) -> str:
    t = html.escape(text, quote=False)
    t = _CODE.sub(r"<code>\1</code>", t)
    t = _BOLD.sub(r"<b>\1</b>", t)
    t = _EM.sub(r"<i>\1</i>", t)
    return _LINK.sub(r"<a href='\2'>\1</a>", t)


def _md_to_html(md: str, root: Path) -> str:
    """The small markdown subset :meth:`Report.markdown` writes (headings, paragraphs, quotes,
    tables, images) as HTML, the images read from ``root`` and embedded."""
    out: list[str] = []
    rows: list[list[str]] = []

    def flush_table() -> None:
        if rows:
            head, *body = rows
            out.append("<table><tr>" + "".join(f"<th>{_inline(c)}</th>" for c in head) + "</tr>"
                       + "".join("<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in r) + "</tr>" for r in body)
                       + "</table>")
            rows.clear()

    for line in md.splitlines():
        if line.startswith("|"):
            cells = [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]]
            if not all(set(c) <= {"-", ":"} for c in cells):
                rows.append(cells)
            continue
        flush_table()
        m = _IMG.fullmatch(line.strip())
        if m:
            png = root / m.group(2)
            data = base64.b64encode(png.read_bytes()).decode() if png.is_file() else ""
            out.append(f"<p><img alt='{html.escape(m.group(1))}' src='data:image/png;base64,{data}'></p>")
        elif line.startswith("#"):
            level = len(line) - len(line.lstrip("#"))
            text = line[level:].strip()
            out.append(f"<h{level} id='{text.lower()}'>{_inline(text)}</h{level}>")
        elif line.startswith("> "):
            out.append(f"<blockquote>{_inline(line[2:])}</blockquote>")
        elif line.strip():
            out.append(f"<p>{_inline(line)}</p>")
    flush_table()
    return "\n".join(out)


def write_report(root: Path, report: Report) -> list[Path]:
    """Write ``report.md``, ``report.html`` and ``report.json`` into ``root``; return the paths."""
    md, page, data = root / "report.md", root / "report.html", root / "report.json"
    md.write_text(report.markdown())
    page.write_text(report.html(root))
    data.write_text(json.dumps(report.data(), indent=1, ensure_ascii=False) + "\n")
    return [md, page, data]


#: The sentence at the top of every published page (docs/results): what made it.
GENERATED = "This page is generated by `granfault reproduce --level {level} --publish {docs}`; do not edit it by hand."


def publish(root: Path, report: Report, docs: Path) -> list[Path]:
    """The report as results pages: ``docs/index.md`` (the verdict table, linking each claim to
    its study's page) and one ``docs/<study>.md`` per study, with the study's figures and figure
    tables copied to ``docs/<study>/report/``. Returns the pages written."""
    import shutil

    docs.mkdir(parents=True, exist_ok=True)
    page_of = {cid: f"{s.name}.md#{cid.lower()}" for s in report.studies for cid in s.claims}
    note = GENERATED.format(level=report.level, docs=docs.name)
    index = ["# Results against the review", "", note, "", *report.header(),
             *report.table(lambda cid: page_of.get(cid, "#")), "## Tasks", "", *report.tasks()]
    pages = [docs / "index.md"]
    pages[0].write_text("\n".join(index))
    for study in report.studies:
        src, dst = root / study.name / "report", docs / study.name / "report"
        if dst.exists():
            shutil.rmtree(dst)
        if src.is_dir():
            shutil.copytree(src, dst)
        page = docs / f"{study.name}.md"
        page.write_text("\n".join([f"# {study.title}", "", note, "", *report.header(),
                                   *report.study_section(study, level=1)[2:]]))
        pages.append(page)
    return pages
