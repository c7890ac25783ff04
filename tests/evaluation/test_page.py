"""The results page opened in a real headless browser: sections, images, links, no console error.

Chromium and its driver come from Debian's packages (`.ci/run` installs them, so in CI this test
runs and never skips); elsewhere the test is skipped when they are absent.
"""

from __future__ import annotations

import json
import os
import shutil
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from harness.evaluation.page import SECTIONS

pytestmark = pytest.mark.sim


class _Links(HTMLParser):
    def __init__(self):
        super().__init__()
        self.links: list[str] = []
        self.ids: list[str] = []
        self.tags: list[str] = []

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        for key, value in attrs:
            if key in ("src", "href") and value:
                self.links.append(value)
            if key == "id":
                self.ids.append(value)


def _parse(page: Path) -> _Links:
    parser = _Links()
    parser.feed(page.read_text())
    return parser


def test_page_is_self_contained(smoke_runs):
    out = smoke_runs[0]
    parsed = _parse(out / "index.html")
    assert "script" not in parsed.tags
    assert [key for key, _ in SECTIONS] == parsed.ids
    for link in parsed.links:
        if link.startswith("#"):
            assert link[1:] in parsed.ids
            continue
        assert "://" not in link and not link.startswith("/"), link
        assert (out / link).is_file(), link
    gallery = json.loads((out / "gallery" / "gallery.json").read_text())
    assert gallery["scenes"] and all((out / f).is_file() for f in gallery["files"])
    assert gallery["sweep"] and (out / gallery["sweep"]["file"]).is_file()


def _browser():
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    driver = shutil.which("chromedriver")
    if not (chromium and driver):
        if os.environ.get("CI"):
            pytest.fail("CI must install Debian's chromium and chromium-driver (.ci/run does)")
        pytest.skip("no chromium / chromedriver here (apt-get install chromium chromium-driver)")
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    options = Options()
    options.binary_location = chromium
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1400,1000"):
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(options=options, service=Service(executable_path=driver))


def test_page_in_a_headless_browser(smoke_runs, tmp_path):
    out = smoke_runs[0]
    browser = _browser()
    try:
        browser.get((out / "index.html").as_uri())
        images = browser.execute_script(
            "return Array.from(document.images)"
            ".map(i => [i.getAttribute('src'), i.complete && i.naturalWidth > 0])"
        )
        headings = browser.execute_script("return Array.from(document.querySelectorAll('h2')).map(h => h.id)")
        errors = [entry for entry in browser.get_log("browser") if entry["level"] == "SEVERE"]
        shot = tmp_path / "page.png"
        browser.save_screenshot(str(shot))
    finally:
        browser.quit()
    assert images and all(ok for _, ok in images), images
    assert {"gallery/robot_sweep.png", "pr_curves.png"} <= {src for src, _ in images}
    assert headings == [key for key, _ in SECTIONS]
    assert not errors, errors
    import matplotlib.image

    pixels = matplotlib.image.imread(shot)
    assert pixels.shape[0] > 100 and float(np.std(pixels[..., :3])) > 0.02  # not a blank page


class _Tables(HTMLParser):
    """Every <table> of a page as rows of cell texts (header rows included)."""

    def __init__(self):
        super().__init__()
        self.tables: list[list[list[str]]] = []
        self._cell: list[str] | None = None

    def handle_starttag(self, tag, attrs):
        if tag == "table":
            self.tables.append([])
        elif tag == "tr" and self.tables:
            self.tables[-1].append([])
        elif tag in ("td", "th"):
            self._cell = []

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None and self.tables and self.tables[-1]:
            self.tables[-1][-1].append("".join(self._cell).strip())
            self._cell = None


def _mostly_empty_columns(page: Path) -> list[str]:
    parser = _Tables()
    parser.feed(page.read_text())
    found = []
    for t, rows in enumerate(parser.tables):
        body = [r for r in rows if r]
        width = max((len(r) for r in body), default=0)
        for c in range(width):
            cells = [r[c] if c < len(r) else "" for r in body]
            if len(cells) > 2 and sum(not cell for cell in cells) > len(cells) / 2:
                found.append(f"{page}: table {t} column {c} ({cells[:3]})")
    return found


def _committed_pages() -> list[Path]:
    import subprocess

    from tests.conftest import ROOT

    listed = subprocess.run(
        ["git", "-C", str(ROOT), "ls-files", "*index.html"], capture_output=True, text=True, check=True
    ).stdout.split()
    return [ROOT / p for p in listed]


def test_no_table_has_a_column_empty_in_most_rows(smoke_runs):
    pages = [smoke_runs[0] / "index.html", *_committed_pages()]
    assert len(pages) > 1
    problems = [p for page in pages for p in _mostly_empty_columns(page)]
    assert not problems, problems


def test_every_local_link_and_image_of_a_committed_page_resolves_in_a_clone():
    """A committed page links only to committed files (the recording, never committed, is a command)."""
    import subprocess

    from tests.conftest import ROOT

    tracked = set(
        subprocess.run(
            ["git", "-C", str(ROOT), "ls-files"], capture_output=True, text=True, check=True
        ).stdout.split()
    )
    pages = _committed_pages()
    assert pages
    for page in pages:
        parsed = _parse(page)
        for link in parsed.links:
            if link.startswith("#"):
                assert link[1:] in parsed.ids, (page, link)
                continue
            assert "://" not in link and not link.startswith("/"), (page, link)
            target = (page.parent / link).resolve().relative_to(ROOT).as_posix()
            assert target in tracked, f"{page.relative_to(ROOT)} links {link}, which a clone does not have"
        if (page.parent / "archive").is_dir():
            assert "harness report" in page.read_text() and "--recording" in page.read_text(), page


def test_report_writes_the_recording_of_a_committed_run_from_its_archive(tmp_path):
    """`harness report DIR --recording` on a copy of results/novel (no cache, no recording): the detail
    scenes' clouds and affordance maps are in a recording the Rerun SDK reads; no table is rewritten."""
    import subprocess
    import sys

    from harness.recording import entity_paths
    from tests.conftest import ROOT

    run = tmp_path / "novel"
    shutil.copytree(ROOT / "results" / "novel", run)
    before = (run / "affordance.md").read_bytes()
    proc = subprocess.run(
        [sys.executable, "-m", "harness", "report", str(run), "--recording"],
        cwd=ROOT, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    paths = entity_paths(run / "recording.rrd")
    assert "/world/scene/cloud" in paths
    assert {f"/world/{task}/methods/ours/affordance" for task in ("push", "pull")} <= paths
    assert (run / "affordance.md").read_bytes() == before


def test_every_local_link_and_image_of_the_readmes_is_committed():
    """A README's pictures and relative links name committed files (a redrawn gallery prunes pictures)."""
    import re
    import subprocess

    from tests.conftest import ROOT

    listed = subprocess.run(["git", "-C", str(ROOT), "ls-files"], capture_output=True, text=True, check=True)
    tracked = set(listed.stdout.split())
    folders = {str(Path(t).parent) for t in tracked} | {str(p) for t in tracked for p in Path(t).parents}
    missing = []
    for readme in sorted(t for t in tracked if t.endswith(".md")):
        text = (ROOT / readme).read_text()
        for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text):
            if "://" in target or target.startswith(("mailto:", "/")):
                continue
            path = (Path(readme).parent / target).as_posix()
            resolved = str(Path(path)) if ".." not in path else str((ROOT / path).resolve().relative_to(ROOT))
            if resolved not in tracked and resolved.rstrip("/") not in folders:
                missing.append(f"{readme}: {target}")
    assert not missing, missing
