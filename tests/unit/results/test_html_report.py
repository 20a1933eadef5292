"""The HTML report: every table of table.md and every figure of figures/, self-contained, shown by a real browser.

A small study (the rule-based baseline, DDP/ECMS and the global optimum on a
two-minute cycle, charge sustaining) is run in this process with
``outputs.report: true``.  The report is checked as text and then in headless
Chromium (Debian's package): the rendered DOM must hold every table and every
figure, the images must decode, the narrow layout must not overflow, and the
screenshots at phone and laptop width must not be blank.  Without Chromium the
browser tests skip, unless CI is set.
"""

from __future__ import annotations

import base64
import os
import re
import shutil
import subprocess
import textwrap
from html.parser import HTMLParser
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest

from emsbench.cli import main
from emsbench.executors import SerialExecutor
from emsbench.results import open_results
from emsbench.results.html import count_markdown_tables, markdown_html
from emsbench.results.report import REPORT_NAME, render_report
from emsbench.study import load_study, run_study

PHONE = (390, 844)
LAPTOP = (1366, 900)


class _Page(HTMLParser):
    """The tables (rows of cell texts, by class), images, figures and captions of an HTML page."""

    def __init__(self) -> None:
        super().__init__()
        self.tables: list[tuple[str, list[list[str]]]] = []
        self.images: list[dict[str, str]] = []
        self.figures: list[dict[str, str]] = []
        self.tags: list[str] = []
        self._cell: list[str] | None = None
        self._caption: list[str] | None = None

    def handle_starttag(self, tag, attrs):
        a = {k: v or "" for k, v in attrs}
        self.tags.append(tag)
        if tag == "table":
            self.tables.append((a.get("class", ""), []))
        elif tag == "tr" and self.tables:
            self.tables[-1][1].append([])
        elif tag in ("td", "th"):
            self._cell = []
        elif tag == "img":
            self.images.append(a)
        elif tag == "figure":
            self.figures.append({"file": a.get("data-file", ""), "caption": ""})
        elif tag == "figcaption":
            self._caption = []

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self.tables[-1][1][-1].append(" ".join("".join(self._cell).split()))
            self._cell = None
        elif tag == "figcaption" and self._caption is not None:
            self.figures[-1]["caption"] = " ".join("".join(self._caption).split())
            self._caption = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)
        if self._caption is not None:
            self._caption.append(data)


def _page(text: str) -> _Page:
    page = _Page()
    page.feed(text)
    return page


def _markdown_tables(text: str) -> list[list[list[str]]]:
    """The pipe tables of a Markdown text as rows of cells, the alignment rows left out."""
    tables, current = [], None
    for line in text.splitlines():
        if line.startswith("|"):
            if current is None:
                current = []
                tables.append(current)
            if not re.match(r"^\|(\s*:?-{3,}:?\s*\|)+\s*$", line):
                current.append([c.strip().replace("**", "") for c in line.strip().strip("|").split("|")])
        else:
            current = None
    return tables


def _results_tables(page: _Page) -> list[list[list[str]]]:
    return [rows for cls, rows in page.tables if "results-table" in cls.split()]


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("report")
    v = np.concatenate([np.linspace(0, 50, 26), np.full(30, 50.0), np.linspace(50, 20, 16), np.full(20, 20.0),
                        np.linspace(20, 0, 11)])
    (tmp / "short.csv").write_text("time_s,speed_kmh\n" + "".join(f"{i},{x:.3f}\n" for i, x in enumerate(v)))
    (tmp / "s.yaml").write_text(textwrap.dedent("""
        name: report_check
        description: Baseline against DDP/ECMS and the optimum on a short route <b>as text</b> & more.
        strategies:
          baseline: {strategy: baseline_cdcs}
          ddp_ecms:
          optimum: {strategy: global_dp, options: {soc_points: 51, refine: 0}}
        cycles: [{path: short.csv}]
        scenarios:
          cs: {soc_initial: 0.5, soc_final: 0.5}
        outputs: {report: true}
        """))
    outcome = run_study(load_study(tmp / "s.yaml"), tmp / "out", executor=SerialExecutor(), progress=False)
    assert outcome.exit_code == 0, outcome.summary()
    return outcome


