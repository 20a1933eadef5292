"""A report to share: one self-contained HTML file of a results tree (``report.html``).

The file needs nothing else to open: no network, no other file.  The CSS is
inline and the figures are embedded as base64 PNG.  It holds, from the
results alone:

- the study's name and description, and what was compared;
- "At a glance": per strategy, its runs, its equivalent-fuel ratio to the
  reference and, where the study has a global-optimum strategy, its gap to
  the optimum;
- the tables of ``table.md`` (:func:`emsbench.results.tables.tables_markdown`,
  in the study's layout), rendered as HTML tables;
- every figure :mod:`emsbench.results.plotting` draws, with its caption;
- the provenance: the vehicle and its data files, the strategies and their
  options, the scenarios, cycles and sweeps, the versions, the study file's
  and the inputs' SHA-256.

The page is readable on a phone and on a laptop: a viewport meta tag, a
layout that reflows, and tables that scroll sideways on narrow screens.  The
HTML is written with the standard library (:func:`html.escape` on every
value taken from the file).
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import io
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import xarray as xr

from emsbench import __version__
from emsbench.results.compare import comparison_frame, root_dataset
from emsbench.results.figures import FIGURE_KINDS, FigureJob, compact_notes, figure_jobs
from emsbench.results.files import write_text
from emsbench.results.html import code, grid_table, markdown_html
from emsbench.results.plotting import DPI
from emsbench.results.provenance_html import provenance_html
from emsbench.results.tables import tables_markdown
from emsbench.strategy import USABLE_STATUSES, Status

#: File name of the report in a study's output folder.
REPORT_NAME = "report.html"
#: Run inputs listed one by one in the provenance; beyond this only their number and combined hash.


# ---------------------------------------------------------------------------
# Markdown of table.md -> HTML (the subset tables.py writes)
# ---------------------------------------------------------------------------


# ---------------------------------------------------------------------------
# Figures
# ---------------------------------------------------------------------------

def _png_of(job: FigureJob) -> tuple[bytes | None, str]:
    fig, note = job.draw()
    if fig is None:
        return None, note
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    return buf.getvalue(), note


def report_figures(tree: xr.DataTree, figures: Sequence[str | os.PathLike] | None = None
                   ) -> tuple[list[tuple[FigureJob, bytes]], list[str]]:
    """The report's figures as (job, PNG bytes), in the order of :func:`figure_jobs`, and the notes of those skipped.

    With `figures` (PNG files already drawn from this tree, such as a study's
    ``figures/``) those files are embedded as they are; a file that no job
    names is kept at the end under its file name.  Without, every figure is
    drawn from the tree in memory.
    """
    jobs = figure_jobs(tree)
    out: list[tuple[FigureJob, bytes]] = []
    notes: list[str] = []
    if figures is None:
        for job in jobs:
            png, note = _png_of(job)
            if png is not None:
                out.append((job, png))
            if note:
                notes.append(note)
        return out, compact_notes(notes)
    files = {Path(f).name: Path(f) for f in figures}
    for job in jobs:
        if job.name in files:
            out.append((job, files.pop(job.name).read_bytes()))
    for name, path in files.items():
        out.append((FigureJob(name, "other", name, lambda: (None, "")), path.read_bytes()))
    return out, notes


def _figures_html(figs: list[tuple[FigureJob, bytes]], notes: list[str]) -> str:
    if not figs:
        return "<p>The results hold no data for any figure.</p>"
    parts: list[str] = []
    kinds = list(FIGURE_KINDS) + sorted({j.kind for j, _ in figs} - set(FIGURE_KINDS))
    number = 0
    for kind in kinds:
        group = [(j, png) for j, png in figs if j.kind == kind]
        if not group:
            continue
        parts.append(f'<h3 id="fig-{kind}">{html.escape(FIGURE_KINDS.get(kind, "Other figures"))}</h3>')
        parts.append('<div class="figure-grid">')
        for job, png in group:
            number += 1
            data = base64.b64encode(png).decode("ascii")
            alt = html.escape(job.caption)
            width, height = int.from_bytes(png[16:20], "big"), int.from_bytes(png[20:24], "big")  # PNG IHDR
            parts.append(
                f'<figure id="{html.escape(job.name.removesuffix(".png"))}" data-file="{html.escape(job.name)}">'
                f'<img src="data:image/png;base64,{data}" alt="{alt}" width="{width}" height="{height}">'
                f"<figcaption><strong>Figure {number}.</strong> {html.escape(job.caption)} "
                f'<span class="file">{html.escape(job.name)}</span></figcaption></figure>')
        parts.append("</div>")
    if notes:
        parts.append('<ul class="notes">' + "".join(f"<li>{html.escape(n)}</li>" for n in notes) + "</ul>")
    return "\n".join(parts)


# ---------------------------------------------------------------------------
# Summary and provenance
# ---------------------------------------------------------------------------


def _fmt_range(values: np.ndarray, fmt: str, suffix: str = "") -> str:
    v = values[np.isfinite(values)]
    if v.size == 0:
        return "-"
    lo, hi = fmt.format(v.min()), fmt.format(v.max())
    return (lo if lo == hi else f"{lo} to {hi}") + suffix


def _summary_html(ds: xr.Dataset) -> str:
    ref = ds.attrs.get("reference_strategy")
    frame = comparison_frame(ds, ref)
    frame = frame[frame["status"] != "missing"]
    gap = "gap_to_optimum_pct" in frame
    optimum = str(ds.attrs.get("optimum_strategy", ""))
    headers = ["Strategy", "Runs ok", "Fuel [g]", "Equiv. fuel / reference"]
    if gap:
        headers.append("Gap to the optimum [%]")
    rows = []
    for strat in map(str, ds["strategy"].values):
        sub = frame[frame["strategy"] == strat]
        if sub.empty:
            continue
        usable = sub[sub["status"].isin([str(x) for x in USABLE_STATUSES])]
        n_ok = int((sub["status"] == Status.OK).sum())
        ok_cell = f"{n_ok} / {len(sub)}"
        if n_ok < len(sub):
            ok_cell = f'<span class="warn">{ok_cell}</span>'
        name = html.escape(strat) + (" <em>(reference)</em>" if strat == ref else "")
        name += " <em>(optimum)</em>" if gap and strat == optimum else ""
        row = [name, ok_cell, _fmt_range(usable["fuel_g"].to_numpy(float), "{:.1f}"),
               "1" if strat == ref else _fmt_range(usable["equivalent_fuel_ratio"].to_numpy(float), "{:.3f}")]
        if gap:
            row.append("-" if strat == optimum else
                       _fmt_range(usable["gap_to_optimum_pct"].to_numpy(float), "{:+.2f}"))
        rows.append(row)
    text = ("Each range runs over the cycles, scenarios and sweep points of the finished runs (ok or "
            "target_missed). Equivalent fuel is SoC-corrected with one equivalence factor per cycle and "
            f"scenario; the reference is <strong>{html.escape(str(ref))}</strong>.")
    if gap:
        text += (f" The gap is the equivalent fuel above the fuel of the global optimum "
                 f"(<strong>{html.escape(optimum)}</strong>), in %.")
    bad = frame[frame["status"] != Status.OK]
    notes = ""
    if len(bad):
        items = "".join(f"<li><span class=\"status status-{html.escape(str(r['status']))}\">"
                        f"{html.escape(str(r['status']))}</span> {html.escape(str(r['strategy']))} / "
                        f"{html.escape(str(r['cycle']))} / {html.escape(str(r['scenario']))}: "
                        f"{html.escape(str(r['message']))}</li>" for _, r in bad.head(20).iterrows())
        more = f"<li>... and {len(bad) - 20} more (see table.md)</li>" if len(bad) > 20 else ""
        notes = (f'<p class="warn">{len(bad)} of {len(frame)} results are not ok:</p>'
                 f'<ul class="notes">{items}{more}</ul>')
    return (grid_table(headers, rows, [False, True, True, True, True], "summary-table")
            + f"<p>{text}</p>" + notes)


# ---------------------------------------------------------------------------
# The page
# ---------------------------------------------------------------------------

_CSS = """
:root{--fg:#1d2733;--muted:#5b6776;--line:#d9dee5;--bg:#f5f7fa;--card:#fff;--accent:#0b5cab;--ok:#1a7f37;
--bad:#b42318;--warn:#9a6700}
*{box-sizing:border-box}
html{-webkit-text-size-adjust:100%;text-size-adjust:100%}
body{margin:0;font:16px/1.5 system-ui,-apple-system,"Segoe UI",Roboto,"Helvetica Neue",Arial,sans-serif;
color:var(--fg);background:var(--bg)}
header.top{background:linear-gradient(135deg,#0b3d73,#0b5cab);color:#fff;padding:28px 16px 22px}
header.top .inner,main,nav .inner,footer{max-width:1240px;margin:0 auto}
header.top .kicker{text-transform:uppercase;letter-spacing:.08em;font-size:12px;opacity:.8;margin:0}
header.top h1{margin:4px 0 8px;font-size:clamp(24px,5vw,34px);line-height:1.2;overflow-wrap:anywhere}
header.top p.desc{margin:0 0 14px;max-width:70ch;opacity:.95}
.chips{display:flex;flex-wrap:wrap;gap:8px;margin:0;padding:0;list-style:none}
.chips li{background:rgba(255,255,255,.14);border:1px solid rgba(255,255,255,.25);border-radius:999px;
padding:3px 12px;font-size:13px}
nav.toc{position:sticky;top:0;z-index:5;background:rgba(255,255,255,.96);border-bottom:1px solid var(--line)}
nav.toc .inner{display:flex;gap:4px;overflow-x:auto;padding:0 10px;white-space:nowrap}
nav.toc a{display:inline-block;padding:10px 10px;color:var(--accent);text-decoration:none;font-weight:600;
font-size:14px}
nav.toc a:hover{text-decoration:underline}
main{padding:8px 12px 32px}
section{background:var(--card);border:1px solid var(--line);border-radius:10px;padding:4px 18px 18px;
margin:18px 0;box-shadow:0 1px 2px rgba(16,24,40,.05)}
h2{font-size:22px;margin:18px 0 8px;padding-bottom:6px;border-bottom:2px solid var(--accent)}
h3{font-size:18px;margin:22px 0 8px}
h4{font-size:16px;margin:18px 0 6px;color:var(--accent)}
p{margin:8px 0;max-width:90ch}
code{font:13px/1.4 ui-monospace,SFMono-Regular,Menlo,Consolas,monospace;background:#eef1f5;border-radius:4px;
padding:1px 4px;overflow-wrap:anywhere}
.table-wrap{overflow-x:auto;-webkit-overflow-scrolling:touch;margin:8px 0 14px;border:1px solid var(--line);
border-radius:8px;max-width:100%}
table{border-collapse:collapse;width:100%;font-size:14px;font-variant-numeric:tabular-nums}
th,td{padding:6px 10px;border-bottom:1px solid var(--line);text-align:left;vertical-align:top}
thead th{background:#eef3f9;font-weight:600;white-space:nowrap;position:sticky;top:0}
tbody tr:nth-child(even){background:#fafbfd}
tbody tr:hover{background:#f0f6ff}
td.num,th.num{text-align:right;white-space:nowrap}
table.results-table td:first-child,table.results-table th:first-child{position:sticky;left:0;z-index:1;
box-shadow:inset -1px 0 0 var(--line)}
table.results-table thead th:first-child{z-index:2}
tbody td:first-child{background:#fff}
tbody tr:nth-child(even) td:first-child{background:#fafbfd}
tbody tr:hover td:first-child{background:#f0f6ff}
table.kv th{width:12em;background:#f7f9fc;font-weight:600;white-space:nowrap}
table.summary-table thead th{white-space:normal}
table.prov-table code{overflow-wrap:normal;white-space:nowrap}
table.kv td{overflow-wrap:anywhere}
td.status,span.status{font-weight:600}
td.status-ok,span.status-ok{color:var(--ok)}
td.status-failed,td.status-infeasible,span.status-failed,span.status-infeasible{color:var(--bad)}
td.status-target_missed,span.status-target_missed,td.status-missing{color:var(--warn)}
.warn{color:var(--bad);font-weight:600}
ul.notes{color:var(--muted);font-size:14px;padding-left:20px}
.figure-grid{display:grid;grid-template-columns:repeat(auto-fill,minmax(min(100%,540px),1fr));gap:16px}
figure{margin:0;border:1px solid var(--line);border-radius:8px;padding:8px;background:#fff}
figure img{display:block;width:100%;height:auto}
figcaption{font-size:14px;color:var(--muted);margin-top:6px}
figcaption .file{display:block;font:12px ui-monospace,Menlo,Consolas,monospace;color:#8a94a3;margin-top:2px}
details{margin:10px 0}
summary{cursor:pointer;color:var(--accent);font-weight:600}
pre{background:#f3f5f8;border:1px solid var(--line);border-radius:8px;padding:10px;overflow-x:auto;font-size:12px;
max-height:420px}
footer{color:var(--muted);font-size:13px;padding:0 16px 28px}
@media (max-width:600px){body{font-size:15px}section{padding:2px 12px 12px;border-radius:8px}
main{padding:4px 8px 24px}th,td{padding:5px 8px}table{font-size:13px}table.kv th{width:auto;white-space:normal}
table.summary-table td.num{white-space:normal}}
@media print{nav.toc{display:none}section{box-shadow:none;break-inside:auto}figure{break-inside:avoid}
header.top{background:none;color:#000}.chips li{border-color:#999}}
"""


def _count(n: int, one: str, many: str | None = None) -> str:
    return f"{n} {one if n == 1 else (many or one + 's')}"


def render_report(tree: xr.DataTree, *, figures: Sequence[str | os.PathLike] | None = None,
                  notes: Sequence[str] = (), source: str | os.PathLike | None = None) -> str:
    """The report of a results tree as one HTML document (a string).

    Parameters
    ----------
    tree
        A results tree of ``emsbench run`` or ``emsbench solve``.
    figures
        PNG files already drawn from this tree (a study's ``figures/``), to
        embed as they are; None draws every figure from the tree.
    notes
        Why figures were skipped, when `figures` are given (the notes of
        :func:`emsbench.results.figures.plot_results`).
    source
        The results file's path, shown in the provenance.
    """
    ds = root_dataset(tree)
    a = ds.attrs
    e = html.escape
    name = str(a.get("study_name") or a.get("title") or "results")
    description = " ".join(str(a.get("study_description") or "").split())
    layout = str(a.get("table_layout") or "ratios")
    md = tables_markdown(ds, layout, str(a.get("costate_reference") or "") or None)
    figs, skipped = report_figures(tree, figures)
    skipped = skipped + list(notes)
    status = ds["status"].values.ravel().astype(str)
    present = status[status != "missing"]
    n_ok = int((present == Status.OK).sum())
    chips = [f"vehicle {a.get('vehicle_name', '?')}" + (f" ({a['vehicle_topology']})" if a.get("vehicle_topology")
                                                          else ""),
             _count(ds.sizes["strategy"], "strategy", "strategies"), _count(ds.sizes["cycle"], "cycle"),
             _count(ds.sizes["scenario"], "scenario"), f"{_count(present.size, 'result')}, {n_ok} ok",
             _count(len(figs), "figure")]
    generated = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    sections = [
        ("summary", "At a glance", _summary_html(ds)),
        ("tables", "Tables", markdown_html(md)),
        ("figures", "Figures", _figures_html(figs, skipped)),
        ("provenance", "Provenance", provenance_html(ds, None if source is None else str(source))),
    ]
    nav = "".join(f'<a href="#{sid}">{e(title)}</a>' for sid, title, _ in sections)
    body = "\n".join(f'<section id="{sid}">\n<h2>{e(title)}</h2>\n{content}\n</section>'
                     for sid, title, content in sections)
    chip_html = "".join(f"<li>{e(c)}</li>" for c in chips)
    desc_html = f'<p class="desc">{e(description)}</p>' if description else ""
    kicker = "emsbench study report" if a.get("study_name") else "emsbench results report"
    return f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta name="generator" content="emsbench {e(__version__)}">
<title>{e(name)}: emsbench report</title>
<style>{_CSS}</style>
</head>
<body>
<header class="top"><div class="inner">
<p class="kicker">{e(kicker)}</p>
<h1>{e(name)}</h1>
{desc_html}
<ul class="chips">{chip_html}</ul>
</div></header>
<nav class="toc" aria-label="sections"><div class="inner">{nav}</div></nav>
<main>
{body}
</main>
<footer>Written by emsbench {e(__version__)} on {e(generated)}{' from ' + code(source) if source else ''}.
Self-contained: the figures are embedded, nothing is loaded from elsewhere.</footer>
</body>
</html>
"""


def write_report(tree: xr.DataTree, out_path: str | os.PathLike, *,
                 figures: Sequence[str | os.PathLike] | None = None, notes: Sequence[str] = (),
                 source: str | os.PathLike | None = None) -> Path:
    """Write the self-contained HTML report of a results tree; returns its path.

    Parameters
    ----------
    tree
        A results tree (``emsbench.open_results`` reads one from a file and
        says what is wrong with a file that is not one).
    out_path
        The HTML file; an existing folder gets ``report.html`` inside it.
        Written to a temporary file beside it, then renamed into place; a failure to write raises
        :class:`~emsbench.errors.WriteError` naming the file.
    figures
        PNG files already drawn from these results, embedded as they are
        (default: every figure drawn from the tree).
    notes
        Why figures were skipped, shown below them (with `figures`).
    source
        The results file's path shown in the report.
    """
    out = Path(out_path)
    if out.is_dir():
        out = out / REPORT_NAME
    text = render_report(tree, figures=figures, notes=notes, source=source)
    return write_text(out, text, "report")
