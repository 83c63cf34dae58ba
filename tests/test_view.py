"""``lightsim view``: the camerino's viewer opened from the file system in headless Chromium
(SwiftShader WebGL 2), its hypotheses switched, its direct light against the numpy reference
shader on the path tracer's G-buffer, its rod signal against the path tracer's scotopic
channel, its display pass against ``lightsim tonemap``'s models, its baked light against the
path tracer's full render, and the message a browser without WebGL shows."""

from __future__ import annotations

import io
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
CAMERINO = ROOT / "scenes" / "camerino.usda"
CAMERA = "/Camerino/Cameras/Visitor"
SIZE = (320, 180)
HYPOTHESES = ["museum_led", "night_candles", "day"]
BAKE = {"spp": 16, "edge_m": 0.4}      # coarser than lightsim view's default, for time
ROOM = {"walls": "plaster"}   # the corami, shown as plain metals, have their own test


@pytest.fixture(scope="module")
def viewer(tmp_path_factory):
    from lightsim.view.viewer import write_viewer

    out = tmp_path_factory.mktemp("viewer")
    result = write_viewer(CAMERINO, out, camera=CAMERA, size=SIZE, bake=BAKE,
                          hypotheses=HYPOTHESES, variants=ROOM)
    return out, result


@pytest.fixture(scope="module")
def page(viewer, tmp_path_factory):
    """One headless Chromium on the viewer for the tests that read its pixels (a browser and a
    hypothesis's shaders compiled once: SwiftShader takes about 10 s for them)."""
    from tests.browser import headless_chromium

    browser = headless_chromium(tmp_path_factory.mktemp("profile"), "400,300")
    try:
        _open(browser, viewer[0])
        yield browser
    finally:
        browser.quit()


def _show(browser, hypothesis):
    """Select a hypothesis, stop the flicker (the lights at their mean) and wait for the
    viewer to have drawn it."""
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import Select

    Select(browser.find_element(By.ID, "hypothesis")).select_by_value(hypothesis)
    box = browser.find_element(By.ID, "flicker")
    if box.is_selected():
        box.click()
    t0 = time.monotonic()
    while not browser.execute_script(
            f"return window.lightsimShown === '{hypothesis}' && "
            "window.lightsimFrames > window.lightsimShownAt + 2"):
        assert time.monotonic() - t0 < 90, f"the viewer never drew {hypothesis}"
        time.sleep(0.2)


def _radiance(browser, baked=True) -> np.ndarray:
    """(H, W, 4) the float target: linear Rec.709 cd/m^2 and scotopic cd/m^2, rows from the
    top."""
    pixels = browser.execute_script(
        f"return window.lightsimRadiance({{baked: {str(baked).lower()}}})")
    return np.array(pixels, np.float64).reshape(SIZE[1], SIZE[0], 4)[::-1]


def _hypothesis_data(out, name) -> dict:
    from lightsim.view.snapshot import viewer_data

    return viewer_data(out)["hypotheses"][name]


def _open(browser, out):
    browser.get((out / "index.html").as_uri())
    t0 = time.monotonic()
    while browser.execute_script("return window.lightsimReady || null") is None:
        assert time.monotonic() - t0 < 90, "the viewer never drew a frame"
        time.sleep(0.2)


def _canvas(browser) -> np.ndarray:
    from PIL import Image

    data = browser.execute_script(
        "return document.getElementById('view').toDataURL('image/png').split(',')[1]")
    import base64

    return np.asarray(Image.open(io.BytesIO(base64.b64decode(data))).convert("RGB"), float)


def test_the_viewer_opens_from_the_file_system_and_switches_hypotheses(viewer, tmp_path):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import Select

    from tests.browser import headless_chromium

    out, result = viewer
    assert sorted(result["hypotheses"]) == sorted(HYPOTHESES) and not result["missing"]
    browser = headless_chromium(tmp_path / "profile", "400,300")
    try:
        _open(browser, out)
        assert browser.execute_script("return window.lightsimReady") is True
        select = Select(browser.find_element(By.ID, "hypothesis"))
        select.select_by_value("museum_led")
        time.sleep(1.5)
        led = _canvas(browser)
        select.select_by_value("night_candles")
        time.sleep(1.5)
        candles = _canvas(browser)
        assert "night_candles" in browser.find_element(By.ID, "caption").text
        (tmp_path / "viewer.png").write_bytes(browser.get_screenshot_as_png())
        for image in (led, candles):
            assert image.shape[:2] == (SIZE[1], SIZE[0]) and image.mean() > 5, image.mean()
        assert np.abs(led - candles).mean() > 5          # another light, another picture
        warm = candles[..., 0].mean() > candles[..., 2].mean()
        assert warm, candles.reshape(-1, 3).mean(axis=0)  # candlelight is not shown blue
        assert "mesopic vision" in browser.find_element(By.ID, "caption").text
        select.select_by_value("day")
        time.sleep(1.5)
        day = _canvas(browser)
        assert "photopic vision" in browser.find_element(By.ID, "caption").text
        assert day.mean() > 60, day.mean()               # the sky and the sun, baked
    finally:
        browser.quit()


