"""The whole chain on a synthetic painted panel rendered with Mitsuba: frames -> `capture run`
-> the asset hung in the camerino -> rendered by day and by candlelight, against the panel's
own maps taken through the same asset and scene (`capture_pipeline.synthetic`)."""

import json

import numpy as np
import pytest

from lightsim.cli import main


@pytest.fixture(scope="module")
def chain(tmp_path_factory):
    """A matte (Lambertian) panel: photometric stereo's albedo is then the reflectance itself,
    so the captured and the true asset can be compared through the renderer."""
    from capture_pipeline.synthetic import render_capture_session

    folder = tmp_path_factory.mktemp("chain")
    facts = render_capture_session(folder / "session", size_px=(72, 96), alpha=0.0, seed=3)
    assert main(["capture", "run", facts["session"], "--out", str(folder / "run")]) == 0
    return folder, facts


def _angles(a, b):
    return np.degrees(np.arccos(np.clip(np.sum(a * b, axis=2), -1, 1)))


def test_capture_run_recovers_the_panel(chain):
    """Against the maps the frames were rendered from: normals 0.7 deg mean (measured 0.53),
    relief within 4 % RMS of its range (measured 0.0124 of 0.461 mm, 2.7 %), albedo within
    6 % (measured 2 to 4 % low)."""
    from capture_pipeline.maps import read_map

    folder, facts = chain
    run, truth = folder / "run", folder / "session" / "truth"
    mask, _ = read_map(run / "ps", "mask")
    inner = mask.copy()
    inner[:2], inner[-2:], inner[:, :2], inner[:, -2:] = False, False, False, False
    normals = _angles(read_map(run / "ps", "normal")[0], read_map(truth, "normal")[0])
    assert normals[inner].mean() < 0.7
    depth, meta = read_map(run / "integration", "depth")
    true_depth, _ = read_map(truth, "depth")
    assert meta["units"] == "mm"
    error = (depth - depth[inner].mean()) - (true_depth - true_depth[inner].mean())
    assert np.sqrt(np.mean(error[inner] ** 2)) < 0.04 * np.ptp(true_depth)
    albedo, true_albedo = read_map(run / "ps", "albedo")[0], read_map(truth, "albedo")[0]
    ratio = np.median(albedo[inner] / true_albedo[inner], axis=0)
    np.testing.assert_allclose(ratio, 1.0, atol=0.06)
    print(f"chain: normals {normals[inner].mean():.3f} deg, relief RMS "
          f"{np.sqrt(np.mean(error[inner] ** 2)):.4f} mm of {np.ptp(true_depth):.3f}, albedo "
          f"ratio {ratio}")


def _lab(xyz, white_y):
    import colour

    white = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"]
    return colour.XYZ_to_Lab(xyz / white_y, white)


@pytest.fixture(scope="module")
def varnished_chain(tmp_path_factory):
    """The panel under a GGX 0.25 varnish of index 1.55, as the issue's chain test asks."""
    from capture_pipeline.synthetic import render_capture_session

    folder = tmp_path_factory.mktemp("varnished")
    facts = render_capture_session(folder / "session", size_px=(72, 96), alpha=0.25, seed=3)
    assert main(["capture", "run", facts["session"], "--out", str(folder / "run")]) == 0
    return folder, facts


