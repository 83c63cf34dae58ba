"""Tile registration (capture_pipeline.mosaic) on tiles cut from a synthetic painted panel with
known similarities, as a stand with a slightly rotating, refocusing camera would shoot them."""

import time

import numpy as np
import pytest


def _painting(seed=0):
    """A 640 x 960 linear albedo: brush strokes over a ground, modulated by a paint texture
    (:func:`capture_pipeline.synthetic.paint_texture`), without which SIFT finds too few
    keypoints."""
    from capture_pipeline.synthetic import paint_texture, painted_panel

    albedo, _ = painted_panel(640, 960, 0.25, strokes=120, seed=seed)
    return albedo * paint_texture(640, 960, seed)[..., None]


def _tiles(painting, rows=2, cols=3, size=(360, 480), seed=1, turn_deg=0.4):
    """Tiles of ``size`` (H, W) with 50 % overlap; tile 0 exactly at its nominal place, the
    others turned by up to 0.4 deg, scaled by up to 0.3 %, shifted by up to 6 px. Returns the
    tiles, their nominal offsets and the true tile-to-mosaic similarities."""
    import cv2

    rng = np.random.default_rng(seed)
    h, w = size
    tiles, offsets, truths = [], [], []
    for r in range(rows):
        for c in range(cols):
            offset = np.array([c * w / 2, r * h / 2])
            angle = np.radians(rng.uniform(-turn_deg, turn_deg))
            scale = 1 + rng.uniform(-0.003, 0.003)
            shift = rng.uniform(-6, 6, 2)
            if r == c == 0:
                angle, scale, shift = 0.0, 1.0, np.zeros(2)
            a, b = scale * np.cos(angle), scale * np.sin(angle)
            truth = np.array([[a, -b, offset[0] + shift[0]], [b, a, offset[1] + shift[1]],
                              [0, 0, 1]])
            tile = cv2.warpAffine(painting.astype(np.float32), truth[:2], (w, h),
                                  flags=cv2.INTER_CUBIC | cv2.WARP_INVERSE_MAP)
            tiles.append(tile)
            offsets.append(offset)
            truths.append(truth)
    return tiles, np.array(offsets), np.array(truths)


def _corner_error(transforms, truths, size):
    h, w = size
    corners = np.array([[0, 0, 1], [w, 0, 1], [w, h, 1], [0, h, 1]], float)
    return max(float(np.max(np.linalg.norm((corners @ t.T - corners @ s.T)[:, :2], axis=1)))
               for t, s in zip(transforms, truths))


def test_six_tiles_are_registered_to_a_third_of_a_pixel():
    """2 x 3 tiles of 360 x 480 px: every tile's corners within 0.35 px of the truth after the
    global adjustment (tile 0 anchored; measured 0.21 px, inlier RMS 0.19 px, 85-241 inliers a
    pair), against 7.5 px for the nominal offsets; along the top row the adjusted tile 2 is
    closer than the pairwise transforms composed 0 -> 1 -> 2 (measured 0.18 against 0.24 px)."""
    from capture_pipeline.mosaic import register_tiles

    tiles, offsets, truths = _tiles(_painting())
    result = register_tiles(tiles, offsets)
    nominal = np.array([[[1, 0, x], [0, 1, y], [0, 0, 1]] for x, y in offsets], float)
    error = _corner_error(result["transforms"], truths, tiles[0].shape[:2])
    print(f"registration: corners {error:.3f} px, inlier RMS {result['rms_px']:.3f} px, "
          f"inliers {[p['inliers'] for p in result['pairs']]}")
    assert error < 0.35
    assert not any(pair["weak"] for pair in result["pairs"])     # 87 inliers at least
    assert _corner_error(nominal, truths, tiles[0].shape[:2]) > 4.0
    # composing pairwise transforms along the top row (0 -> 1 -> 2) instead: tile 2 is off more
    from capture_pipeline.mosaic import match_pair

    chain = match_pair(tiles[0], tiles[1]).transform @ match_pair(tiles[1], tiles[2]).transform
    chained = _corner_error([chain], truths[2:3], tiles[0].shape[:2])
    adjusted = _corner_error(result["transforms"][2:3], truths[2:3], tiles[0].shape[:2])
    print(f"tile 2: chained {chained:.3f} px, adjusted {adjusted:.3f} px")
    assert adjusted < chained
    assert result["rms_px"] < 0.5 and all(p["model"] == "similarity" for p in result["pairs"])