def test_without_webgl_the_viewer_says_so(viewer, tmp_path):
    from selenium.webdriver.common.by import By

    from tests.browser import headless_chromium

    out, _ = viewer
    browser = headless_chromium(tmp_path / "profile", "400,300",
                                extra=("--disable-webgl", "--disable-3d-apis"))
    try:
        _open(browser, out)
        assert browser.execute_script("return window.lightsimReady") == "failed"
        message = browser.find_element(By.ID, "message")
        assert message.is_displayed() and "needs WebGL 2" in message.text
        assert not browser.find_element(By.ID, "view").is_displayed()
    finally:
        browser.quit()


def _inside_the_spots(gbuffer, variants) -> np.ndarray:
    """(H, W) pixels inside every spot's cone (95 % of its cutoff): the numpy shader has no
    cones, so only there is its light the viewer's."""
    from lightsim.view.export import export_view

    inside = np.ones(gbuffer.position.shape[:2], bool)
    for spot in export_view(CAMERINO, variants, CAMERA).lights:
        towards = np.nan_to_num(gbuffer.position) - np.asarray(spot["position"])
        towards /= np.maximum(np.linalg.norm(towards, axis=2, keepdims=True), 1e-9)
        inside &= np.arccos(np.clip(towards @ np.asarray(spot["axis"]), -1, 1)) \
            < 0.95 * spot["cone"][0]
    return inside


def test_the_viewers_metals_are_the_reference_shaders(tmp_path):
    """With the corami (a layered metal, which the viewer shows as a metal of its
    normal-incidence colour: no diffuse, GGX with Schlick's Fresnel) under the museum's
    spots: the viewer's radiance against :func:`lightsim.validate.shade` with the G-buffer's
    metal F0, on the walls' pixels where albedo and normal are flat over 5 x 5 and both
    spots reach, within 0.2 % (median) and 0.5 % (90th percentile); and the page says the
    metals are approximated."""
    from scipy.ndimage import generic_filter

    from lightsim.usd.stage import open_stage
    from lightsim.usd.translate import translate_stage
    from lightsim.validate.gbuffer import render_gbuffer, scene_point_lights
    from lightsim.validate.shader import shade
    from lightsim.view.viewer import write_viewer
    from tests.browser import headless_chromium

    out = tmp_path / "viewer"
    result = write_viewer(CAMERINO, out, camera=CAMERA, size=SIZE, hypotheses=["museum_led"])
    assert "/Camerino/Looks/Walls" in result["metals"]
    assert len(set(result["metals"])) == len(result["metals"])      # each said once
    browser = headless_chromium(tmp_path / "profile", "400,300")
    try:
        _open(browser, out)
        assert "plain metals" in browser.page_source
        _show(browser, "museum_led")
        radiance = _radiance(browser, baked=False)[..., :3]
    finally:
        browser.quit()
    info = open_stage(CAMERINO, {"lighting": "museum_led"})
    gbuffer = render_gbuffer(info, translate_stage(info, CAMERA), *SIZE)
    assert np.isfinite(gbuffer.metal_f0[..., 0]).sum() > 1000       # the walls are metal
    expected = shade(gbuffer.position, gbuffer.normal, gbuffer.albedo, gbuffer.roughness,
                     gbuffer.ior, gbuffer.camera_position, scene_point_lights(info),
                     diffuse_model="coat", metal_f0=gbuffer.metal_f0)
    metal = np.isfinite(gbuffer.metal_f0[..., 0])
    normal_z = np.nan_to_num(gbuffer.normal @ np.array([0.3, 0.5, 0.8]), nan=-9.0)
    flat = (generic_filter(normal_z, np.ptp, size=5) < 0.01) & metal   # the embossing mipmapped
    ours, truth = radiance.sum(axis=2), expected.sum(axis=2)
    lit = flat & np.isfinite(truth) & (truth > 1e-3 * np.nanmax(np.where(metal, truth, 0)))
    lit &= _inside_the_spots(gbuffer, {"lighting": "museum_led"})
    ratio = ours[lit] / truth[lit]
    assert lit.sum() > 100, (lit.sum(), flat.sum(), metal.sum())
    # measured: 774 pixels, median 0.99977, 90 % within 0.16 %
    assert abs(np.median(ratio) - 1) < 0.002, np.median(ratio)
    assert np.percentile(np.abs(ratio - 1), 90) < 0.005