def test_a_varnished_panels_albedo_is_the_light_its_coat_lets_through(varnished_chain):
    """Photometric stereo's albedo of the varnished panel is its base reflectance times the
    coat's transmission at the rig (:mod:`capture_pipeline.ps.varnish`), computed here from the
    true normals and roughness: within 5 % (measured 2.5 to 4 % high; 0.69 of the base). The
    stage's own transmission, from its fitted lobe (alpha 0.279 for 0.25), is within 6 % of the
    true one (measured 0.662 for 0.691), and the asset divides it out for lightsim alone.
    Normals 0.8 deg mean from the truth (measured 0.68: the highlights cost the black strokes
    most), relief within 8 % RMS of its range (measured 0.032 of 0.461 mm, 7.0 %)."""
    from capture_pipeline.maps import read_map
    from capture_pipeline.ps.manifest import manifest_layout
    from capture_pipeline.ps.tiled import lights_at
    from capture_pipeline.ps.varnish import rig_transmission

    folder, facts = varnished_chain
    run, truth = folder / "run", folder / "session" / "truth"
    normals = read_map(truth, "normal")[0]
    h, w = normals.shape[:2]
    layout = manifest_layout(folder / "session" / "rig.json")
    view, unit, factor = lights_at({**layout, "layout": layout, "size": (w, h)},
                                   slice(None), slice(None))
    coat = rig_transmission(normals, view, unit, factor, facts["alpha"], facts["ior"])
    inner = (slice(2, -2), slice(2, -2))
    angles = _angles(read_map(run / "ps", "normal")[0], normals)[inner]
    assert angles.mean() < 0.8
    depth, true_depth = read_map(run / "integration", "depth")[0][inner], \
        read_map(truth, "depth")[0][inner]
    error = (depth - depth.mean()) - (true_depth - true_depth.mean())
    assert np.sqrt(np.mean(error**2)) < 0.08 * np.ptp(true_depth)
    seen = read_map(truth, "albedo")[0] * coat[..., None]
    albedo, meta = read_map(run / "ps", "albedo")
    ratio = np.median((albedo[inner] / seen[inner]).reshape(-1, 3), axis=0)
    np.testing.assert_allclose(ratio, 1.0, atol=0.05)
    assert abs(meta["varnish"]["transmission"] / coat[inner].mean() - 1) < 0.06
    report = json.loads((run / "asset" / "report.json").read_text())
    assert report["varnish"]["transmission"] == meta["varnish"]["transmission"]
    print(f"varnished: albedo over base x transmission {ratio}, transmission "
          f"{meta['varnish']['transmission']} (true {coat[inner].mean():.4f})")


def _as_photographed(asset, alpha: float) -> None:
    """The true asset with the synthetic panel's own BSDF: a varnish of one roughness over the
    base (roughplastic), its roughness texture replaced by the scalar sqrt(alpha)."""
    from pxr import Usd, UsdShade

    stage = Usd.Stage.Open(str(asset))
    surface = UsdShade.Shader(stage.GetPrimAtPath("/Painting/Looks/Paint/PreviewSurface"))
    surface.GetInput("roughness").DisconnectSource()
    surface.GetInput("roughness").Set(float(np.sqrt(alpha)))
    stage.Save()


def _without_the_coat(asset) -> None:
    """The captured asset as another client sees it: its UsdPreviewSurface alone."""
    from pxr import Usd

    stage = Usd.Stage.Open(str(asset))
    material = stage.GetPrimAtPath("/Painting/Looks/Paint")
    for name in ("bsdf", "roughness", "coatIor", "coatTransmission"):
        material.RemoveProperty(f"lightsim:{name}")
    stage.Save()