def test_tiles_that_do_not_overlap_are_refused():
    from capture_pipeline.mosaic import match_pair

    painting = _painting()
    rng = np.random.default_rng(3)
    with pytest.raises(ValueError, match="do they overlap|inliers|consistent"):
        match_pair(painting[:300, :400], rng.random((300, 400, 3)), 0, 1)


def test_maps_are_composed_by_their_meaning():
    """Six tiles of albedo and normals of a panel leaning 17 deg, each tile turned by up to 3
    deg, its exposure off by up to 6 % and its normals seen by its own turned camera:
    registered on the albedo and composed, the mosaic's albedo is the panel's to 1 % (median;
    measured 1.000) and its normals to 0.3 deg (measured 0.005); not turned with their tile,
    the normals are off by 0.35 deg; the seams show no step (CIEDE2000 0.18-0.23, normals
    0.004 deg; held below 0.5 and 0.3); depth re-integrated from the mosaic's normals is the
    panel's relief to 0.0005 mm RMS."""
    import cv2

    from capture_pipeline.mosaic import compose_maps, register_tiles, rotate_normals
    from capture_pipeline.synthetic import _normals_of, painted_panel

    painting = _painting()
    _, relief = painted_panel(640, 960, 0.25, strokes=120, seed=0)
    x = np.arange(960) * 0.25
    normals = _normals_of(relief + 0.3 * x[None, :], 0.25)   # a panel leaning 17 deg sideways
    tiles, offsets, truths = _tiles(painting, turn_deg=3.0)
    rng = np.random.default_rng(7)
    maps = []
    for k, (tile, truth) in enumerate(zip(tiles, truths)):
        gain = 1.0 if k == 0 else 1 + rng.uniform(-0.06, 0.06, 3)
        seen = cv2.warpAffine(normals.astype(np.float32), truth[:2], tile.shape[1::-1],
                              flags=cv2.INTER_CUBIC | cv2.WARP_INVERSE_MAP)
        maps.append({"albedo": tile * gain,
                     "normal": rotate_normals(seen, np.linalg.inv(truth))})
    registered = register_tiles([m["albedo"] for m in maps], offsets)
    mosaic = compose_maps(maps, registered["transforms"], painting.shape[:2])
    inner = np.zeros(painting.shape[:2], bool)
    inner[20:-20, 20:-20] = True
    inner &= mosaic["mask"]
    ratio = np.median(mosaic["albedo"][inner] / painting[inner], axis=0)
    angle = np.degrees(np.arccos(np.clip(np.sum(mosaic["normal"][inner] * normals[inner],
                                                axis=1), -1, 1)))
    print(f"compose: albedo ratio {ratio}, normals {angle.mean():.3f} deg, seams "
          f"{[(s['delta_e2000'], s['normal_angle_deg']) for s in mosaic['seams']]}")
    np.testing.assert_allclose(ratio, 1.0, atol=0.01)
    assert angle.mean() < 0.3
    assert all(s["delta_e2000"] < 0.5 and s["normal_angle_deg"] < 0.3 for s in mosaic["seams"])
    # the control: the same tiles' normals resampled but not turned with their tile
    from capture_pipeline.mosaic import warp_tile

    errors = []
    for m, transform in zip(maps[1:], registered["transforms"][1:]):
        moved = warp_tile(m["normal"], transform, painting.shape[:2])
        here = np.isfinite(moved).all(axis=2) & inner
        moved = moved[here] / np.linalg.norm(moved[here], axis=1, keepdims=True)
        errors.append(np.degrees(np.arccos(np.clip(np.sum(moved * normals[here], axis=1),
                                                   -1, 1))).mean())
    print(f"normals not turned: {np.mean(errors):.3f} deg")
    assert np.mean(errors) > 3 * angle.mean()
    # depth from the mosaic's normals, against the panel's relief (mm)
    from capture_pipeline.mosaic import mosaic_depth

    depth = mosaic_depth(mosaic, 0.25)
    truth = relief + 0.3 * x[None, :]
    error = (depth - np.nanmean(depth[inner])) - (truth - truth[inner].mean())
    rms = float(np.sqrt(np.mean(error[inner] ** 2)))
    print(f"mosaic depth: RMS {rms:.4f} mm; strokes {np.ptp(relief):.3f} mm high")
    assert rms < 0.05 * np.ptp(relief)     # measured 0.0005 mm on 0.4 mm strokes