def test_the_validation_loop_measures_what_the_bake_brings(viewer, tmp_path):
    """``lightsim view --snapshot``'s files through ``lightsim validate``: by candlelight the
    viewer with its baked light is at most 0.65 of the point lights' CIEDE2000 from the path
    tracer's full render, and within 25 % of its median luminance, while against the direct
    light alone the point lights are the closer (measured at this size, 16 rays a vertex,
    truths at 16 spp: mean CIEDE2000 5.4 against 9.3, median ratio 1.13 against 0.63)."""
    from lightsim.validate.tool import ValidationSettings, validate_scene
    from lightsim.view.snapshot import snapshot_viewer

    out, _ = viewer
    figures = {}
    for baked in (True, False):
        [exr] = snapshot_viewer(out, tmp_path / f"snap_{baked}", ["night_candles"], baked)
        assert exr.with_suffix(".png").is_file()
        report = validate_scene(CAMERINO, str(exr), tmp_path / f"validation_{baked}",
                                {"lighting": "night_candles", **ROOM}, CAMERA,
                                ValidationSettings(spp=16, resolution=SIZE),
                                truths_from=tmp_path / "validation_True")
        figures[baked] = report["ground_truths"]
    # the second candidate reused the first's truths: the same pixels
    from lightsim.exr import read_render_exr

    for name in ("direct", "full"):
        first, second = (read_render_exr(tmp_path / f"validation_{b}" / f"truth_{name}.exr")[0]
                         for b in (True, False))
        np.testing.assert_array_equal(first["Y"], second["Y"])
    full, full_point = figures[True]["full"], figures[False]["full"]
    assert full["delta_e2000"]["mean"] < 0.65 * full_point["delta_e2000"]["mean"], (
        full["delta_e2000"], full_point["delta_e2000"])
    assert 0.8 < full["luminance_ratio"]["median"] < 1.25, (full["luminance_ratio"],
                                                             full_point["luminance_ratio"])
    assert figures[False]["direct"]["delta_e2000"]["mean"] < \
        figures[True]["direct"]["delta_e2000"]["mean"]


def test_a_snapshot_of_an_unknown_hypothesis_is_refused(viewer, tmp_path):
    from lightsim.errors import SceneError
    from lightsim.view.snapshot import snapshot_viewer

    out, _ = viewer
    with pytest.raises(SceneError, match="no hypothesis night_lanterns"):
        snapshot_viewer(out, tmp_path, ["night_lanterns"])
    with pytest.raises(SceneError, match="not a lightsim viewer folder"):
        snapshot_viewer(tmp_path, tmp_path)


def test_a_luminaires_distribution_is_the_path_tracers(tmp_path):
    """A measured luminaire (an asymmetric IES table, turned 30 deg about its axis) over a grey
    floor, seen from above: the viewer's direct light against the path tracer's (max depth 2,
    its goniometric emitter) pixel by pixel, median within 1 %, 90 % of the pixels within 3 %.
    Its C = 0 and C = 180 sides differ by 1.5x, so a mirrored or unturned frame fails."""
    from pxr import Usd

    from lightsim.exr import read_render_exr
    from lightsim.render import RenderSettings, render_channels
    from lightsim.view.snapshot import snapshot_viewer
    from lightsim.view.viewer import write_viewer
    from tests.test_luminaires import SYMMETRIC, _luminaire_stage, write_ies
    from tests.usd_builders import camera

    ies = write_ies(tmp_path / "spot.ies", *SYMMETRIC["none"])
    scene = _luminaire_stage(tmp_path, ies, None, 16)
    stage = Usd.Stage.Open(str(scene))
    camera(stage, "/World/Eye", (0.0, 2.4, 0.0), (-90.0, 0.0, 0.0), focal=18.0,
           aperture=(36.0, 36.0))
    stage.Save()
    size = (160, 160)
    write_viewer(scene, tmp_path / "viewer", camera="/World/Eye", size=size)
    [exr] = snapshot_viewer(tmp_path / "viewer", tmp_path / "snap", baked=False)
    ours = read_render_exr(exr)[0]["Y"].astype(float)
    channels, _ = render_channels(scene, None, "/World/Eye", RenderSettings(
        spp=64, pass_spp=64, resolution=size, max_depth=2), vision=False)
    truth = channels[..., 1].astype(float)
    lit = truth > 0.05 * truth.max()
    ratio = ours[lit] / truth[lit]
    assert lit.sum() > 5000
    assert abs(np.median(ratio) - 1) < 0.01, np.median(ratio)
    assert np.percentile(np.abs(ratio - 1), 90) < 0.03, np.percentile(np.abs(ratio - 1), 90)