@pytest.mark.parametrize("lighting", ["day", "night_candles"])
def test_the_captured_painting_in_the_camerino_looks_like_the_true_one(varnished_chain, tmp_path,
                                                                      lighting):
    """The varnished panel's captured asset and the panel itself (its true maps under its own
    varnish), hung in Alfonso's frame and rendered from the painting camera (64 spp, the same
    seed): CIEDE2000 between the two renders' 6 x 6 pixel block means over the painting, mean
    below 1.5 (measured 0.84 by day, 0.73 by candlelight). Rendered from its UsdPreviewSurface
    alone (principled: Lambertian albedo, no coat) the captured painting is 12 % too bright by
    candlelight, CIEDE2000 2.7: the coat's transmission falls off towards grazing light.
    Two renders of one asset with different seeds differ by about 2 by day and 0.7 by
    candlelight (measured on the matte panel): Monte Carlo noise. The walls are plaster,
    whose floor is the lowest (with the corami's glossy varnish it is 2.3 by day and 0.85 by
    candlelight)."""
    from capture_pipeline.asset.painting import write_painting_asset
    from capture_pipeline.colour.ciede2000 import delta_E_CIE2000
    from lightsim.render import RenderSettings, render_channels

    folder, facts = varnished_chain
    scene_dir = tmp_path / "scene"
    (scene_dir / "assets").mkdir(parents=True)
    write_painting_asset(folder / "session" / "truth", scene_dir / "assets" / "truth", "wood",
                         facts["size_mm"])
    _as_photographed(scene_dir / "assets" / "truth" / "painting.usda", facts["alpha"])
    import shutil

    names = ["truth", "captured"] + (["uncoated"] if lighting == "night_candles" else [])
    for name in names[1:]:
        shutil.copytree(folder / "run" / "asset", scene_dir / "assets" / name)
    if "uncoated" in names:
        _without_the_coat(scene_dir / "assets" / "uncoated" / "painting.usda")
    images = {}
    for name in names:
        scene = scene_dir / f"{name}.usda"
        assert main(["scene", "build", "--out", str(scene), "--asset",
                     f"Alfonso=./assets/{name}/painting.usda"]) == 0
        channels, _ = render_channels(scene, {"lighting": lighting, "walls": "plaster"},
                                      "/Camerino/Cameras/PaintingDetail",
                                      RenderSettings(spp=64, pass_spp=64, resolution=(96, 64),
                                                     seed=1), vision=False)
        images[name] = channels[..., :3].astype(np.float64)
    # the painting: 984 x 735 mm in a view 1.31 m wide: its middle, in 4 x 8 blocks
    crop = (slice(20, 44), slice(24, 72))

    def blocks(image):
        return image[crop].reshape(4, 6, 8, 6, 3).mean(axis=(1, 3))

    white = np.percentile(images["truth"][..., 1][crop], 99)
    differences = {name: delta_E_CIE2000(_lab(blocks(images["truth"]), white),
                                         _lab(blocks(images[name]), white))
                   for name in names[1:]}
    print(f"{lighting}: CIEDE2000 of block means, " + ", ".join(
        f"{name} mean {d.mean():.2f} max {d.max():.2f}" for name, d in differences.items()))
    assert differences["captured"].mean() < 1.5
    if "uncoated" in differences:
        assert differences["uncoated"].mean() > 2.0


def _run_with_and_without(tmp_path, key: str) -> None:
    """``capture run`` of ``tmp_path/session/session.yaml`` into ``with/``, and of a copy
    without its ``key`` line into ``without/``."""
    session = tmp_path / "session" / "session.yaml"
    plain = session.with_name(f"no_{key}.yaml")
    plain.write_text("".join(line for line in session.read_text().splitlines(keepends=True)
                             if not line.startswith(f"{key}:")))
    assert main(["capture", "run", str(session), "--out", str(tmp_path / "with")]) == 0
    assert main(["capture", "run", str(plain), "--out", str(tmp_path / "without")]) == 0


def test_the_colour_stage_undoes_the_cameras_crosstalk(tmp_path):
    """Frames taken by a camera whose filters overlap (``CAMERA_CROSSTALK``) with a
    ColorChecker shot by it: the session's colour stage profiles the chart (root-polynomial,
    chart CIEDE2000 0.03 mean) and takes the frames to linear sRGB before photometric stereo.
    The albedo's CIEDE2000 from the truth: median 0.79 with the stage, 3.31 without (the means
    are higher: the black strokes' noise in Lab); its grey scale kept (2-4 % low)."""
    import colour

    from capture_pipeline.colour.ciede2000 import delta_E_CIE2000
    from capture_pipeline.maps import read_map
    from capture_pipeline.synthetic import CAMERA_CROSSTALK, render_capture_session

    facts = render_capture_session(tmp_path / "session", size_px=(72, 96), alpha=0.0, seed=3,
                                   crosstalk=CAMERA_CROSSTALK)
    _run_with_and_without(tmp_path, "colour")
    chart = json.loads((tmp_path / "with" / "colour" / "colour.json").read_text())
    assert chart["chart_delta_e2000"]["mean"] < 0.5
    srgb = colour.RGB_COLOURSPACES["sRGB"]

    def lab(rgb):
        return colour.XYZ_to_Lab(colour.RGB_to_XYZ(rgb, srgb, apply_cctf_decoding=False),
                                 srgb.whitepoint)

    inner = (slice(2, -2), slice(2, -2))
    truth = read_map(facts["truth"], "albedo")[0][inner]
    errors = {}
    for name in ("with", "without"):
        albedo = read_map(tmp_path / name / "ps", "albedo")[0][inner]
        errors[name] = np.median(delta_E_CIE2000(lab(truth), lab(albedo)))
    ratio = np.median(read_map(tmp_path / "with" / "ps", "albedo")[0][inner] / truth,
                      axis=(0, 1))
    print(f"colour stage: albedo CIEDE2000 median {errors}, ratio {ratio}")
    assert errors["with"] < 1.5 and errors["without"] > 2.5 * errors["with"]
    np.testing.assert_allclose(ratio, 1.0, atol=0.06)