@pytest.fixture(scope="module")
def mosaic_run(tmp_path_factory):
    """Six tiles' maps folders written through the map contract (pitch 0.25 mm) and their
    mosaic made by ``lightsim capture mosaic``; the painting and the tiles file's lines."""
    import cv2

    from capture_pipeline.maps import write_map
    from capture_pipeline.mosaic import rotate_normals
    from capture_pipeline.synthetic import _normals_of, painted_panel
    from lightsim.cli import main

    tmp_path = tmp_path_factory.mktemp("mosaic")
    painting = _painting()
    _, relief = painted_panel(640, 960, 0.25, strokes=120, seed=0)
    normals = _normals_of(relief, 0.25)
    tiles, offsets, truths = _tiles(painting)
    lines = ["model: similarity", "tiles:"]
    for k, (tile, truth) in enumerate(zip(tiles, truths)):
        seen = cv2.warpAffine(normals.astype(np.float32), truth[:2], tile.shape[1::-1],
                              flags=cv2.INTER_CUBIC | cv2.WARP_INVERSE_MAP)
        write_map(tmp_path / f"tile{k}", "albedo", tile, pitch_mm=0.25)
        write_map(tmp_path / f"tile{k}", "normal", rotate_normals(seen, np.linalg.inv(truth)),
                  pitch_mm=0.25)
        lines.append(f"  - {{maps: tile{k}, offset_px: [{offsets[k][0]:g}, {offsets[k][1]:g}]}}")
    (tmp_path / "tiles.yaml").write_text("\n".join(lines) + "\n")
    out = tmp_path / "mosaic"
    assert main(["capture", "mosaic", str(tmp_path / "tiles.yaml"), "--out", str(out)]) == 0
    return {"folder": tmp_path, "out": out, "painting": painting, "lines": lines}


def test_capture_mosaic_writes_the_contract_and_a_seam_picture(mosaic_run, tmp_path, capsys):
    """`lightsim capture mosaic TILES.yaml`: six tiles' maps folders (written through the map
    contract with their pitch) to mosaic albedo, normal, mask and depth (mm: the pitch carried),
    the report's seams below 0.5 CIEDE2000, seams.png, pyramidal TIFFs and a Deep Zoom folder;
    the same tiles blended in the gradient domain; a tiles file without offsets or with an
    unknown blend is a clear error."""
    import json

    import tifffile

    from capture_pipeline.maps import read_map
    from lightsim.cli import main

    painting, lines, out = mosaic_run["painting"], mosaic_run["lines"], mosaic_run["out"]
    folder = mosaic_run["folder"]
    report = json.loads((out / "report.json").read_text())
    assert report["maps"] == ["albedo", "mask", "normal", "depth"]
    assert all(seam["delta_e2000"] < 0.5 for seam in report["seams"])
    depth, meta = read_map(out, "depth")
    assert meta["units"] == "mm" and meta["pixel_pitch_mm"] == 0.25
    albedo, _ = read_map(out, "albedo")
    tx, ty = (int(round(v)) for v in np.array(report["transforms"])[0][:2, 2])
    window = albedo[ty + 40:ty + 300, tx + 40:tx + 440]
    np.testing.assert_allclose(np.median(window / painting[40:300, 40:440], axis=(0, 1)), 1.0,
                               atol=0.01)
    assert (out / "seams.png").stat().st_size > 20_000
    with tifffile.TiffFile(out / "albedo.tif") as tiff:       # tiled, with its reductions
        assert tiff.pages[0].is_tiled and tiff.pages[0].shape[:2] == albedo.shape[:2]
        assert len(tiff.pages) >= 3
    assert (out / "deepzoom" / "viewer.html").is_file() and report["viewer"]
    (folder / "bad.yaml").write_text("tiles:\n  - {maps: tile0}\n  - {maps: tile1}\n")
    assert main(["capture", "mosaic", str(folder / "bad.yaml"), "--out",
                 str(tmp_path / "x")]) == 2
    assert "needs 'maps' (a folder) and 'offset_px'" in capsys.readouterr().err
    # the same tiles blended in the gradient domain; an unknown blend named
    (folder / "poisson.yaml").write_text("blend: poisson\n" + "\n".join(lines) + "\n")
    assert main(["capture", "mosaic", str(folder / "poisson.yaml"), "--out",
                 str(tmp_path / "poisson")]) == 0
    report = json.loads((tmp_path / "poisson" / "report.json").read_text())
    assert report["blend"].startswith("albedo gradient-domain")
    albedo, _ = read_map(tmp_path / "poisson", "albedo")
    window = albedo[ty + 40:ty + 300, tx + 40:tx + 440]
    np.testing.assert_allclose(np.median(window / painting[40:300, 40:440], axis=(0, 1)), 1.0,
                               atol=0.01)
    (folder / "typo.yaml").write_text("blend: posson\n" + "\n".join(lines[1:]) + "\n")
    assert main(["capture", "mosaic", str(folder / "typo.yaml"), "--out",
                 str(tmp_path / "y")]) == 2
    assert "blend 'posson'" in capsys.readouterr().err


