"""Bad input to every command: exit 2, the culprit named, no traceback, nothing written.

Each case runs ``lightsim.cli.main`` in this process on one bad input of a class (a missing,
empty, truncated or mislabelled file, a NaN / infinite / negative / out-of-range parameter, a
malformed manifest, an output that cannot be written) and checks four things: the exit code is
2, the message names the file or parameter at fault, no exception escaped (a traceback is a
bug), and no file under the working folder was created, changed or removed.
"""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from lightsim.cli import main
from tests import usd_builders as ub


def _rig_variant(root: Path, name: str, change) -> str:
    """A copy of the synthetic session's rig manifest (frames shared), changed by ``change``."""
    rig = json.loads((root / "session" / "rig.json").read_text())
    change(rig)
    path = root / "session" / f"rig_{name}.json"
    path.write_text(json.dumps(rig))
    return str(path)


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    """Valid inputs made by the commands themselves, and bad files made from them."""
    root = tmp_path_factory.mktemp("reliability")
    ub.lit_plane(ub.new_stage(root / "plane.usda")).Save()
    assert main(["render", str(root / "plane.usda"), "--out", str(root / "render"), "--spp", "4",
                 "--resolution", "8x6"]) == 0
    assert main(["capture", "synthesize", "--out", str(root / "session"), "--size", "16",
                 "16"]) == 0
    assert main(["capture", "run", str(root / "session" / "session.yaml"), "--out",
                 str(root / "run")]) == 0
    from capture_pipeline.colour.simulation import write_chart_dng

    corners = write_chart_dng(root / "chart.dng", "Canon EOS 5D Mark II", "LED-B3")
    (root / "corners.txt").write_text(",".join(f"{v:g}" for v in corners.ravel()))
    assert main(["capture", "colour", "calibrate", str(root / "chart.dng"), "--out",
                 str(root / "profile.json"), "--report", str(root / "colour_report"),
                 "--chart-corners", (root / "corners.txt").read_text()]) == 0

    bad = root / "bad"
    bad.mkdir()
    for suffix in (".usda", ".exr", ".png", ".yaml", ".json", ".ply", ".dng", ".txt", ".jpg"):
        (bad / f"empty{suffix}").write_bytes(b"")
    exr = (root / "render" / "plane.exr").read_bytes()
    (bad / "truncated.exr").write_bytes(exr[: len(exr) // 2])
    png = (root / "run" / "ps" / "normal.png").read_bytes()
    (bad / "png_named.exr").write_bytes(png)
    (bad / "truncated.png").write_bytes(png[: len(png) // 2])
    (bad / "truncated.usda").write_text((root / "plane.usda").read_text()[:300])
    (bad / "garbage.yaml").write_text("painting: [unclosed\n  : -")
    (bad / "list.yaml").write_text("- 1\n- 2\n")
    from lightsim.exr import read_render_exr, write_render_exr

    channels, header = read_render_exr(root / "render" / "plane.exr")
    xyz = np.full(channels["Y"].shape + (3,), np.nan, np.float32)
    write_render_exr(bad / "nan.exr", xyz, json.loads(header["lightsim:provenance"]))
    from capture_pipeline.maps import MAPS, _write_exr, read_map

    def nan_map(source, target, name):          # the contract writes NaN as 0: bypass it
        values, meta = read_map(source, name)
        planes = [values] if values.ndim == 2 else list(np.moveaxis(values, -1, 0))
        _write_exr(target, {c: np.full_like(v, np.nan) for c, v in
                            zip(MAPS[name].channels, planes)}, meta, keeps_nan=True)

    nan_map(root / "run" / "ps" / "normal.exr", bad / "nan_normal.exr", "normal")
    maps = bad / "nan_maps"
    shutil.copytree(root / "run" / "ps", maps)
    nan_map(maps / "albedo.exr", maps / "albedo.exr", "albedo")
    profile = json.loads((root / "profile.json").read_text())
    for key in ("model", "matrix"):
        profile.pop(key, None)
    (bad / "profile_missing.json").write_text(json.dumps(profile))
    jpg = bad / "sphere.jpg"
    from PIL import Image

    Image.fromarray((np.random.default_rng(0).random((64, 64, 3)) * 255).astype(np.uint8)).save(
        jpg, quality=90)
    jpg_bytes = jpg.read_bytes()
    (bad / "truncated.jpg").write_bytes(jpg_bytes[: len(jpg_bytes) // 2])

    # rig manifests, each wrong in one way
    def images_as_mapping(rig):
        rig["images"] = {"a": rig["images"][0]}

    def led_without_position(rig):
        del rig["images"][0]["leds"][0]["position_mm"]

    def dark_led(rig):
        rig["images"][0]["leds"][0]["intensity"] = [0, 0, 0]

    def behind(rig):
        for image in rig["images"]:
            for led in image["leds"]:
                led["position_mm"][2] = -abs(led["position_mm"][2])

    def nan_pixel_size(rig):
        rig["camera"]["pixel_size_mm"] = float("nan")

    def truncated_frame(rig):
        rig["images"][3]["file"] = "frames/truncated.png"

    frames = root / "session" / "frames"
    frame = (frames / "003.png").read_bytes()
    (frames / "truncated.png").write_bytes(frame[: len(frame) // 2])
    for change in (images_as_mapping, led_without_position, dark_led, behind, nan_pixel_size,
                   truncated_frame):
        _rig_variant(root, change.__name__, change)
    session_text = (root / "session" / "session.yaml").read_text()
    for name, old, new in (("ior", "ior: 1.55", "ior: -3"),
                           ("materials", "{method: near}", "{method: near, materials: 2.5}"),
                           ("memory", "{method: near}", "{method: near, memory: lots}")):
        assert old in session_text
        (root / "session" / f"bad_{name}.yaml").write_text(session_text.replace(old, new))
    (bad / "nan_K.txt").write_text("nan 0 8\n0 100 8\n0 0 1\n")
    for name, lights in (("zero_lights", "0 0 0\n" * 4), ("nan_lights", "0 0 1\nnan 0 1\n"
                                                                     "0 1 1\n1 0 1\n")):
        folder = bad / name                 # a DiLiGenT-layout folder, wrong in its lights
        folder.mkdir()
        for k in range(4):
            shutil.copy(frames / f"{k:03d}.png", folder / f"{k:03d}.png")
        (folder / "filenames.txt").write_text("".join(f"{k:03d}.png\n" for k in range(4)))
        (folder / "light_directions.txt").write_text(lights)
        (folder / "light_intensities.txt").write_text("1 1 1\n" * 4)
    (bad / "file_out").write_text("a file where a folder is wanted")
    return root


def _snapshot(root: Path) -> dict:
    return {str(p.relative_to(root)): (hashlib.sha1(p.read_bytes()).hexdigest() if p.is_file()
                                       else "dir")
            for p in sorted(root.rglob("*"))}


R = "{root}"
SCENE, EXR, RIG = f"{R}/plane.usda", f"{R}/render/plane.exr", f"{R}/session/rig.json"
NORMALS, MAPS, NEW = f"{R}/run/ps/normal.exr", f"{R}/run/ps", "{new}"
SESSION, PROFILE, DNG = f"{R}/session/session.yaml", f"{R}/profile.json", f"{R}/chart.dng"
B = f"{R}/bad"

# (argv, a word the message must contain); `NEW` must not appear after the run.
CASES = {
    # render
    "render-missing-scene": (["render", f"{R}/nope.usda", "--out", NEW], "nope.usda"),
    "render-empty-scene": (["render", f"{B}/empty.usda", "--out", NEW], "empty.usda"),
    "render-truncated-scene": (["render", f"{B}/truncated.usda", "--out", NEW], "truncated.usda"),
    "render-png-as-scene": (["render", f"{B}/png_named.exr", "--out", NEW], "png_named.exr"),
    "render-spp-0": (["render", SCENE, "--out", NEW, "--spp", "0"], "--spp"),
    "render-spp-negative": (["render", SCENE, "--out", NEW, "--spp", "-4"], "--spp"),
    "render-resolution-0": (["render", SCENE, "--out", NEW, "--resolution", "0x8"],
                            "--resolution"),
    "render-noise-nan": (["render", SCENE, "--out", NEW, "--noise", "nan"], "--noise"),
    "render-noise-0": (["render", SCENE, "--out", NEW, "--noise", "0"], "--noise"),
    "render-noise-above-1": (["render", SCENE, "--out", NEW, "--noise", "150%"], "--noise"),
    "render-budget-negative": (["render", SCENE, "--out", NEW, "--time-budget", "-5s"],
                               "--time-budget"),
    "render-budget-inf": (["render", SCENE, "--out", NEW, "--time-budget", "inf"],
                          "--time-budget"),
    "render-seed-negative": (["render", SCENE, "--out", NEW, "--seed", "-1"], "--seed"),
    "render-max-depth": (["render", SCENE, "--out", NEW, "--max-depth", "-3"], "--max-depth"),
    "render-rr-depth": (["render", SCENE, "--out", NEW, "--rr-depth", "-1"], "--rr-depth"),
    "render-rr-threshold-nan": (["render", SCENE, "--out", NEW, "--rr-threshold", "nan"],
                                "--rr-threshold"),
    "render-rr-threshold-2": (["render", SCENE, "--out", NEW, "--rr-threshold", "2"],
                              "--rr-threshold"),
    "render-variant-malformed": (["render", SCENE, "--out", NEW, "--variant", "lighting"],
                                 "lighting"),
    "render-camera-missing": (["render", SCENE, "--out", NEW, "--camera", "/World/Nope"],
                              "/World/Nope"),
    "render-out-is-file": (["render", SCENE, "--out", f"{B}/file_out"], "file_out"),
    "render-out-proc": (["render", SCENE, "--out", "/proc/lightsim_out"], "/proc/lightsim_out"),
    "render-out-sys": (["render", SCENE, "--out", "/sys/lightsim_out"], "/sys/lightsim_out"),
    # tonemap
    "tonemap-missing": (["tonemap", f"{R}/nope.exr", "--out", f"{NEW}/v.png"], "nope.exr"),
    "tonemap-empty": (["tonemap", f"{B}/empty.exr", "--out", f"{NEW}/v.png"], "empty.exr"),
    "tonemap-truncated": (["tonemap", f"{B}/truncated.exr", "--out", f"{NEW}/v.png"],
                          "truncated.exr"),
    "tonemap-png-named-exr": (["tonemap", f"{B}/png_named.exr", "--out", f"{NEW}/v.png"],
                              "png_named.exr"),
    "tonemap-all-nan": (["tonemap", f"{B}/nan.exr", "--out", f"{NEW}/v.png"], "nan.exr"),
    "tonemap-adaptation-nan": (["tonemap", EXR, "--out", f"{NEW}/v.png", "--adaptation", "nan"],
                               "--adaptation"),
    "tonemap-adaptation-0": (["tonemap", EXR, "--out", f"{NEW}/v.png", "--adaptation", "0"],
                             "--adaptation"),
    "tonemap-adaptation-negative": (["tonemap", EXR, "--out", f"{NEW}/v.png", "--adaptation",
                                     "-1"], "--adaptation"),
    "tonemap-over-render-png": (["tonemap", EXR, "--out", f"{R}/render/plane.png"], "plane"),
    "tonemap-out-proc": (["tonemap", EXR, "--out", "/proc/lightsim/v.png"], "/proc/lightsim"),
    # compare
    "compare-missing": (["compare", EXR, f"{R}/nope.exr", "--out", NEW], "nope.exr"),
    "compare-all-nan": (["compare", EXR, f"{B}/nan.exr", "--out", NEW], "nan.exr"),
    "compare-truncated": (["compare", EXR, f"{B}/truncated.exr", "--out", NEW], "truncated.exr"),
    "compare-labels": (["compare", EXR, EXR, "--labels", "a", "--out", NEW], "--labels"),
    "compare-out-is-file": (["compare", EXR, EXR, "--out", f"{B}/file_out"], "file_out"),
    # chart
    "chart-unknown-source": (["chart", "--out", f"{NEW}/c.png", "--sources", "tallow_cnadle"],
                             "tallow_cnadle"),
    "chart-out-proc": (["chart", "--out", "/proc/lightsim/c.png", "--sources", "illuminant/D65"],
                       "/proc/lightsim"),
    # validate, selftest
    "validate-no-candidate": (["validate", SCENE, "--out", NEW], "--candidate"),
    "validate-missing-candidate": (["validate", SCENE, "--candidate", f"{R}/nope.png", "--out",
                                    NEW], "nope.png"),
    "validate-empty-candidate": (["validate", SCENE, "--candidate", f"{B}/empty.png", "--out",
                                  NEW], "empty.png"),
    "validate-truncated-candidate": (["validate", SCENE, "--candidate", f"{B}/truncated.png",
                                      "--out", NEW], "truncated.png"),
    "validate-spp-0": (["validate", SCENE, "--candidate", "builtin", "--out", NEW, "--spp", "0"],
                       "--spp"),
    "validate-missing-scene": (["validate", f"{R}/nope.usda", "--candidate", "builtin", "--out",
                                NEW], "nope.usda"),
    "export-shader-out-proc": (["validate", "export-shader", "--out", "/proc/lightsim/s.glsl"],
                               "/proc/lightsim"),
    "selftest-spp-0": (["selftest", "--spp", "0"], "--spp"),
    "selftest-spp-negative": (["selftest", "--spp", "-8"], "--spp"),
    "selftest-unknown-case": (["selftest", "--case", "no_such_case"], "no_such_case"),
    # capture integrate
    "integrate-missing": (["capture", "integrate", f"{R}/nope.exr", "--out", NEW], "nope.exr"),
    "integrate-empty": (["capture", "integrate", f"{B}/empty.exr", "--out", NEW], "empty.exr"),
    "integrate-png-named-exr": (["capture", "integrate", f"{B}/png_named.exr", "--out", NEW],
                                "png_named.exr"),
    "integrate-truncated": (["capture", "integrate", f"{B}/truncated.exr", "--out", NEW],
                            "truncated.exr"),
    "integrate-all-nan": (["capture", "integrate", f"{B}/nan_normal.exr", "--out", NEW],
                          "nan_normal.exr"),
    "integrate-pixel-size-0": (["capture", "integrate", NORMALS, "--out", NEW, "--pixel-size",
                                "0"], "--pixel-size"),
    "integrate-pixel-size-nan": (["capture", "integrate", NORMALS, "--out", NEW, "--pixel-size",
                                  "nan"], "--pixel-size"),
    "integrate-pixel-size-inf": (["capture", "integrate", NORMALS, "--out", NEW, "--pixel-size",
                                  "inf"], "--pixel-size"),
    "integrate-crossover-0": (["capture", "integrate", NORMALS, "--out", NEW, "--prior", "plane",
                               "--prior-crossover", "0"], "--prior-crossover"),
    "integrate-mask-truncated": (["capture", "integrate", NORMALS, "--out", NEW, "--mask",
                                  f"{B}/truncated.png"], "truncated.png"),
    "integrate-prior-missing": (["capture", "integrate", NORMALS, "--out", NEW, "--prior",
                                 f"{R}/nope.exr"], "nope.exr"),
    "integrate-K-empty": (["capture", "integrate", NORMALS, "--out", NEW, "--K",
                           f"{B}/empty.txt"], "empty.txt"),
    "integrate-K-nan": (["capture", "integrate", NORMALS, "--out", NEW, "--K",
                         f"{B}/nan_K.txt"], "nan_K.txt"),
    "integrate-out-is-file": (["capture", "integrate", NORMALS, "--out", f"{B}/file_out"],
                              "file_out"),
    # capture asset
    "asset-missing-maps": (["capture", "asset", f"{R}/nope", "--support", "wood", "--size-mm",
                            "7.5", "7.5", "--out", NEW], "nope"),
    "asset-size-nan": (["capture", "asset", MAPS, "--support", "wood", "--size-mm", "nan", "7.5",
                        "--out", NEW], "--size-mm"),
    "asset-size-inf": (["capture", "asset", MAPS, "--support", "wood", "--size-mm", "7.5", "inf",
                        "--out", NEW], "--size-mm"),
    "asset-size-0": (["capture", "asset", MAPS, "--support", "wood", "--size-mm", "0", "7.5",
                      "--out", NEW], "--size-mm"),
    "asset-ior-negative": (["capture", "asset", MAPS, "--support", "wood", "--size-mm", "7.5",
                            "7.5", "--ior", "-1", "--out", NEW], "--ior"),
    "asset-ior-below-1": (["capture", "asset", MAPS, "--support", "wood", "--size-mm", "7.5",
                           "7.5", "--ior", "0.5", "--out", NEW], "--ior"),
    "asset-step-0": (["capture", "asset", MAPS, "--support", "wood", "--size-mm", "7.5", "7.5",
                      "--step", "0", "--out", NEW], "--step"),
    "asset-decimate-2": (["capture", "asset", MAPS, "--support", "wood", "--size-mm", "7.5",
                          "7.5", "--decimate", "2", "--out", NEW], "--decimate"),
    "asset-panel-negative": (["capture", "asset", MAPS, "--support", "wood", "--size-mm", "7.5",
                              "7.5", "--panel-mm", "-3", "--out", NEW], "--panel-mm"),
    "asset-nan-albedo": (["capture", "asset", f"{B}/nan_maps", "--support", "wood", "--size-mm",
                          "7.5", "7.5", "--out", NEW], "albedo"),
    # capture run, mosaic, align, synthesize
    "run-missing": (["capture", "run", f"{R}/nope.yaml", "--out", NEW], "nope.yaml"),
    "run-empty": (["capture", "run", f"{B}/empty.yaml", "--out", NEW], "empty.yaml"),
    "run-garbage": (["capture", "run", f"{B}/garbage.yaml", "--out", NEW], "garbage.yaml"),
    "run-list": (["capture", "run", f"{B}/list.yaml", "--out", NEW], "list.yaml"),
    "run-ior-negative": (["capture", "run", f"{R}/session/bad_ior.yaml", "--out", NEW],
                         "painting.ior"),
    "run-materials-fraction": (["capture", "run", f"{R}/session/bad_materials.yaml", "--out",
                                NEW], "photometric_stereo.materials"),
    "run-memory-text": (["capture", "run", f"{R}/session/bad_memory.yaml", "--out", NEW],
                        "photometric_stereo.memory"),
    "mosaic-missing": (["capture", "mosaic", f"{R}/nope.yaml", "--out", NEW], "nope.yaml"),
    "mosaic-garbage": (["capture", "mosaic", f"{B}/garbage.yaml", "--out", NEW], "garbage.yaml"),
    "mosaic-list": (["capture", "mosaic", f"{B}/list.yaml", "--out", NEW], "list.yaml"),
    "mosaic-memory": (["capture", "mosaic", f"{B}/list.yaml", "--out", NEW, "--memory", "lots"],
                      "--memory"),
    "align-missing-frame": (["capture", "align", f"{R}/run/asset", f"{R}/nope.ply", "--out",
                             NEW], "nope.ply"),
    "align-empty-frame": (["capture", "align", f"{R}/run/asset", f"{B}/empty.ply", "--out",
                           NEW], "empty.ply"),
    "align-distance-nan": (["capture", "align", f"{R}/run/asset", f"{B}/empty.ply", "--out",
                            NEW, "--reference-distance", "0", "0", "1", "1", "nan"],
                           "--reference-distance"),
    "align-init-empty": (["capture", "align", f"{R}/run/asset", f"{B}/empty.ply", "--out", NEW,
                          "--init", f"{B}/empty.json"], "empty"),
    "synthesize-size-0": (["capture", "synthesize", "--out", NEW, "--size", "0", "16"],
                          "--size"),
    "synthesize-pitch-nan": (["capture", "synthesize", "--out", NEW, "--pitch-mm", "nan"],
                             "--pitch-mm"),
    "synthesize-alpha-1": (["capture", "synthesize", "--out", NEW, "--alpha", "1"], "--alpha"),
    # capture ps
    "ps-missing": (["capture", "ps", f"{R}/nope.json", "--out", NEW], "nope.json"),
    "ps-empty-manifest": (["capture", "ps", f"{B}/empty.json", "--out", NEW], "empty.json"),
    "ps-images-mapping": (["capture", "ps", f"{R}/session/rig_images_as_mapping.json", "--out",
                           NEW], "images"),
    "ps-led-without-position": (["capture", "ps", f"{R}/session/rig_led_without_position.json",
                                 "--out", NEW, "--method", "near"], "position_mm"),
    "ps-dark-led": (["capture", "ps", f"{R}/session/rig_dark_led.json", "--out", NEW,
                     "--method", "near"], "intensity"),
    "ps-leds-behind": (["capture", "ps", f"{R}/session/rig_behind.json", "--out", NEW,
                        "--method", "near"], "behind"),
    "ps-nan-pixel-size": (["capture", "ps", f"{R}/session/rig_nan_pixel_size.json", "--out",
                           NEW, "--method", "near"], "pixel_size_mm"),
    "ps-truncated-frame": (["capture", "ps", f"{R}/session/rig_truncated_frame.json", "--out",
                            NEW, "--method", "near"], "truncated.png"),
    "ps-ior-nan": (["capture", "ps", RIG, "--out", NEW, "--method", "near", "--ior", "nan"],
                   "--ior"),
    "ps-materials-0": (["capture", "ps", RIG, "--out", NEW, "--method", "near", "--materials",
                        "0"], "--materials"),
    "ps-memory-text": (["capture", "ps", RIG, "--out", NEW, "--memory", "plenty"], "--memory"),
    "ps-out-is-file": (["capture", "ps", RIG, "--out", f"{B}/file_out"], "file_out"),
    "ps-zero-lights": (["capture", "ps", f"{B}/zero_lights", "--out", NEW],
                       "light_directions.txt"),
    "ps-nan-lights": (["capture", "ps", f"{B}/nan_lights", "--out", NEW],
                      "light_directions.txt"),
    # calibrate-lights, colour
    "lights-truncated-jpeg": (["capture", "calibrate-lights", f"{B}/truncated.jpg", "--out",
                               f"{NEW}/l.txt", "--circle", "32", "32", "20"], "truncated.jpg"),
    "lights-negative-radius": (["capture", "calibrate-lights", f"{B}/sphere.jpg", "--out",
                                f"{NEW}/l.txt", "--circle", "32", "32", "-20"], "--circle"),
    "lights-empty": (["capture", "calibrate-lights", f"{B}/empty.jpg", "--out", f"{NEW}/l.txt",
                      "--circle", "32", "32", "20"], "empty.jpg"),
    "colour-calibrate-empty": (["capture", "colour", "calibrate", f"{B}/empty.dng", "--out",
                                f"{NEW}/p.json", "--report", f"{NEW}/r"], "empty.dng"),
    "colour-calibrate-bowtie": (["capture", "colour", "calibrate", DNG, "--out", f"{NEW}/p.json",
                                 "--report", f"{NEW}/r", "--chart-corners",
                                 "{bowtie}"], "corners"),
    "colour-apply-missing-keys": (["capture", "colour", "apply", f"{B}/profile_missing.json",
                                   DNG, "--out", NEW], "profile_missing.json"),
    "colour-apply-empty-profile": (["capture", "colour", "apply", f"{B}/empty.json", DNG,
                                    "--out", NEW], "empty.json"),
    # scene, abacus
    "scene-check-missing": (["scene", "check", f"{R}/nope.usda"], "nope.usda"),
    "scene-check-empty": (["scene", "check", f"{B}/empty.usda"], "empty.usda"),
    "scene-build-asset-no-equals": (["scene", "build", "--out", f"{NEW}/c.usda", "--asset",
                                     "Alfonso"], "--asset"),
    "scene-build-asset-missing": (["scene", "build", "--out", f"{NEW}/c.usda", "--asset",
                                   f"Alfonso={R}/nope.usda"], "nope.usda"),
    "scene-build-out-proc": (["scene", "build", "--out", "/proc/lightsim/c.usda"],
                             "/proc/lightsim"),
    "abacus-show-unknown": (["abacus", "show", "tallow_cnadle"], "tallow_cnadle"),
    "abacus-plot-unknown": (["abacus", "plot", "tallow_cnadle", "--out", f"{NEW}/p.png"],
                            "tallow_cnadle"),
    "abacus-export-out-proc": (["abacus", "export", "illuminant/D65", "--out",
                                "/proc/lightsim/d.csv"],
                               "/proc/lightsim"),
    "abacus-sun-latitude-95": (["abacus", "sun", "--date", "1572-06-21", "--time", "12:00",
                                "--latitude", "95"], "--latitude"),
    "abacus-sun-latitude-nan": (["abacus", "sun", "--date", "1572-06-21", "--time", "12:00",
                                 "--latitude", "nan"], "--latitude"),
    "abacus-sun-longitude-inf": (["abacus", "sun", "--date", "1572-06-21", "--time", "12:00",
                                  "--longitude", "inf"], "--longitude"),
    "abacus-sun-bad-date": (["abacus", "sun", "--date", "1572-13-40", "--time", "12:00"],
                            "1572-13-40"),
    "abacus-sun-bad-time": (["abacus", "sun", "--date", "1572-06-21", "--time", "25:99"],
                            "25:99"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_input_exits_2_naming_the_culprit_and_writes_nothing(case, work, capsys):
    argv, culprit = CASES[case]
    bowtie = ",".join(f"{v:g}" for v in np.array(
        [float(v) for v in (work / "corners.txt").read_text().split(",")]).reshape(4, 2)[
        [0, 2, 1, 3]].ravel())
    new = work / f"new_{case}"
    argv = [a.format(root=work, bowtie=bowtie, new=new) for a in argv]
    before = _snapshot(work)
    capsys.readouterr()
    try:
        code = main(argv)
    except SystemExit as stop:          # argparse's own refusals
        code = stop.code
    err = capsys.readouterr().err
    assert code == 2, f"exit {code}; stderr: {err}"
    assert culprit.format(root=work).lower() in err.lower(), err
    assert "Traceback" not in err
    after = _snapshot(work)
    changed = sorted(k for k in before.keys() | after.keys() if before.get(k) != after.get(k))
    assert not changed, f"files created, changed or removed: {changed}"


# -- generated bad numbers: every numeric option of every command -------------------------------

def _int_ok(low, high=None):
    def ok(text):
        try:
            value = int(text)
        except ValueError:
            return False
        return value >= low and (high is None or value <= high)
    return ok


def _float_ok(low=None, high=None, low_open=False, high_open=False):
    def ok(text):
        try:
            value = float(text)
        except ValueError:
            return False
        above = low is None or value > low or (not low_open and value == low)
        below = high is None or value < high or (not high_open and value == high)
        return bool(np.isfinite(value) and above and below)
    return ok


_ASSET = ["capture", "asset", MAPS, "--support", "wood", "--out", NEW]
_SUN = ["abacus", "sun", "--date", "1572-06-21", "--time", "12:00"]
# (argv without the option, option, how many values it takes, which values are allowed)
OPTIONS = [
    (["render", SCENE, "--out", NEW], "--spp", 1, _int_ok(1)),
    (["render", SCENE, "--out", NEW], "--seed", 1, _int_ok(0)),
    (["render", SCENE, "--out", NEW], "--max-depth", 1, _int_ok(-1)),
    (["render", SCENE, "--out", NEW], "--rr-depth", 1, _int_ok(1)),
    (["render", SCENE, "--out", NEW], "--rr-threshold", 1, _float_ok(0, 1, high_open=True)),
    (["render", SCENE, "--out", NEW], "--noise", 1, _float_ok(0, 1, True, True)),
    (["render", SCENE, "--out", NEW], "--time-budget", 1, _float_ok(0, low_open=True)),
    (["selftest"], "--spp", 1, _int_ok(1)),
    (["validate", SCENE, "--candidate", "builtin", "--out", NEW], "--spp", 1, _int_ok(1)),
    (["tonemap", EXR, "--out", f"{NEW}/v.png"], "--adaptation", 1,
     _float_ok(0, low_open=True)),
    (["capture", "integrate", NORMALS, "--out", NEW], "--pixel-size", 1,
     _float_ok(0, low_open=True)),
    (["capture", "integrate", NORMALS, "--out", NEW], "--prior-crossover", 1,
     _float_ok(2, low_open=True)),
    (_ASSET + ["--size-mm", "7.5"], "--size-mm", 1, _float_ok(0, low_open=True)),
    (_ASSET + ["--size-mm", "7.5", "7.5"], "--ior", 1, _float_ok(1, 3)),
    (_ASSET + ["--size-mm", "7.5", "7.5"], "--step", 1, _int_ok(1)),
    (_ASSET + ["--size-mm", "7.5", "7.5"], "--decimate", 1, _float_ok(0, 1, low_open=True)),
    (_ASSET + ["--size-mm", "7.5", "7.5"], "--panel-mm", 1, _float_ok(0, low_open=True)),
    (["capture", "ps", RIG, "--out", NEW], "--ior", 1, _float_ok(1, 3, low_open=True)),
    (["capture", "ps", RIG, "--out", NEW], "--materials", 1, _int_ok(1, 16)),
    (["capture", "synthesize", "--out", NEW], "--pitch-mm", 1, _float_ok(0, low_open=True)),
    (["capture", "synthesize", "--out", NEW], "--alpha", 1, _float_ok(0, 1, high_open=True)),
    (["capture", "synthesize", "--out", NEW, "--size", "16"], "--size", 1, _int_ok(8, 8192)),
    (["capture", "calibrate-lights", f"{B}/sphere.jpg", "--out", f"{NEW}/l.txt", "--circle",
      "32", "32"], "--circle", 1, _float_ok(0, low_open=True)),
    (_SUN, "--latitude", 1, _float_ok(-90, 90)),
    (_SUN, "--longitude", 1, _float_ok(-180, 360)),
]


def _number_texts():
    from hypothesis import strategies as st

    return st.one_of(
        st.floats(allow_nan=True, allow_infinity=True).map(repr),
        st.integers(-10**12, 10**12).map(str),
        st.sampled_from(["nan", "-nan", "inf", "-inf", "1e999", "0", "-0", "", "1,5", "0x10",
                         "one", "--", "1e-400"]))


@pytest.mark.parametrize("index", range(len(OPTIONS)),
                         ids=[f"{o[0][0]}-{o[1]}" for o in OPTIONS])
def test_generated_bad_numbers_are_refused_at_the_door(index, work, capsys):
    """Property (hypothesis): any text outside an option's range makes the command exit 2
    naming the option, before any work, with no file written."""
    from hypothesis import HealthCheck, given, settings

    argv, option, _, allowed = OPTIONS[index]
    new = work / f"new_generated_{index}"

    @settings(max_examples=30, deadline=None, derandomize=True,
              suppress_health_check=[HealthCheck.function_scoped_fixture])
    @given(_number_texts().filter(lambda text: not allowed(text)))
    def refused(text):
        before = _snapshot(work)
        capsys.readouterr()
        try:
            code = main([a.format(root=work, new=new) for a in argv] + [f"{option}={text}"])
        except SystemExit as stop:
            code = stop.code
        err = capsys.readouterr().err
        assert code == 2, (text, err)
        assert option in err and "Traceback" not in err, err
        assert _snapshot(work) == before

    refused()