def test_a_chrome_sphere_calibrates_the_lights_of_a_session(tmp_path):
    """A dome of 12 distant lights with a mirror ball shot under each instead of known
    directions (`render_sphere_session`): the session's lights stage finds every direction
    within 1.5 deg (measured 0.15-1.18), and the panel's normals come out 2 deg from the truth
    (measured 1.32 mean, robust least squares) with its albedo within 3 % (measured 0.99-1.00);
    depth is in pixels (a DiLiGenT folder has no pitch) and the asset converts it."""
    from capture_pipeline.maps import read_map
    from capture_pipeline.synthetic import render_sphere_session

    facts = render_sphere_session(tmp_path / "session", size_px=(72, 96), seed=3)
    out = tmp_path / "run"
    assert main(["capture", "run", facts["session"], "--out", str(out)]) == 0
    found = np.loadtxt(out / "lights" / "light_directions.txt")
    errors = np.degrees(np.arccos(np.clip(np.sum(found * facts["directions"], axis=1), -1, 1)))
    assert errors.max() < 1.5
    inner = (slice(2, -2), slice(2, -2))
    normals = _angles(read_map(out / "ps", "normal")[0], read_map(facts["truth"], "normal")[0])
    assert normals[inner].mean() < 2.0
    ratio = np.median(read_map(out / "ps", "albedo")[0][inner]
                      / read_map(facts["truth"], "albedo")[0][inner], axis=(0, 1))
    np.testing.assert_allclose(ratio, 1.0, atol=0.03)
    asset = json.loads((out / "asset" / "report.json").read_text())
    assert asset["depth"].startswith("pixels x 0.5 mm")


def test_capture_run_of_a_tiled_panel_registers_and_mosaics_its_tiles(tmp_path, capsys):
    """A matte panel of 96 x 192 px shot in two tiles of 96 x 128 px overlapping by half
    (``render_tiled_session``): `capture run` runs photometric stereo per tile, mosaics the
    tiles' maps and integrates the mosaic's normals. Against the panel's maps: tile 1's
    corners within 0.3 px of their place (the issue's figure; measured 0.10), normals 0.8 deg
    mean (measured 0.50, against 0.64 for one tile alone), albedo within 6 % (measured 2 to
    4 % low), relief within 25 % RMS of its own RMS (measured 0.011 of 0.078 mm), the seam
    below 2 CIEDE2000 and 1 deg (measured 1.13 and 0.68: the two tiles' near-light errors
    differ). A rerun keeps every stage; offsets that leave the tiles apart fail the mosaic
    stage, named, exit 2, with photometric stereo kept."""
    from capture_pipeline.maps import read_map
    from capture_pipeline.synthetic import render_tiled_session

    facts = render_tiled_session(tmp_path / "session", grid=(1, 2), tile_px=(96, 128),
                                 alpha=0.0)
    run, truth = tmp_path / "run", tmp_path / "session" / "truth"
    assert main(["capture", "run", facts["session"], "--out", str(run)]) == 0
    assert "mosaic: ran" in capsys.readouterr().out
    report = json.loads((run / "mosaic" / "report.json").read_text())
    assert report["size_px"] == facts["size_px"]
    corners = np.array([[0, 0, 1], [128, 0, 1], [128, 96, 1], [0, 96, 1]], float)
    placed = corners @ np.array(report["transforms"][1]).T
    assert np.abs(placed[:, :2] - (corners[:, :2] + [64, 0])).max() < 0.3
    mask = read_map(run / "mosaic", "mask")[0].astype(bool)
    normals = _angles(read_map(run / "mosaic", "normal")[0], read_map(truth, "normal")[0])
    assert normals[mask].mean() < 0.8
    ratio = np.median(read_map(run / "mosaic", "albedo")[0][mask] /
                      read_map(truth, "albedo")[0][mask], axis=0)
    np.testing.assert_allclose(ratio, 1.0, atol=0.06)
    depth, meta = read_map(run / "integration", "depth")
    heights = read_map(truth, "depth")[0]
    heights = heights - heights[mask].mean()
    error = (depth - depth[mask].mean() - heights)[mask]
    assert meta["units"] == "mm"
    assert np.sqrt(np.mean(error ** 2)) < 0.25 * np.sqrt(np.mean(heights[mask] ** 2))
    (seam,) = report["seams"]
    assert seam["delta_e2000"] < 2.0 and seam["normal_angle_deg"] < 1.0
    assert (run / "asset" / "painting.usda").is_file()
    print(f"tiled: corners {np.abs(placed[:, :2] - corners[:, :2] - [64, 0]).max():.3f} px, "
          f"normals {normals[mask].mean():.3f} deg, albedo {ratio}, relief RMS "
          f"{np.sqrt(np.mean(error ** 2)):.4f} mm, seam {seam}")
    assert main(["capture", "run", facts["session"], "--out", str(run)]) == 0
    assert "ran" not in capsys.readouterr().out
    apart = tmp_path / "session" / "apart.yaml"
    apart.write_text((tmp_path / "session" / "session.yaml").read_text().replace(
        "offset_px: [64, 0]", "offset_px: [400, 0]"))
    assert main(["capture", "run", str(apart), "--out", str(run)]) == 2
    message = capsys.readouterr().err
    assert "stage mosaic" in message and "tiles [1] match no neighbour" in message
    assert (run / "ps" / ".stage.json").is_file()