def test_poisson_blending_removes_a_seams_step():
    """Two tiles of one texture, the second brighter by a ramp (+0.02 ... +0.06 across it, as a
    vignetted or drifting lamp would make it) and seamed mid-overlap: the hard composite
    steps by the ramp's value at the seam (0.03); the multi-spline Poisson blend leaves
    under 5 % of that step (measured 0.3 %) (signed mean jump across the seam against the
    texture's own), and away from the seam each tile keeps its own detail (the blend minus
    the tile is smooth)."""
    import cv2

    from capture_pipeline.mosaic.poisson import poisson_blend

    rng = np.random.default_rng(3)
    texture = cv2.GaussianBlur(rng.random((120, 300)), (0, 0), 2.0)[..., None] * [1.0, 0.8,
                                                                                    0.6]
    first, second = np.full_like(texture, np.nan), np.full_like(texture, np.nan)
    first[:, :200] = texture[:, :200]
    ramp = 0.02 + 0.04 * (np.arange(100, 300) - 100) / 200.0
    second[:, 100:] = texture[:, 100:] + ramp[None, :, None]
    labels = np.where(np.arange(300)[None, :] < 150, 0, 1).repeat(120, axis=0)
    blended = poisson_blend([first, second], labels, spacing=16)
    hard = np.where((labels == 0)[..., None], first, second)

    def step(image):
        return float(np.mean((image[:, 150] - image[:, 149]) - (texture[:, 150] -
                                                                 texture[:, 149])))

    print(f"seam step: hard {step(hard):.4f}, Poisson {step(blended):.5f}")
    assert abs(step(hard) - 0.03) < 1e-3
    assert abs(step(blended)) < 0.05 * abs(step(hard))
    detail = blended[:, :140] - first[:, :140]          # a smooth offset, not texture
    assert np.abs(np.diff(detail, axis=1)).max() < 0.01 * np.ptp(texture)


@pytest.mark.parametrize("blend", ["feather", "poisson"])
def test_mosaic_psnr_in_the_overlaps_with_vignetting_noise_and_exposure(blend):
    """Six tiles turned up to 3 deg, each vignetted (4 % darker in its corners), exposed up to
    6 % off and with 0.2 % noise: the mosaic's albedo against the painting over the overlaps
    (after one global gain) at least 40 dB PSNR (the issue's figure; measured 48.7 dB
    feathered, which averages the overlapping tiles' noise, and 47.8 dB Poisson, which keeps
    one tile per pixel)."""
    from capture_pipeline.mosaic import compose_maps, register_tiles

    painting = _painting()
    tiles, offsets, _ = _tiles(painting, turn_deg=3.0)
    rng = np.random.default_rng(7)
    h, w = tiles[0].shape[:2]
    yy, xx = np.mgrid[0:h, 0:w]
    vignetting = 1 - 0.04 * ((xx - w / 2) ** 2 + (yy - h / 2) ** 2) / ((w / 2) ** 2 +
                                                                       (h / 2) ** 2)
    maps = [{"albedo": (tile * (1.0 if k == 0 else 1 + rng.uniform(-0.06, 0.06, 3))
                        * vignetting[..., None] + rng.normal(0, 0.002, tile.shape)
                        ).astype(np.float32)} for k, tile in enumerate(tiles)]
    registered = register_tiles([m["albedo"] for m in maps], offsets)
    mosaic = compose_maps(maps, registered["transforms"], painting.shape[:2], blend=blend)
    covered = np.zeros(painting.shape[:2], int)
    for transform in registered["transforms"]:
        from capture_pipeline.mosaic import warp_tile

        covered += np.isfinite(warp_tile(np.ones((h, w), np.float32), transform,
                                         painting.shape[:2]))
    overlap = covered >= 2
    overlap[:10], overlap[-10:], overlap[:, :10], overlap[:, -10:] = False, False, False, False
    albedo = mosaic["albedo"][overlap]
    gain = np.median(painting[overlap] / albedo, axis=0)
    error = albedo * gain - painting[overlap]
    psnr = 10 * np.log10(painting.max() ** 2 / np.mean(error ** 2))
    print(f"{blend}: PSNR {psnr:.2f} dB over {overlap.mean():.0%} of the mosaic")
    assert psnr > 40.0


