"""Headless Chromium (Debian's, through its chromedriver) for the tests of the HTML pages."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest


def headless_chromium(profile: Path, window: str = "900,900", extra: tuple = ()):
    """A selenium Chrome driver on Debian's chromium; fails (not skips) when it is missing."""
    webdriver = pytest.importorskip("selenium.webdriver")
    from selenium.webdriver.chrome.service import Service

    chromium, driver_path = shutil.which("chromium"), shutil.which("chromedriver")
    if chromium is None or driver_path is None:
        pytest.fail("chromium and chromedriver are missing: the Makefile bootstrap installs "
                    "Debian's chromium and chromium-driver")
    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync",
                 f"--user-data-dir={profile}", f"--window-size={window}", *extra):
        options.add_argument(flag)
    return webdriver.Chrome(service=Service(executable_path=driver_path), options=options)