def test_the_colour_stage_takes_the_flat_frames_through_the_same_profile(tmp_path):
    """Frames and flat frames (a matte target of reflectance 0.8 under each LED) taken by the
    crosstalking camera through a lens whose falloff at the corners is 20, 30 and 45 % in the
    camera's red, green and blue (colour shading): the colour stage profiles both, and
    photometric stereo's flat-field correction then removes the falloff, colour and all: the
    albedo over the truth at the corners is the centre's in each channel within 3 %
    (measured 1.009, 1.011, 0.974). Without the flat frames the corners keep the falloff
    (0.90, 0.80, 0.64); with the flat frames left in the camera's colours, divided into
    profiled frames, the corners are tinted (1.040, 1.017, 0.925: fails)."""
    from capture_pipeline.maps import read_map
    from capture_pipeline.synthetic import (CAMERA_CROSSTALK, render_capture_session,
                                            vignetting_field)

    shading = (0.2, 0.3, 0.45)
    facts = render_capture_session(tmp_path / "session", size_px=(72, 96), alpha=0.0, seed=3,
                                   crosstalk=CAMERA_CROSSTALK, vignetting=shading, flat=True)
    assert "flat: flat" in (tmp_path / "session" / "session.yaml").read_text()
    _run_with_and_without(tmp_path, "flat")
    colour = json.loads((tmp_path / "with" / "colour" / "colour.json").read_text())
    assert colour["flat_frames"] == 32
    ps = json.loads((tmp_path / "with" / "ps" / "report.json").read_text())
    assert "colour/flat" in json.dumps(ps)                  # read from the colour stage
    truth = read_map(facts["truth"], "albedo")[0]
    h, w = truth.shape[:2]
    centre = (slice(h // 2 - 8, h // 2 + 8), slice(w // 2 - 8, w // 2 + 8))
    corners = np.zeros((h, w), bool)
    for rows in (slice(2, 14), slice(-14, -2)):
        for cols in (slice(2, 14), slice(-14, -2)):
            corners[rows, cols] = True
    ratios = {}
    for name in ("with", "without"):
        ratio = read_map(tmp_path / name / "ps", "albedo")[0] / truth
        ratios[name] = (np.median(ratio[corners], axis=0)
                        / np.median(ratio[centre].reshape(-1, 3), axis=0))
    falloff = vignetting_field((h, w), shading)
    print(f"corner/centre albedo ratio: {ratios}, raw falloff "
          f"{falloff[corners].mean(axis=0) / falloff[centre].reshape(-1, 3).mean(axis=0)}")
    np.testing.assert_allclose(ratios["with"], 1.0, atol=0.03)
    assert ratios["without"].min() < 0.7 and np.ptp(ratios["without"]) > 0.2