def _relit_reference(albedo8, normal8, light, alpha=0.2):
    """The viewer's relighting in numpy: Lambert on the decoded albedo plus a GGX lobe with
    Smith masking and Schlick's Fresnel (F0 0.04), light of irradiance pi, viewer along +z."""
    from lightsim.display import srgb_decode, srgb_encode

    a = srgb_decode(albedo8[..., :3] / 255.0)
    n = normal8 / 255.0 * 2 - 1
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    light = np.asarray(light, float)
    half = light + [0, 0, 1]
    half /= np.linalg.norm(half)
    ndl, ndv, ndh = n @ light, n[..., 2], n @ half
    a2 = alpha ** 2
    d = a2 / (np.pi * (ndh ** 2 * (a2 - 1) + 1) ** 2)
    fresnel = 0.04 + 0.96 * (1 - light @ half) ** 5

    def g1(x):
        return 2 * x / (x + np.sqrt(a2 + (1 - a2) * x * x))

    lit = (ndl > 0) & (ndv > 0)
    specular = np.where(lit, np.pi * d * fresnel * g1(np.maximum(ndl, 1e-9)) * g1(
        np.maximum(ndv, 1e-9)) / (4 * np.maximum(ndv, 1e-9)), 0.0)
    value = a * np.maximum(ndl, 0)[..., None] + specular[..., None]
    return np.round(srgb_encode(value) * 255)


