"""`agglodem report STUDY_DIR`: the study's HTML page, its structure, a study in progress, a folder
that is no study, and the page in headless Chromium (map and table shown, no console error).

The study is test_study.py's tiny study shrunk to one surface energy and 40 primaries: three
points (V = 0.2 and 5 m/s, the second in two orientations), 20 us after contact.
"""

import base64
import os
import shutil
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from agglodem.cli.main import main
from agglodem.plotting.study import FIGURES
from agglodem.reporting.regime_table import UNSETTLED_MARK
from agglodem.sweeps.study import load_study, open_output
from test_study import PNG_SIGNATURE, TINY, write

SMALL = (TINY.replace("n_particles = 100", "n_particles = 40")
         .replace("surface_energies_j_m2 = [1e-4, 1.0]", "surface_energies_j_m2 = [1.0]"))
POINTS = ["g1_v0.2_r0", "g1_v5_r0", "g1_v5_r1"]
#: What Chromium needs to run headless here, as root, with no network (docs/study.md, "The report").
CHROMIUM_FLAGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync"]


class Page(HTMLParser):
    """The parts of a page the tests look at: elements by id (tag, attributes, text), the rows of
    each table (by the table's id: its cells' texts and each row's attributes), every URL the
    page names (src, href)."""

    def __init__(self, text):
        super().__init__(convert_charrefs=True)
        self.by_id, self.tables, self.urls = {}, {}, []
        self._open, self._table, self._row, self._cell = [], None, None, None
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        self.urls += [attrs[k] for k in ("src", "href") if k in attrs]
        if "id" in attrs:
            self.by_id[attrs["id"]] = {"tag": tag, "attrs": attrs, "text": ""}
        if tag in ("img", "meta", "br"):
            return  # void elements: no end tag
        self._open.append(attrs.get("id"))
        if tag == "table":
            self._table = self.tables.setdefault(attrs.get("id"), {"head": [], "rows": []})
        elif tag == "tr" and self._table is not None:
            self._row = {"attrs": attrs, "cells": []}
        elif tag in ("td", "th") and self._row is not None:
            self._cell = {"text": "", "attrs": attrs, "header": tag == "th"}

    def handle_endtag(self, tag):
        if self._open:
            self._open.pop()
        if tag in ("td", "th") and self._cell is not None:
            self._row["cells"].append(self._cell)
            self._cell = None
        elif tag == "tr" and self._row is not None:
            cells = self._row["cells"]
            if all(c["header"] for c in cells) and not self._table["rows"] and not self._table["head"]:
                self._table["head"] = [c["text"] for c in cells]
            else:
                self._table["rows"].append(self._row)
            self._row = None
        elif tag == "table":
            self._table = None

    def handle_data(self, data):
        for element_id in self._open:
            if element_id is not None:
                self.by_id[element_id]["text"] += data
        if self._cell is not None:
            self._cell["text"] += data


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """The small study run once with `agglodem study --workers 1`: its folder."""
    root = tmp_path_factory.mktemp("report")
    out = root / "out"
    result = CliRunner().invoke(main, ["study", str(write(root / "small.toml", SMALL)), "--output", str(out),
                                       "--workers", "1", "--no-progress"])
    assert result.exit_code == 0, result.output
    assert "3 points: 0 already finished, 3 run now, 0 failed" in result.output
    return out


@pytest.fixture(scope="module")
def report(study):
    """`agglodem report` of the finished study: (path, its text, the CLI's output)."""
    result = CliRunner().invoke(main, ["report", str(study)])
    assert result.exit_code == 0, result.output
    path = study / "report.html"
    return path, path.read_text(encoding="utf-8"), result.output


