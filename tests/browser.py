"""Headless Chromium for the tests of the HTML pages: :func:`lightsim.browser.headless_chromium`,
failing (not skipping) the test when the browser is missing."""

from __future__ import annotations

from pathlib import Path

import pytest


def headless_chromium(profile: Path, window: str = "900,900", extra: tuple = ()):
    from lightsim.browser import BrowserMissing, headless_chromium as start

    try:
        return start(profile, window, extra)
    except BrowserMissing as error:
        pytest.fail(str(error))