def test_deep_zoom_viewer_pans_zooms_and_relights_in_a_real_browser(mosaic_run, tmp_path):
    """The mosaic's ``deepzoom/viewer.html`` served over http to headless Chromium: fitted to
    the window it asks only for tiles of a coarser level; zoomed in near a corner it fetches
    only the full-resolution tile in view; real wheel events zoom it to the full-resolution
    level; at 1:1 its albedo pixels
    are the mosaic's, and its relit pixels are Lambert + GGX of the albedo and normal maps
    computed in numpy (within 2 of 255); a drag pans it by the dragged distance; the light
    disc moves the light and the shading with it."""
    import threading
    import xml.etree.ElementTree as ElementTree

    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.actions.wheel_input import ScrollOrigin
    from selenium.webdriver.common.by import By

    from capture_pipeline.maps import read_map
    from capture_pipeline.mosaic.deepzoom import encode_layers, serve

    from tests.browser import headless_chromium

    out = mosaic_run["out"]
    mosaic = {"albedo": read_map(out, "albedo")[0], "normal": read_map(out, "normal")[0],
              "mask": read_map(out, "mask")[0].astype(bool)}
    layers = encode_layers(mosaic)
    h, w = layers["albedo"].shape[:2]
    descriptor = ElementTree.parse(out / "deepzoom" / "albedo.dzi").getroot()
    size = descriptor.find("{http://schemas.microsoft.com/deepzoom/2008}Size")
    assert (int(size.get("Width")), int(size.get("Height"))) == (w, h)
    top = int(np.ceil(np.log2(max(w, h))))
    assert sorted(int(p.name) for p in (out / "deepzoom" / "albedo_files").iterdir()
                  if p.is_dir()) == list(range(top + 1))
    assert len(list((out / "deepzoom" / "albedo_files" / str(top)).glob("*.png"))) == \
        int(np.ceil(w / 256) * np.ceil(h / 256))
    server = serve(out / "deepzoom", 0)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    browser = headless_chromium(tmp_path / "profile", "640,520")

    def settle():
        for _ in range(200):
            if browser.execute_script("return window.viewer && window.viewer.idle()"):
                return browser.execute_script("return window.viewer.state()")
            time.sleep(0.05)
        raise AssertionError("the viewer never finished loading its tiles")

    def requested_levels():
        names = browser.execute_script(
            "return performance.getEntriesByType('resource').map(e => e.name)")
        return {int(n.split("_files/")[1].split("/")[0]) for n in names if "_files/" in n}

    try:
        browser.get(f"http://127.0.0.1:{server.server_address[1]}/viewer.html")
        state = settle()
        browser.save_screenshot(str(tmp_path / "fitted.png"))
        assert state["level"] < top and top not in requested_levels()
        # a jump to 4:1 near the top-left corner: of the full-resolution level, only the
        # one tile in view is fetched
        browser.execute_script("performance.clearResourceTimings(); viewer.setView(4, 100, 100)")
        settle()
        fetched = {n.split("_files/")[1] for n in browser.execute_script(
            "return performance.getEntriesByType('resource').map(e => e.name)")
            if "_files/" in n}
        assert {f for f in fetched if f.startswith(f"{top}/")} == {f"{top}/0_0.png"}
        # from the fitted view, a real mouse wheel zooms in to the full-resolution level
        browser.execute_script("viewer.fit()")
        settle()
        canvas = browser.find_element(By.ID, "view")
        for _ in range(6):
            ActionChains(browser).scroll_from_origin(ScrollOrigin.from_element(canvas), 0,
                                                     -240).perform()
        state = settle()
        assert state["level"] == top and state["scale"] > 1.0
        # 1:1, the view's centre on whole pixels: canvas pixel (x, y) is mosaic pixel (X, Y)
        half_w, half_h = state["width"] / 2, state["height"] / 2
        cx, cy = 480 + half_w % 1, 270 + half_h % 1
        browser.execute_script(f"viewer.setView(1, {cx}, {cy})")
        settle()
        rng = np.random.default_rng(0)
        points = [(int(x), int(y)) for x, y in zip(rng.integers(20, state["width"] - 20, 24),
                                                   rng.integers(20, state["height"] - 20, 24))]
        points = [(x, y) for x, y in points if mosaic["mask"][int(y - half_h + cy),
                                                                int(x - half_w + cx)]]

        def seen(x, y):
            return browser.execute_script(f"return viewer.pixel({x}, {y})")[:3]

        for x, y in points:
            expected = layers["albedo"][int(y - half_h + cy), int(x - half_w + cx), :3]
            assert np.abs(np.array(seen(x, y)) - expected).max() <= 1
        browser.execute_script("viewer.setLayer('relit'); viewer.setLight(-0.9, 0.2)")
        settle()
        light = np.array(browser.execute_script("return viewer.state().light"))
        for x, y in points:
            X, Y = int(x - half_w + cx), int(y - half_h + cy)
            expected = _relit_reference(layers["albedo"][Y, X], layers["normal"][Y, X]
                                        .astype(float), light)
            assert np.abs(np.array(seen(x, y)) - expected).max() <= 2, (x, y)
        browser.save_screenshot(str(tmp_path / "relit.png"))
        # the light disc, dragged from its centre to its right: light from the right
        disc = browser.find_element(By.ID, "light")
        before = [seen(x, y) for x, y in points]
        ActionChains(browser).move_to_element(disc).click_and_hold().move_by_offset(
            45, 0).release().perform()
        state = settle()
        assert state["light"][0] > 0.6 and abs(state["light"][1]) < 0.1
        assert [seen(x, y) for x, y in points] != before
        # a drag pans by the dragged distance
        ActionChains(browser).move_to_element(canvas).click_and_hold().move_by_offset(
            -100, 0).release().perform()
        state = settle()
        assert abs(state["cx"] - (cx + 100)) < 1.0 and abs(state["cy"] - cy) < 1.0
    finally:
        browser.quit()
        server.shutdown()