def test_the_report_has_the_map_the_figures_one_row_per_point_settings_and_versions(study, report):
    import numpy

    path, text, output = report
    assert output.strip() == f"{path} (3 of 3 points finished)"
    page = Page(text)
    assert "All 3 points finished." in page.by_id["status"]["text"]
    # the results table: one row per point, in order, with the point's values
    results = page.tables["results-table"]
    assert [r["attrs"]["data-point"] for r in results["rows"]] == POINTS
    header = results["head"]
    assert {"γ [J/m²]", "V [m/s]", "rotation", "regime", "settled", "stop reason", "fragments",
            "largest fragment [primaries]", "COR"} <= set(header)
    import pandas as pd

    table = pd.read_csv(study / "results.csv").set_index("point")
    for row in results["rows"]:
        cells = dict(zip(header, (c["text"] for c in row["cells"])))
        point = table.loc[cells["point"]]
        assert cells["regime"] == point["regime"] and cells["fragments"] == str(int(point["n_fragments"]))
        assert float(cells["V [m/s]"]) == point["velocity_m_s"]
        # a fixed end (20 us after contact) decides nothing: every run is marked as not settled
        assert cells["settled"] == ("yes" if point["settled"] else f"no {UNSETTLED_MARK}")
    # the map: V rows (descending) by gamma columns, every cell filled, the two orientations at V = 5 in one cell
    grid = page.tables["regime-map-table"]
    assert grid["head"][1:] == ["1"]
    assert [r["cells"][0]["text"] for r in grid["rows"]] == ["5", "0.2"]
    five = grid["rows"][0]["cells"][1]
    assert five["text"].startswith(("R", "V", "F", "P", "S")) and ("×2" in five["text"] or "/2" in five["text"])
    assert "rotation 0" in five["attrs"]["title"] and "rotation 1" in five["attrs"]["title"]
    # every figure, embedded as a PNG that decodes
    ids = [name.removesuffix(".png").replace("_", "-") + "-figure" for name in FIGURES]
    for element_id in ids:
        image = page.by_id[element_id]
        assert image["tag"] == "img", element_id
        source = image["attrs"]["src"]
        assert source.startswith("data:image/png;base64,")
        assert base64.b64decode(source.split(",", 1)[1])[:8] == PNG_SIGNATURE
    # nothing to load from elsewhere: images are data: URLs, links are anchors in the page
    assert all(url.startswith(("data:", "#")) for url in page.urls), [u[:40] for u in page.urls]
    assert "Content-Security-Policy" in text
    # the settings and the versions
    assert page.by_id["study-toml"]["text"] == (study / "study.toml").read_text()
    versions = {r["cells"][0]["text"]: r["cells"][1]["text"] for r in page.tables["versions"]["rows"]}
    assert versions["numpy"] == numpy.__version__ and versions["agglodem"]
    provenance = {r["cells"][0]["text"]: r["cells"][1]["text"] for r in page.tables["study-provenance"]["rows"]}
    assert provenance["study folder"] == str(study.resolve())
    assert "points run with agglodem" in provenance
    agglomerates = page.tables["agglomerates-table"]["rows"]
    assert [c["text"] for c in agglomerates[0]["cells"]][:3] == ["1", str(study / "agglomerates" / "gamma_1.h5"),
                                                                 "40"]
    # the study folder is read, not written: no figures folder, the table as the study left it
    assert not (study / "figures").exists()


def test_a_study_in_progress_gets_a_report_that_says_how_far_it_is(study, tmp_path):
    partial = tmp_path / "partial"
    shutil.copytree(study, partial, ignore=shutil.ignore_patterns("report.html"))
    shutil.rmtree(partial / "points" / "g1_v5_r0")  # not started
    (partial / "points" / "g1_v5_r1" / "summary.json").unlink()  # started, then stopped
    (partial / "points" / "g1_v5_r1" / "checkpoint.h5").write_bytes(b"")
    out = tmp_path / "elsewhere.html"
    result = CliRunner().invoke(main, ["report", str(partial), "--output", str(out)])
    assert result.exit_code == 0, result.output
    assert result.output.strip() == f"{out} (1 of 3 points finished)"
    assert not (partial / "report.html").exists()
    page = Page(out.read_text(encoding="utf-8"))
    status = page.by_id["status"]
    assert status["attrs"]["class"] == "status partial"
    assert "Partial: 1 of 3 points finished" in status["text"]
    assert "1 not started" in status["text"] and "1 running or interrupted" in status["text"]
    assert [r["attrs"]["data-point"] for r in page.tables["results-table"]["rows"]] == ["g1_v0.2_r0"]
    assert [c["text"] for c in page.tables["regime-map-table"]["rows"][0]["cells"]] == ["5", "·"]
    states = {r["cells"][0]["text"]: r["cells"][4]["text"] for r in page.tables["unfinished-table"]["rows"]}
    assert states == {"g1_v5_r0": "not started", "g1_v5_r1": "running or interrupted: a checkpoint to continue from"}