def test_a_scene_whose_texture_is_missing_is_refused_before_writing(tmp_path):
    """A candle over a plane whose albedo texture does not exist: exit 2 naming the shader
    prim and the file, no output folder."""
    import subprocess
    import sys

    _candle_over_a_textured_plane(tmp_path / "missing.usda", "nowhere.png", 1.0, 1.5)
    result = subprocess.run([sys.executable, "-m", "lightsim.cli", "view",
                             str(tmp_path / "missing.usda"), "--out", str(tmp_path / "out")],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 2, result.stderr
    assert "nowhere.png" in result.stderr and "/World/Looks/Paint/Albedo" in result.stderr
    assert not (tmp_path / "out").exists()


def _candle_over_a_textured_plane(path: Path, texture_file: str, half_size: float,
                                  camera_height: float, candle_at=(0.0, 0.0, 0.0)) -> Path:
    """A floor plane (``half_size`` m) whose albedo is ``texture_file``, a beeswax candle at
    ``candle_at`` and a camera ``camera_height`` above the plane looking down."""
    from pxr import Sdf, UsdGeom, UsdLux, UsdShade

    from tests.usd_builders import camera, new_stage, plane, preview_material

    stage = new_stage(path)
    material, shader = preview_material(stage, "/World/Looks/Paint")
    texture = UsdShade.Shader.Define(stage, "/World/Looks/Paint/Albedo")
    texture.CreateIdAttr("UsdUVTexture")
    texture.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(Sdf.AssetPath(texture_file))
    texture.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
    shader.GetInput("diffuseColor").ConnectToSource(texture.ConnectableAPI(), "rgb")
    plane(stage, "/World/Floor", half_size, material=material, st=True)
    camera(stage, "/World/Camera", (0.0, camera_height, 0.0), (-90.0, 0.0, 0.0))
    light = UsdLux.SphereLight.Define(stage, "/World/Candle")
    light.CreateRadiusAttr(0.01)
    light.GetPrim().CreateAttribute("abacus:source", Sdf.ValueTypeNames.String).Set(
        "candle/beeswax")
    UsdGeom.XformCommonAPI(light).SetTranslate(tuple(candle_at))
    stage.Save()
    return path


def _painting_on_the_floor(folder: Path) -> Path:
    """A 1 m square painting lying on the floor (a 2048-px albedo of smooth colour and a fine
    grain), a candle beside it, a camera 6 m above it looking down."""
    from tests.usd_builders import write_png

    y, x = np.mgrid[0:2048, 0:2048] / 2048.0
    grain = 0.1 * np.sin(2 * np.pi * 96 * x) * np.sin(2 * np.pi * 80 * y)
    write_png(folder / "albedo.png", np.stack([0.5 + 0.3 * x + grain, 0.3 + 0.4 * y + grain,
                                                0.4 + 0.2 * np.cos(6 * x) + grain], axis=2))
    return _candle_over_a_textured_plane(folder / "floor.usda", "./albedo.png", 0.5, 6.0,
                                         (0.9, 0.6, 0.0))


def test_a_painting_far_away_keeps_a_small_level_of_its_texture_on_the_gpu(tmp_path):
    """The viewer holds the level of a texture's pyramid its distance needs: from 6 m the
    2048-px painting is 256 px on the GPU, 1/64 of the texels, from 2 m 512 px, and the
    picture is the one the full texture gives (the painting's pixels within 0.5 % RMS, its
    mean within 0.3 %); walked up to 0.5 m above it, the viewer loads the 2048-px level."""
    from lightsim.view.viewer import write_viewer
    from tests.browser import headless_chromium

    out = tmp_path / "viewer"
    write_viewer(_painting_on_the_floor(tmp_path), out, size=SIZE)
    from scipy.ndimage import binary_erosion

    from lightsim.view.snapshot import viewer_data

    (key, pyramid), = viewer_data(out)["textures"].items()
    assert [max(s) for s in pyramid["sizes"]] == [256, 512, 1024, 2048]
    pictures = {}
    for lod in ("", "?lod=full"):
        browser = headless_chromium(tmp_path / f"profile{lod[5:]}", "400,300")
        try:
            browser.get((out / "index.html").as_uri() + lod)
            t0 = time.monotonic()
            while browser.execute_script("return window.lightsimReady || null") is None:
                assert time.monotonic() - t0 < 90, "the viewer never drew a frame"
                time.sleep(0.2)
            for place, origin in (("far", [0.0, 6.0, 0.0]), ("middle", [0.0, 2.0, 0.0]),
                                  ("near", [0.0, 0.5, 0.0])):
                browser.execute_script(f"window.lightsimLookFrom({origin}, [0, 0, 0])")
                t0 = time.monotonic()
                while browser.execute_script(
                        "return Object.values(window.lightsimTextureLevels())"
                        ".some((r) => r.pending !== null)"):
                    assert time.monotonic() - t0 < 30, "the level never loaded"
                    time.sleep(0.2)
                levels = browser.execute_script("return window.lightsimTextureLevels()")
                pictures[place, lod] = (_radiance(browser)[..., :3].sum(axis=2),
                                        max(levels[key]["size"]))
        finally:
            browser.quit()
    # from 2 m the painting's diagonal spans 487 pixels of the 180-px-high view: 512 px
    assert [pictures[p, ""][1] for p in ("far", "middle", "near")] == [256, 512, 2048]
    assert {pictures[p, "?lod=full"][1] for p in ("far", "middle", "near")} == {2048}
    for place in ("far", "middle", "near"):
        ours, full = pictures[place, ""][0], pictures[place, "?lod=full"][0]
        seen = full > 0                                   # the painting, or the flame
        painting = binary_erosion(seen & (full < 100 * np.median(full[seen])), iterations=2)
        assert painting.sum() > 2000, painting.sum()
        assert ours[painting].mean() == pytest.approx(full[painting].mean(), rel=0.003)  # 0.17 %
        rms = np.sqrt(np.mean((ours[painting] / full[painting] - 1) ** 2))
        assert rms < 0.005, (place, rms)  # measured 0.28 % from 6 m


def test_a_captured_paintings_own_mip_levels_are_the_viewers(tmp_path):
    """A texture with the capture chain's mip files beside it (``write_mip_pngs``: a 3000-px
    albedo, too large for the viewer's 2048) is shown from its own levels: 1500, 750, 375
    and 187 px (the viewer's halving of it fitted to 2048 would give 2048 ... 256), each the
    file's pixels; a level a foreign tool rewrote (uniform 0.25 grey) is the one shown."""
    import base64

    from PIL import Image

    from capture_pipeline.asset.pyramid import write_mip_pngs
    from lightsim.view.snapshot import viewer_data
    from lightsim.view.viewer import write_viewer

    y, x = np.mgrid[0:3000, 0:3000] / 3000.0
    colour = np.stack([0.2 + 0.6 * x, 0.3 + 0.4 * y, 0.5 + 0.3 * np.sin(9 * x * y)], axis=2)
    names = write_mip_pngs(tmp_path / "albedo.png", np.round(colour * 255).astype(np.uint8),
                           srgb=True)
    assert names == [f"albedo_mip{n}.png" for n in range(1, 5)]
    grey = round((1.055 * 0.25 ** (1 / 2.4) - 0.055) * 255)
    Image.fromarray(np.full((375, 375, 3), grey, np.uint8)).save(tmp_path / "albedo_mip3.png")
    scene = _candle_over_a_textured_plane(tmp_path / "floor.usda", "./albedo.png", 0.5, 2.0,
                                          (0.9, 0.6, 0.0))
    write_viewer(scene, tmp_path / "viewer", size=SIZE)
    (_, pyramid), = viewer_data(tmp_path / "viewer")["textures"].items()
    assert [max(s) for s in pyramid["sizes"]] == [187, 375, 750, 1500]

    def decoded(uri):
        return np.asarray(Image.open(io.BytesIO(base64.b64decode(uri.split(",", 1)[1]))), int)

    for level, uri in zip((4, 3, 2, 1), pyramid["levels"]):
        written = np.asarray(Image.open(tmp_path / f"albedo_mip{level}.png"), int)
        assert np.abs(decoded(uri) - written).max() <= 1, level


def test_texture_levels_are_averaged_in_linear_light_and_written_once(viewer):
    """A pixel checkerboard of linear 0 and 1 halves to linear 0.5, which sRGB encodes as
    1.055 * 0.5^(1/2.4) - 0.055 = 0.7354 (188 of 255; averaged as encoded it would be 128);
    a data map (a normal map) halves as it is (128). In the camerino's viewer, the wood that
    ten meshes share, in every hypothesis, is one pyramid."""
    import base64

    from PIL import Image

    from lightsim.view.export import texture_pyramid
    from lightsim.view.snapshot import viewer_data

    board = np.indices((1024, 1024)).sum(axis=0) % 2
    image = np.repeat(board[..., None], 3, axis=2).astype(float)

    def decoded(uri):
        return np.asarray(Image.open(io.BytesIO(base64.b64decode(uri.split(",", 1)[1]))))

    for colour, expected in ((True, 188), (False, 128)):
        pyramid = texture_pyramid(image, colour)
        assert pyramid["sizes"] == [[256, 256], [512, 512], [1024, 1024]]
        assert np.ptp(decoded(pyramid["levels"][-1])) == 255
        for level in pyramid["levels"][:-1]:
            assert np.all(np.abs(decoded(level).astype(int) - expected) <= 1)
    out, _ = viewer
    data = viewer_data(out)
    uses = [m[slot] for h in data["hypotheses"].values() for m in h["materials"]
            for slot in ("albedoMap", "normalMap") if slot in m]
    assert set(uses) == set(data["textures"])
    assert max(uses.count(key) for key in uses) >= 10 * len(data["hypotheses"])


def test_the_baked_metals_carry_the_first_moment_of_their_light(viewer):
    """In the baked viewer every metal mesh (the gilt frames) has ``_MOMENTX/Y/Z`` beside its
    irradiance (what its shader reflects from the mirror direction), and no other mesh does."""
    import base64
    import json as json_module
    import struct

    from lightsim.view.snapshot import viewer_data

    out, _ = viewer
    hypothesis = viewer_data(out)["hypotheses"]["night_candles"]
    glb = base64.b64decode(hypothesis["glb"])
    length = struct.unpack_from("<I", glb, 12)[0]
    document = json_module.loads(glb[20:20 + length])
    metals = {str(i) for i, m in enumerate(hypothesis["materials"]) if m.get("metalF0")}
    assert metals
    for mesh in document["meshes"]:
        names = set(mesh["primitives"][0]["attributes"])
        assert ({"_MOMENTX", "_MOMENTY", "_MOMENTZ"} <= names) == (mesh["name"] in metals), \
            (mesh["name"], names)


# The tests that read the shared page: last, for its browser draws until the module ends.
def test_the_viewers_direct_light_is_the_reference_shaders(page):
    """The viewer's radiance (its float target, before tone mapping) against
    :func:`lightsim.validate.shader.shade` (its coat model, the viewer's) on the path tracer's
    G-buffer (the same camera, the same materials and lights), under the museum's LED spots: on every pixel of a flat
    material inside both spots' cones, within 0.2 % (median) and 0.5 % (90th percentile)."""
    from lightsim.usd.stage import open_stage
    from lightsim.usd.translate import translate_stage
    from lightsim.validate.gbuffer import render_gbuffer, scene_point_lights
    from lightsim.validate.shader import shade

    _show(page, "museum_led")
    radiance = _radiance(page, baked=False)[..., :3]
    info = open_stage(CAMERINO, {"lighting": "museum_led", **ROOM})
    translation = translate_stage(info, CAMERA)
    gbuffer = render_gbuffer(info, translation, *SIZE)
    lights = scene_point_lights(info)
    expected = shade(gbuffer.position, gbuffer.normal, gbuffer.albedo, gbuffer.roughness,
                     gbuffer.ior, gbuffer.camera_position, lights, diffuse_model="coat",
                     metal_f0=gbuffer.metal_f0)
    # pixels of flat materials (the albedo constant over their 5 x 5 neighbourhood: a
    # texture's detail is sampled differently by a mip-mapped GPU and the point-sampled
    # G-buffer), lit (inside both shaders' light: the numpy shader has no cones)
    from scipy.ndimage import generic_filter

    albedo = np.nan_to_num(gbuffer.albedo.sum(axis=2), nan=-1.0)
    flat = generic_filter(albedo, np.ptp, size=5) < 1e-4
    ours, truth = radiance.sum(axis=2), expected.sum(axis=2)
    lit = flat & np.isfinite(truth) & (truth > 0.05 * np.nanmax(truth))
    lit &= _inside_the_spots(gbuffer, {"lighting": "museum_led", **ROOM})
    ratio = ours[lit] / truth[lit]
    assert lit.sum() > 200
    # measured: median 1.00001, 5th to 95th percentile 0.9998 to 1.0001
    assert abs(np.median(ratio) - 1) < 0.002
    assert np.percentile(np.abs(ratio - 1), 90) < 0.005


@pytest.mark.parametrize("hypothesis", ["night_candles", "day"])
def test_the_display_pass_is_lightsim_tonemaps_model(viewer, page, hypothesis):
    """The canvas against :func:`lightsim.perception.models.perceive` and
    :func:`lightsim.perception.display.encode_display` run in numpy on the viewer's own float
    target (colour and scotopic luminance), at the viewer's adaptation: the mesopic model by
    candlelight (the rods' signal from the alpha channel), the photopic one by day; within one
    8-bit level on average, three on 99 % of the pixels."""
    from lightsim.exr import XYZ_TO_REC709
    from lightsim.perception.display import encode_display
    from lightsim.perception.models import Adaptation, perceive

    display = _hypothesis_data(viewer[0], hypothesis)["display"]
    _show(page, hypothesis)
    radiance = _radiance(page)
    canvas = _canvas(page)
    assert display["model"] == {"night_candles": "mesopic", "day": "photopic"}[hypothesis]
    adaptation = Adaptation(display["adaptation_cd_m2"], display["scotopic_adaptation_cd_m2"],
                            tuple(display["white_xy"]), "given")
    xyz = radiance[..., :3] @ np.linalg.inv(XYZ_TO_REC709).T
    shown, parameters = perceive(xyz, radiance[..., 3], display["model"], adaptation)
    expected = encode_display(shown).astype(float)
    difference = np.abs(canvas - expected)
    assert difference.mean() < 1.0 and np.percentile(difference, 99) <= 3, (
        difference.mean(), np.percentile(difference, 99))
    if hypothesis == "night_candles":
        assert parameters["m"] == pytest.approx(display["m"], rel=1e-6)
        no_rods, _ = perceive(xyz, 0 * radiance[..., 3], "mesopic", adaptation)
        assert np.abs(encode_display(no_rods) - expected).mean() > 1.0   # the rods show


@pytest.mark.parametrize("hypothesis", ["museum_led", "night_candles"])
def test_the_viewers_rod_signal_is_the_path_tracers(page, hypothesis):
    """Scotopic over photopic luminance of the viewer's direct light (its alpha channel: each
    light's scotopic intensity, each material's scotopic albedo under it) against the spectral
    path tracer's ``scotopic.Y`` over ``Y`` with direct light alone, summed over the pixels
    both light: within 2 %."""
    from lightsim.render import RenderSettings, render_channels

    _show(page, hypothesis)
    radiance = _radiance(page, baked=False)
    channels, _ = render_channels(CAMERINO, {"lighting": hypothesis, **ROOM}, CAMERA,
                                  RenderSettings(spp=32, pass_spp=32, resolution=SIZE,
                                                 max_depth=2))
    ours_y = radiance[..., :3] @ np.array([0.2126, 0.7152, 0.0722])
    truth_y, truth_s = channels[..., 1].astype(float), channels[..., 3].astype(float)
    lit = (ours_y > 0.02 * np.percentile(ours_y, 99)) & (truth_y > 0) & np.isfinite(truth_s)
    ours = radiance[..., 3][lit].sum() / ours_y[lit].sum()
    truth = truth_s[lit].sum() / truth_y[lit].sum()
    assert ours == pytest.approx(truth, rel=0.02), (ours, truth)