def test_out_of_core_mosaic_matches_the_in_memory_one(mosaic_run, tmp_path, capsys):
    """The same six tiles through ``capture mosaic --memory 1MB`` (over the budget: composed
    out of core by libvips, ``capture_pipeline.mosaic.large``): the same canvas and transforms
    as in memory, its albedo within 45 dB PSNR of the in-memory mosaic's (measured 60 dB: the
    two bicubic resamplers differ) and its normals within 0.05 deg; its depth, integrated out
    of core (capture_pipeline.integration.streaming), the in-memory mosaic's within 1 % RMS of
    the relief's range; a Deep Zoom viewer written; a rerun resumes from the converted tiles
    and the integrated blocks. Poisson blending out of core is refused, named."""
    import json

    import pyvips

    from capture_pipeline.maps import read_map
    from lightsim.cli import main

    tiles = mosaic_run["folder"] / "tiles.yaml"
    out = tmp_path / "large"
    assert main(["capture", "mosaic", str(tiles), "--out", str(out), "--memory", "1MB"]) == 0
    report = json.loads((out / "report.json").read_text())
    reference = json.loads((mosaic_run["out"] / "report.json").read_text())
    assert report["out_of_core"] and report["size_px"] == reference["size_px"]
    np.testing.assert_allclose(report["transforms"], reference["transforms"], atol=1e-4)
    albedo = pyvips.Image.new_from_file(str(out / "albedo.tif")).numpy()
    expected, _ = read_map(mosaic_run["out"], "albedo")
    inside = read_map(mosaic_run["out"], "mask")[0].astype(bool)
    inside[:4], inside[-4:], inside[:, :4], inside[:, -4:] = False, False, False, False
    error = albedo[inside] - expected[inside]
    psnr = 10 * np.log10(expected[inside].max() ** 2 / np.mean(error ** 2))
    normal = pyvips.Image.new_from_file(str(out / "normal.tif")).numpy()[inside]
    angle = np.degrees(np.arccos(np.clip(np.sum(normal * read_map(
        mosaic_run["out"], "normal")[0][inside], axis=1), -1, 1)))
    with capsys.disabled():
        print(f"out of core against in memory: {psnr:.1f} dB, normals {angle.mean():.4f} deg")
    assert psnr > 45 and angle.mean() < 0.05
    assert (out / "deepzoom" / "viewer.html").is_file()
    assert (out / "deepzoom" / "normal.dzi").is_file()
    depth = pyvips.Image.new_from_file(str(out / "depth.tif")).numpy().astype(np.float64)
    expected = read_map(mosaic_run["out"], "depth")[0]
    both = inside & np.isfinite(depth) & np.isfinite(expected)
    difference = (depth - expected)[both]
    depth_rms = np.sqrt(np.mean((difference - difference.mean()) ** 2))
    with capsys.disabled():
        print(f"out-of-core depth against in memory: {depth_rms:.5f} mm RMS of "
              f"{np.ptp(expected[both]):.3f} mm")
    assert report["depth"]["units"] == "mm" and depth_rms < 0.01 * np.ptp(expected[both])
    converted = sorted((out / ".tiles").glob("tile_*"))
    blocks = sorted((out / ".tiles" / "depth").glob("block_*"))
    stamps = [p.stat().st_mtime_ns for p in converted + blocks]
    assert main(["capture", "mosaic", str(tiles), "--out", str(out), "--memory", "1MB",
                 "--force"]) == 0
    assert [p.stat().st_mtime_ns for p in converted + blocks] == stamps
    poisson = mosaic_run["folder"] / "large_poisson.yaml"
    poisson.write_text("blend: poisson\n" + tiles.read_text())
    assert main(["capture", "mosaic", str(poisson), "--out", str(tmp_path / "p"), "--memory",
                 "1MB"]) == 2
    assert "not available out of core" in capsys.readouterr().err


def test_an_out_of_core_mosaic_killed_mid_way_resumes_from_its_converted_tiles(mosaic_run,
                                                                               tmp_path):
    """SIGKILL once the first tile is converted (a real process): no product is left, and the
    same command then finishes, keeping the tiles converted before (their files untouched)."""
    import signal
    import subprocess
    import sys
    import time

    tiles, out = mosaic_run["folder"] / "tiles.yaml", tmp_path / "large"
    args = [sys.executable, "-m", "lightsim.cli", "capture", "mosaic", str(tiles), "--out",
            str(out), "--memory", "1MB"]
    first = out / ".tiles" / "tile_000_albedo.tif"
    process = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    start = time.monotonic()
    while not first.exists():
        assert process.poll() is None and time.monotonic() - start < 120, process.communicate()
        time.sleep(0.01)
    process.send_signal(signal.SIGKILL)
    process.communicate()
    assert not (out / "report.json").exists() and not (out / "albedo.tif").exists()
    converted = first.stat().st_mtime_ns
    again = subprocess.run(args, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    assert first.stat().st_mtime_ns == converted
    assert (out / "report.json").is_file() and not list(out.glob(".staging-*"))