def _check_report(text: str, out_dir: Path, *, same_bytes: bool) -> _Page:
    """Every table of table.md and every PNG of figures/ is in the report, with a caption."""
    page = _page(text)
    md_tables = _markdown_tables((out_dir / "table.md").read_text(encoding="utf-8"))
    html_tables = _results_tables(page)
    assert len(html_tables) == len(md_tables) == count_markdown_tables((out_dir / "table.md").read_text())
    assert html_tables == md_tables  # the same tables, cell for cell
    pngs = {p.name: p.read_bytes() for p in sorted((out_dir / "figures").glob("*.png"))}
    assert len(pngs) >= 6
    figures = {f["file"]: f["caption"] for f in page.figures}
    assert sorted(figures) == sorted(pngs) and len(page.figures) == len(page.images) == len(pngs)
    for fig, img in zip(page.figures, page.images):
        assert re.fullmatch(r"Figure \d+\. .{40,} " + re.escape(fig["file"]), fig["caption"]), fig
        head, _, data = img["src"].partition(",")
        assert head == "data:image/png;base64"
        png = base64.b64decode(data, validate=True)
        assert png.startswith(b"\x89PNG\r\n\x1a\n") and len(png) > 5000
        if same_bytes:
            assert png == pngs[fig["file"]]
    return page


def test_the_study_writes_a_report_with_every_table_and_figure(study):
    assert study.report == study.out_dir / REPORT_NAME
    text = study.report.read_text(encoding="utf-8")
    page = _check_report(text, study.out_dir, same_bytes=True)
    # self-contained: nothing to fetch, no script
    assert not {"script", "link", "iframe"} & set(page.tags)
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:|//|file:)""", text)
    assert '<meta name="viewport" content="width=device-width, initial-scale=1">' in text
    # the study's text is escaped, the gap to the optimum and the provenance are there
    assert "<b>as text</b>" not in text and "&lt;b&gt;as text&lt;/b&gt; &amp; more" in text
    summary = next(rows for cls, rows in page.tables if "summary-table" in cls)
    assert summary[0][-1] == "Gap to the optimum [%]"
    gap = {r[0].split(" ")[0]: r[-1] for r in summary[1:]}
    assert gap["optimum"] == "-" and re.match(r"^[+-]\d", gap["ddp_ecms"]), gap
    assert "Distance from the global optimum" in text
    attrs = open_results(study.results_path).attrs
    for key in ("inputs_sha256", "study_sha256"):
        assert len(attrs[key]) == 64 and attrs[key] in text
    assert "baseline_cdcs" in text and "soc_points" in text and "xarray" in text


def test_the_command_draws_the_same_figures_from_the_results_file_alone(study, tmp_path, capsys):
    out = tmp_path / "shared.html"
    assert main(["report", str(study.results_path), "-o", str(out)]) == 0
    assert capsys.readouterr().out.strip() == str(out)
    _check_report(out.read_text(encoding="utf-8"), study.out_dir, same_bytes=False)


@pytest.mark.parametrize("what", ["missing", "not netcdf", "a run file"])
def test_a_bad_results_file_is_named(study, tmp_path, capsys, what):
    path = {"missing": tmp_path / "nope.nc", "not netcdf": tmp_path / "junk.nc",
            "a run file": next((study.out_dir / "runs").glob("*.nc"))}[what]
    if what == "not netcdf":
        path.write_text("not a results file")
    assert main(["report", str(path), "-o", str(tmp_path / "r.html")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"emsbench: error: {path}: ") and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "r.html").exists()


def test_runs_that_are_not_ok_are_listed_first(study):
    tree = open_results(study.results_path)
    root = tree.to_dataset(inherit=False)
    status = root["status"].values.astype(object)
    status[0, 0, 0] = "failed"
    root["status"] = (root["status"].dims, status.astype(str), root["status"].attrs)
    tree.dataset = root
    text = render_report(tree, figures=[])
    glance = text.split('<section id="summary">', 1)[1].split("</section>", 1)[0]
    assert "1 of 3 results are not ok" in glance and '<span class="status status-failed">failed</span>' in glance
    assert "1 / 1" in glance and '<span class="warn">0 / 1</span>' in glance
    assert "3 results, 2 ok" in text and "0 figures" in text


