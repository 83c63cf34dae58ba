"""Headless Chromium (Debian's, through its chromedriver and selenium), for what lightsim reads
back from its own web pages (the viewer's snapshots) and for the tests of every page."""

from __future__ import annotations

import shutil
from pathlib import Path

from lightsim.errors import InputError

__all__ = ["BrowserMissing", "headless_chromium"]


class BrowserMissing(InputError):
    """Chromium, its driver or selenium is not installed (the CLI exits 2 with the message)."""


def headless_chromium(profile: Path, window: str = "900,900", extra: tuple = ()):
    """A selenium Chrome driver on Debian's chromium (SwiftShader WebGL 2 without a GPU).

    Raises
    ------
    BrowserMissing
        Saying what to install.
    """
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        raise BrowserMissing("selenium is not installed: run `make bootstrap` (or pip install "
                             "selenium)") from None
    chromium, driver_path = shutil.which("chromium"), shutil.which("chromedriver")
    if chromium is None or driver_path is None:
        raise BrowserMissing("chromium and chromedriver are missing: `make bootstrap` installs "
                             "Debian's chromium and chromium-driver")
    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync",
                 f"--user-data-dir={profile}", f"--window-size={window}", *extra):
        options.add_argument(flag)
    return webdriver.Chrome(service=Service(executable_path=driver_path), options=options)