def test_a_study_with_no_point_finished_yet_gets_a_report(tmp_path):
    study = load_study(write(tmp_path / "s.toml", SMALL))
    open_output(study, tmp_path / "out")  # what `agglodem study` writes before the first point ends
    result = CliRunner().invoke(main, ["report", str(tmp_path / "out")])
    assert result.exit_code == 0, result.output
    assert "(0 of 3 points finished)" in result.output
    page = Page((tmp_path / "out" / "report.html").read_text(encoding="utf-8"))
    assert "Partial: 0 of 3 points finished" in page.by_id["status"]["text"]
    assert "results-table" not in page.tables and "No point has finished yet." in page.by_id["results"]["text"]
    assert {c["text"] for r in page.tables["regime-map-table"]["rows"] for c in r["cells"][1:]} == {"·"}
    assert page.by_id["regime-map-figure"]["tag"] == "img"


@pytest.mark.parametrize("make, message", [
    (lambda p: p / "missing", "is not a folder; give a study folder"),
    (lambda p: p, "is not a study folder (it holds no study.toml)"),
])
def test_a_folder_that_is_not_a_study_is_a_one_line_error(tmp_path, make, message):
    (tmp_path / "notes.txt").write_text("not a study")
    result = CliRunner().invoke(main, ["report", str(make(tmp_path))])
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0], result.output
    assert not (tmp_path / "report.html").exists()


# --- in a browser -----------------------------------------------------------------------------


def _chromium():
    found = os.environ.get("AGGLODEM_CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-browser")
    if not found:
        pytest.skip("no Chromium to open the report in: install Debian's package (apt-get install chromium; "
                    ".ci/run does) or point AGGLODEM_CHROMIUM at a Chromium")
    return found


def test_the_report_opens_offline_in_headless_chromium_with_the_map_and_table_shown(report):
    executable = _chromium()
    from playwright.sync_api import sync_playwright

    path = Path(report[0]).resolve()
    console, errors, requests = [], [], []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=executable, headless=True, args=CHROMIUM_FLAGS)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 900})
            page.on("console", lambda m: console.append(f"{m.type}: {m.text}"))
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.on("request", lambda r: requests.append(r.url))
            page.goto(path.as_uri(), wait_until="load")
            figure = page.locator("#regime-map-figure")
            assert figure.is_visible()
            # the PNG decoded and was laid out at a useful size
            size = figure.evaluate("img => [img.complete, img.naturalWidth, img.getBoundingClientRect().width]")
            assert size[0] and size[1] > 300 and size[2] > 300, size
            grid = page.locator("#regime-map-table")
            assert grid.is_visible() and grid.locator("tbody tr").count() == 2
            assert grid.locator("tbody tr").first.inner_text().split()[0] == "5"
            rows = page.locator("#results-table tbody tr")
            assert rows.count() == 3
            rows.last.scroll_into_view_if_needed()
            assert all(rows.nth(k).is_visible() for k in range(3))
            assert [rows.nth(k).get_attribute("data-point") for k in range(3)] == POINTS
            naturals = page.eval_on_selector_all("img", "imgs => imgs.map(i => i.naturalWidth)")
            assert len(naturals) == len(FIGURES) and min(naturals) > 0
        finally:
            browser.close()
    assert [m for m in console if m.startswith(("error", "warning"))] == [], console
    assert errors == []
    assert all(url.startswith(("file:", "data:")) for url in requests), requests


def test_the_map_cells_say_regime_fragments_cor_and_unsettled():
    import pandas as pd

    from agglodem.reporting.regime_table import cell_text, point_text

    rows = pd.DataFrame([
        {"rotation": 0, "regime": "fragmentation", "n_fragments": 12, "coefficient_of_restitution": np.nan,
         "settled": True},
        {"rotation": 1, "regime": "fragmentation", "n_fragments": 9, "coefficient_of_restitution": np.nan,
         "settled": False},
        {"rotation": 2, "regime": "shattering", "n_fragments": 300, "coefficient_of_restitution": np.nan,
         "settled": True},
    ])
    assert point_text(rows.iloc[0]) == "F 12" and point_text(rows.iloc[1]) == f"F 9 {UNSETTLED_MARK}"
    assert cell_text(rows) == f"F 2/3 {UNSETTLED_MARK}"
    assert cell_text(rows.iloc[[0, 1]]) == f"F ×2 {UNSETTLED_MARK}"
    assert cell_text(rows.iloc[[0]]) == "F 12"
    rebound = {"regime": "rebound", "n_fragments": 1, "coefficient_of_restitution": 0.734, "settled": True}
    assert point_text(rebound) == "R e=0.73"
    assert point_text({**rebound, "settled": None}) == "R e=0.73"  # a table from before steady state