def test_markdown_tables_keep_their_numeric_columns():
    html = markdown_html("# title\n\ntext with **bold**\n\n| a | b |\n|---|---:|\n| x<y | 1.5 |\n\n- note")
    assert "title" not in html and "<strong>bold</strong>" in html
    assert '<td>x&lt;y</td><td class="num">1.5</td>' in html and "<li>note</li>" in html


# ---------------------------------------------------------------------------
# In a real browser
# ---------------------------------------------------------------------------

_PROBE = """<script>window.addEventListener('load', function () {
  var b = document.body, d = document.documentElement;
  b.setAttribute('data-probe-images', Array.prototype.map.call(document.images, function (i) {
    return i.complete && i.naturalWidth > 0 ? i.naturalWidth + 'x' + i.naturalHeight : '0'; }).join(' '));
  b.setAttribute('data-probe-size', d.scrollWidth + ' ' + window.innerWidth + ' ' + d.scrollHeight);
});</script></body>"""


@pytest.fixture(scope="module")
def chromium():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    if os.environ.get("CI"):
        pytest.fail("headless Chromium is missing although CI is set (.ci/run installs Debian's chromium)")
    pytest.skip("headless Chromium is not installed (apt-get install chromium)")


def _chromium(binary: str, *args: str) -> str:
    done = subprocess.run([binary, "--headless", "--disable-gpu", "--no-sandbox", "--hide-scrollbars",
                           "--no-first-run", "--disable-extensions", *args],
                          check=False, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


@pytest.fixture(scope="module")
def rendered(chromium, study, tmp_path_factory):
    """The DOM Chromium renders at phone and laptop width, with what a probe script saw after loading.

    The probe (added to a copy of the report) records each image's decoded size and the page's
    scroll width, window width and height.
    """
    probe = tmp_path_factory.mktemp("browser") / "probe.html"
    probe.write_text(study.report.read_text(encoding="utf-8").replace("</body>", _PROBE), encoding="utf-8")
    out = {}
    for size in (PHONE, LAPTOP):
        dom = _chromium(chromium, f"--window-size={size[0]},{size[1]}", "--dump-dom", probe.as_uri())
        images = re.search(r'data-probe-images="([^"]*)"', dom).group(1).split()
        scroll, inner, height = map(int, re.search(r'data-probe-size="(\d+) (\d+) (\d+)"', dom).group(1, 2, 3))
        out[size] = {"dom": dom, "images": images, "scroll_width": scroll, "width": inner, "height": height}
    return out


def test_chromium_renders_every_table_and_figure(rendered, study):
    _check_report(rendered[LAPTOP]["dom"], study.out_dir, same_bytes=True)
    n_png = len(list((study.out_dir / "figures").glob("*.png")))
    for size, seen in rendered.items():
        assert seen["images"] == ["1000x600"] * n_png, size  # every figure decodes in the browser
        assert seen["scroll_width"] <= seen["width"], size  # nothing wider than the window: tables scroll inside
    assert rendered[PHONE]["width"] <= 600  # the narrow layout applies (headless windows are at least 500 wide)


@pytest.mark.parametrize("size", [PHONE, LAPTOP], ids=["phone", "laptop"])
def test_screenshots_are_not_blank(chromium, rendered, study, tmp_path, size):
    """The whole page, shot in one tall window: every window-high band of it shows something."""
    height = min(rendered[size]["height"], 16000)
    shot = tmp_path / "shot.png"
    _chromium(chromium, f"--window-size={size[0]},{height}", f"--screenshot={shot}", study.report.as_uri())
    image = matplotlib.image.imread(shot)[..., :3]
    assert image.shape[:2] == (height, size[0])
    bands = [image[i:i + size[1]] for i in range(0, height - size[1] // 2, size[1])]
    spread = [float(b.std()) for b in bands]
    assert len(bands) >= 3 and min(spread) > 0.05, spread
