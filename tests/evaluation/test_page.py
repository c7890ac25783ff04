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
