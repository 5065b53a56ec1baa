"""vbi-report's index.html opened in a real headless browser (Debian's chromium).

Validates that the page a user opens shows every figure: each <img> has loaded
(``complete`` and ``naturalWidth > 0``), each has a caption, and the page renders (a
screenshot is taken and is a non-empty PNG). Chromium and chromedriver come from
apt (``.ci/run`` installs them); in CI (``CI=true``) a missing browser fails the test
instead of skipping it, so the check cannot silently disappear.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pytest
from test_report_figures import build_store

from vbi.cli import report

pytestmark = pytest.mark.filterwarnings(
    "ignore::zarr.errors.UnstableSpecificationWarning", "ignore::zarr.errors.ZarrUserWarning"
)

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
CHROMEDRIVER = shutil.which("chromedriver") or "/usr/bin/chromedriver"
FLAGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--window-size=1280,2400",
)


def _browser(profile: Path):
    missing = [p for p in (CHROMIUM, CHROMEDRIVER) if not Path(p).exists()]
    if missing:
        message = f"headless browser not installed: {', '.join(missing)} (apt-get install chromium chromium-driver)"
        if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
            pytest.fail(message)
        pytest.skip(message)
    webdriver = pytest.importorskip("selenium.webdriver")
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in FLAGS:
        options.add_argument(flag)
    options.add_argument(f"--user-data-dir={profile}")
    # an explicit driver path: Selenium Manager never tries to download one
    return webdriver.Chrome(service=Service(executable_path=CHROMEDRIVER), options=options)


def test_index_page_shows_every_figure(tmp_path):
    store = build_store(tmp_path / "s.zarr", {"speed": np.linspace(10.0, 200.0, 12),
                                              "n_modes": np.array([1, 2]),
                                              "tmd": np.array(["none", "paper"])})
    out = tmp_path / "report"
    assert report.main([str(store), "--out", str(out), "--var", "daf", "--format", "png,svg"]) == 0
    n_figures = (out / "index.html").read_text().count("<figure ")
    assert n_figures >= 5
    profile = tmp_path / "profile"
    profile.mkdir()
    driver = _browser(profile)
    try:
        driver.get((out / "index.html").as_uri())
        images = driver.execute_script(
            "return Array.from(document.images).map(i => [i.getAttribute('src'), i.complete,"
            " i.naturalWidth, i.naturalHeight]);"
        )
        captions = driver.execute_script(
            "return Array.from(document.querySelectorAll('figure figcaption')).length;"
        )
        shot = tmp_path / "index.png"
        assert driver.save_screenshot(str(shot))
    finally:
        driver.quit()
    assert len(images) == n_figures and captions == n_figures
    for src, complete, width, height in images:
        assert complete and width > 0 and height > 0, src
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and shot.stat().st_size > 10_000
