"""Frames a second of the real-time viewer on this machine's CPU renderer (headless Chromium,
SwiftShader WebGL 2) at 1280x720, per lighting hypothesis of the camerino's room view, with
the light bake's meshes (the frame time does not depend on the bake's rays, so they are few).

Run: ``.venv/bin/python benchmarks/viewer_fps.py [--size 1280x720] [--seconds 5]
[--bake-spp 16]``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main():
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import Select

    from lightsim.cli.arguments import resolution
    from lightsim.view.viewer import write_viewer
    from tests.browser import headless_chromium

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=resolution, default=(1280, 720))
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--bake-spp", type=int, default=16)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        t0 = time.perf_counter()
        result = write_viewer(ROOT / "scenes" / "camerino.usda", folder / "viewer",
                              camera="/Camerino/Cameras/Room", size=args.size,
                              bake={"spp": args.bake_spp} if args.bake_spp else None,
                              variants={"walls": "plaster"})
        print(f"lightsim view: {time.perf_counter() - t0:.1f} s")
        width, height = args.size
        browser = headless_chromium(folder / "profile", f"{width + 40},{height + 160}")
        try:
            browser.get((folder / "viewer" / "index.html").as_uri())
            while browser.execute_script("return window.lightsimReady || null") is None:
                time.sleep(0.2)
            print("hypothesis | frames a second")
            for name in result["hypotheses"]:
                Select(browser.find_element(By.ID, "hypothesis")).select_by_value(name)
                time.sleep(1.5)
                f0 = browser.execute_script("return window.lightsimFrames")
                time.sleep(args.seconds)
                f1 = browser.execute_script("return window.lightsimFrames")
                print(f"{name} | {(f1 - f0) / args.seconds:.1f}", flush=True)
        finally:
            browser.quit()


if __name__ == "__main__":
    main()
