"""Snapshots of a written viewer, read back from headless Chromium: what ``lightsim validate``
compares with the path tracer.

For each hypothesis the page is opened from the file system, the hypothesis selected and its
flicker stopped (the lights at their mean), and two files are written atomically:
``NAME.exr``, the shader's float target (XYZ and linear Rec.709 in cd/m^2, ``scotopic.Y`` in
scotopic cd/m^2: a render's channels, so ``lightsim validate --candidate NAME.exr`` and
``lightsim tonemap`` read it as one), and ``NAME.png``, the canvas as the visitor sees it.
``baked=False`` reads the point lights' direct light alone.
"""

from __future__ import annotations

import base64
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from lightsim.errors import SceneError

__all__ = ["READY_TIMEOUT_S", "viewer_data", "snapshot_viewer"]

READY_TIMEOUT_S = 120.0
"""How long the page may take to draw its first frames."""


def viewer_data(folder) -> dict:
    """What a written viewer holds (``scenes.js``: hypotheses, camera, size)."""
    scenes = Path(folder) / "scenes.js"
    text = scenes.read_text()
    return json.loads(text[text.index("=") + 1:].strip().rstrip(";"))


def _wait(browser, what: str, script: str, timeout: float = READY_TIMEOUT_S):
    t0 = time.monotonic()
    while (value := browser.execute_script(script)) is None:
        if time.monotonic() - t0 > timeout:
            raise SceneError(f"the viewer did not {what} in {timeout:.0f} s in headless "
                             "Chromium")
        time.sleep(0.2)
    return value


def snapshot_viewer(folder, out_dir=None, hypotheses=None, baked: bool = True) -> list[Path]:
    """Write ``NAME.exr`` and ``NAME.png`` of every hypothesis (or those named) of the viewer
    in ``folder`` into ``out_dir`` (default ``folder/snapshots``); returns the EXR paths.

    Raises
    ------
    SceneError
        Not a viewer folder, an unknown hypothesis, a page that never draws or whose WebGL is
        missing.
    lightsim.browser.BrowserMissing
        Chromium, its driver or selenium missing.
    """
    from PIL import Image
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import Select

    from lightsim.atomic import atomic_path
    from lightsim.browser import headless_chromium
    from lightsim.exr import XYZ_TO_REC709, write_render_exr

    folder = Path(folder)
    page, scenes = folder / "index.html", folder / "scenes.js"
    if not page.is_file() or not scenes.is_file():
        raise SceneError("not a lightsim viewer folder (no index.html and scenes.js): write "
                         "one with lightsim view", file=str(folder))
    data = viewer_data(folder)
    names = list(data["hypotheses"]) if not hypotheses else list(hypotheses)
    unknown = sorted(set(names) - set(data["hypotheses"]))
    if unknown:
        raise SceneError(f"the viewer has no hypothesis {', '.join(unknown)}; it has "
                         f"{', '.join(data['hypotheses'])}", file=str(scenes))
    out = Path(out_dir) if out_dir else folder / "snapshots"
    out.mkdir(parents=True, exist_ok=True)
    width, height = data["width"], data["height"]
    written = []
    with tempfile.TemporaryDirectory() as profile:
        browser = headless_chromium(Path(profile), f"{width + 40},{height + 200}")
        try:
            browser.get(page.as_uri())
            if _wait(browser, "draw", "return window.lightsimReady || null") == "failed":
                raise SceneError("the viewer has no WebGL 2 in this browser", file=str(page))
            box = browser.find_element(By.ID, "flicker")
            if box.is_selected():
                box.click()
            for name in names:
                Select(browser.find_element(By.ID, "hypothesis")).select_by_value(name)
                _wait(browser, f"show {name}", f"return window.lightsimShown === {json.dumps(name)}"
                      " && window.lightsimFrames > window.lightsimShownAt + 2 ? true : null")
                pixels = browser.execute_script(
                    f"return window.lightsimRadiance({{baked: {str(baked).lower()}}})")
                rgba = np.array(pixels, np.float64).reshape(height, width, 4)[::-1]
                canvas = browser.execute_script(
                    "return document.getElementById('view').toDataURL('image/png')"
                    ".split(',')[1]")
                xyz = rgba[..., :3] @ np.linalg.inv(XYZ_TO_REC709).T
                target = out / f"{name}.exr"
                write_render_exr(target, xyz, {"viewer": str(folder), "hypothesis": name,
                                               "baked": bool(baked and
                                                             data["hypotheses"][name]["baked"])},
                                 extra={"scotopic.Y": rgba[..., 3].astype(np.float32)})
                with atomic_path(out / f"{name}.png") as tmp:
                    Path(tmp).write_bytes(base64.b64decode(canvas))
                Image.open(out / f"{name}.png").verify()
                written.append(target)
        finally:
            browser.quit()
    return written
