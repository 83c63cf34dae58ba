"""Photometric stereo on real data (DiLiGenT ball, 48 of its 96 images) and on bad input."""

import functools
import json
from pathlib import Path

import numpy as np
import pytest

from lightsim.cli import main

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "ps" / "diligent_ball"
DATA_MARK = pytest.mark.data(DATA)


def _angular_error(normals, mask):
    import scipy.io

    truth = scipy.io.loadmat(DATA / "Normal_gt.mat")["Normal_gt"]
    cosine = np.clip(np.sum(normals * truth, axis=2), -1, 1)
    return float(np.degrees(np.arccos(cosine))[mask].mean())


@DATA_MARK
@pytest.mark.parametrize("method, bound_deg", [("ls", 4.5), ("robust", 2.5)])
def test_diligent_ball_mean_angular_error(tmp_path, method, bound_deg):
    """Least squares 4.15 deg (published 4.10 with all 96 images), trimmed robust 2.08 deg."""
    from capture_pipeline.integration.io import read_normals

    out = tmp_path / method
    assert main(["capture", "ps", str(DATA), "--out", str(out), "--method", method]) == 0
    report = json.loads((out / "report.json").read_text())
    normals = read_normals(out / "normal.exr")
    import cv2

    mask = cv2.imread(str(out / "mask.png"), cv2.IMREAD_GRAYSCALE) > 0
    assert _angular_error(normals, mask) <= bound_deg
    assert report["images"] == 48 and report["pixels"] == int(mask.sum())
    png = read_normals(out / "normal.png")  # the 16-bit encoding decodes to the same normals
    assert np.abs(png - normals)[mask].max() < 1e-4
    for name in ("albedo.exr", "residual.exr"):
        assert (out / name).is_file()


@DATA_MARK
def test_mismatched_or_broken_datasets_are_clear_errors(tmp_path, capsys):
    import shutil

    broken = tmp_path / "ball"
    shutil.copytree(DATA, broken)
    (broken / "light_intensities.txt").write_text("1 1 1\n")
    assert main(["capture", "ps", str(broken), "--out", str(tmp_path / "o")]) == 2
    assert "intensities" in capsys.readouterr().err
    (broken / "light_directions.txt").unlink()
    assert main(["capture", "ps", str(broken), "--out", str(tmp_path / "o")]) == 2
    assert "light_directions.txt is missing" in capsys.readouterr().err


def test_chrome_sphere_calibration_on_a_rendered_mirror_ball(tmp_path):
    """Ground truth we render ourselves: a perfect mirror ball seen orthographically, lit by a
    small distant sphere light from known directions; the highlight gives them back within 1 deg."""
    from capture_pipeline.ps.chrome_sphere import calibrate_lights
    from lightsim.mitsuba.variant import mitsuba

    mi, _ = mitsuba()
    truths = np.array([[0.3, 0.2, 0.93], [-0.5, 0.1, 0.86], [0.1, -0.6, 0.79]])
    truths /= np.linalg.norm(truths, axis=1, keepdims=True)
    images = []
    size = 200
    for direction in truths:
        scene = mi.load_dict({
            "type": "scene", "integrator": {"type": "path", "max_depth": 3},
            "ball": {"type": "sphere", "radius": 1.0, "bsdf": {"type": "conductor"}},
            "lamp": {"type": "sphere", "center": [float(c) for c in 60 * direction],
                     "radius": 1.5, "emitter": {"type": "area", "radiance": 1.0}},
            "camera": {"type": "orthographic",
                       "to_world": mi.ScalarTransform4f().look_at(
                           origin=[0, 0, 5], target=[0, 0, 0], up=[0, 1, 0])
                       @ mi.ScalarTransform4f().scale([1.1, 1.1, 1]),
                       "film": {"type": "hdrfilm", "width": size, "height": size,
                                "rfilter": {"type": "box"}},
                       "sampler": {"type": "independent", "sample_count": 16}}})
        images.append(np.array(mi.render(scene)))
    # The ball spans 2 / 2.2 of the image; Mitsuba's image x runs right, rows down.
    centre = ((size - 1) / 2.0, (size - 1) / 2.0)
    radius = size / 2.2
    estimated = calibrate_lights(images, centre, radius)
    errors = np.degrees(np.arccos(np.clip(np.sum(estimated * truths, axis=1), -1, 1)))
    assert errors.max() < 1.0, errors


def _angles_deg(a, b):
    return np.degrees(np.arccos(np.clip(np.sum(a * b, axis=1), -1, 1)))


@pytest.mark.data(DATA.parent / "psbox_sample")
def test_calibrate_lights_cli_on_the_psbox_probes(tmp_path):
    """The real PSBox probes through the command (circle_data.txt beside the images, read in
    PSBox's bottom-up convention) against PSBox's own calibration (tests/data/psbox): each
    sphere within 1 deg mean and 2 deg at worst; the two spheres' average against PSBox's
    averaged directions within 0.75 deg mean and 1.5 deg at worst (measured 0.55 and 1.12).
    The balls also mirror a second, smaller bright spot: the blob holding the most light is kept."""
    reference = Path(__file__).parent / "data" / "psbox"
    estimates = []
    for probe in ("LightProbe-1", "LightProbe-2"):
        images = sorted(str(p) for p in (DATA.parent / "psbox_sample" / probe).glob("Image_*.JPG"))
        out = tmp_path / f"{probe}.txt"
        assert main(["capture", "calibrate-lights", *images, "--out", str(out)]) == 0
        lights = np.loadtxt(out)
        assert lights.shape == (12, 3)
        errors = _angles_deg(lights, np.loadtxt(reference / probe / "light_directions.txt").T)
        assert errors.mean() < 1.0 and errors.max() < 2.0, errors
        estimates.append(lights)
    average = estimates[0] + estimates[1]
    average /= np.linalg.norm(average, axis=1, keepdims=True)
    errors = _angles_deg(average, np.loadtxt(reference / "light_directions.txt").T)
    assert errors.mean() < 0.75 and errors.max() < 1.5, errors


@functools.lru_cache(maxsize=8)
def _rendered_nearby_capture(flat: bool = False, groups: bool = False, alpha: float = 0.0,
                             base: float = 0.5, split: tuple | None = None):
    """A bumpy Lambertian paint patch (60 x 60 mm, relief +-0.9 mm) rendered with Mitsuba under
    the reference rig's geometry: 32 LEDs at 15 and 45 degrees, 300 mm from the centre.
    ``flat`` renders the flat-field target instead: the same patch as a plane, albedo 0.8.
    ``groups`` lights 4 neighbouring LEDs per image, 8 images, as the reference rig does.
    ``alpha`` > 0 varnishes the paint: Mitsuba's roughplastic, GGX of that roughness, ior 1.55,
    over a diffuse base of reflectance ``base``. ``split`` = ((alpha, base), (alpha, base))
    varnishes the left (x < 0) and right halves differently: two materials."""
    import math

    from lightsim.mitsuba.variant import mitsuba

    mi, _ = mitsuba()
    n, size, width, half = 96, 60.0, 64, 28.0

    relief = 0.0 if flat else 1.0

    def surface_normals(x, y):
        gx = 0.6 * np.cos(x / 4) / 4 * np.cos(y / 5) + 0.3 * np.cos((x + y) / 2.5) / 2.5
        gy = -0.6 * np.sin(x / 4) * np.sin(y / 5) / 5 + 0.3 * np.cos((x + y) / 2.5) / 2.5
        v = np.stack([-relief * gx, -relief * gy, np.ones_like(gx)], -1)
        return v / np.linalg.norm(v, axis=-1, keepdims=True)

    yy, xx = np.mgrid[0:n, 0:n].astype(float)
    X, Y = (xx / (n - 1) - 0.5) * size, (0.5 - yy / (n - 1)) * size
    Z = relief * (0.6 * np.sin(X / 4) * np.cos(Y / 5) + 0.3 * np.sin((X + Y) / 2.5))
    vertices = (np.stack([X, Y, Z], 2).reshape(-1, 3) / 1000.0).astype(np.float32)
    index = np.arange(n * n).reshape(n, n)
    a, b, c, d = index[:-1, :-1], index[:-1, 1:], index[1:, :-1], index[1:, 1:]
    faces = np.concatenate([np.stack([c, d, b], 2).reshape(-1, 3),
                            np.stack([c, b, a], 2).reshape(-1, 3)]).astype(np.uint32)
    vertex_normals = surface_normals(X, Y).reshape(-1, 3).astype(np.float32)
    leds = np.array([[300 * math.cos(math.radians(e)) * math.cos(2 * math.pi * k / 16),
                      300 * math.cos(math.radians(e)) * math.sin(2 * math.pi * k / 16),
                      300 * math.sin(math.radians(e))] for e in (15, 45) for k in range(16)])
    lit = [leds[4 * g:4 * g + 4] for g in range(8)] if groups else [led[None] for led in leds]
    centre_x = vertices[faces].mean(axis=1)[:, 0]
    parts = [(faces, alpha, base)] if split is None else [
        (faces[centre_x < 0], *split[0]), (faces[centre_x >= 0], *split[1])]

    def paint(part_faces, part_alpha, part_base):
        props = mi.Properties()
        props["bsdf"] = mi.load_dict(
            {"type": "roughplastic", "distribution": "ggx", "alpha": part_alpha,
             "int_ior": 1.55, "diffuse_reflectance": part_base} if part_alpha > 0 else
            {"type": "diffuse", "reflectance": 0.8 if flat else 0.5})
        mesh = mi.Mesh("paint", len(vertices), len(part_faces), props=props,
                       has_vertex_normals=True)
        params = mi.traverse(mesh)
        params["vertex_positions"] = mi.Float(vertices.ravel())
        params["faces"] = mi.UInt(part_faces.ravel())
        params["vertex_normals"] = mi.Float(vertex_normals.ravel())
        params.update()
        return mesh

    images = []
    for group in lit:
        scene = mi.load_dict({
            "type": "scene", "integrator": {"type": "direct"},
            **{f"paint{j}": paint(*part) for j, part in enumerate(parts)},
            **{f"led{j}": {"type": "point", "position": [float(v) for v in led / 1000.0],
                           "intensity": 1.0} for j, led in enumerate(group)},
            "camera": {"type": "orthographic",
                       "to_world": mi.ScalarTransform4f().look_at(
                           origin=[0, 0, 1], target=[0, 0, 0], up=[0, 1, 0])
                       @ mi.ScalarTransform4f().scale([half / 1000, half / 1000, 1]),
                       "film": {"type": "hdrfilm", "width": width, "height": width,
                                "pixel_format": "luminance", "rfilter": {"type": "box"}},
                       "sampler": {"type": "independent", "sample_count": 16}}})
        images.append(np.array(mi.render(scene))[..., 0])
    jj, ii = np.meshgrid(np.arange(width), np.arange(width))
    px = (jj + 0.5) / width * 2 * half - half
    py = half - (ii + 0.5) / width * 2 * half
    return np.array(images), leds, px, py, 2 * half / width, surface_normals(px, py)


def test_nearby_led_photometric_stereo_on_a_rendered_capture():
    """Nearby-light model: mean angular error 0.27 deg (measured 0.274, max 1.6; held within
    15 %); treating the same 32 LEDs as distant lights gives 5.0 deg (held within 15 %)."""
    from capture_pipeline.ps import estimate_normals
    from capture_pipeline.ps.nearby import estimate_nearby

    images, leds, px, py, pixel_size, truth = _rendered_nearby_capture()

    def angular(normals):
        return np.degrees(np.arccos(np.clip(np.sum(normals * truth, axis=2), -1, 1)))

    near, _, _ = estimate_nearby(images, leds, px, py, pixel_size)
    distant, _ = estimate_normals(images[..., None], leds / np.linalg.norm(leds, axis=1,
                                                                            keepdims=True))
    assert angular(near).mean() <= 0.31
    assert 4.25 <= angular(distant).mean() <= 5.75


def test_flat_field_corrects_distant_light_normals_on_a_rendered_capture():
    """The reference workflow's routes with distant-light least squares: flat-fielded images
    (measured 5.0 -> 0.28 deg mean, max 1.5), or the flat target's normal bias removed
    (5.0 -> 0.33 deg mean, max 1.5). Either must reach the nearby-light model's 1 deg."""
    from capture_pipeline.ps import estimate_normals
    from capture_pipeline.ps.flatfield import FLAT_NORMAL, correct_radiometric, rotate_by_bias

    images, leds, *_, truth = _rendered_nearby_capture()
    flats = _rendered_nearby_capture(flat=True)[0]
    directions = leds / np.linalg.norm(leds, axis=1, keepdims=True)

    def angular(normals, reference=truth):
        return np.degrees(np.arccos(np.clip(np.sum(normals * reference, axis=-1), -1, 1)))

    raw, _ = estimate_normals(images[..., None], directions)
    fielded, _ = estimate_normals(correct_radiometric(images, flats)[..., None], directions)
    flat_normals, _ = estimate_normals(flats[..., None], directions)
    debiased = rotate_by_bias(raw, flat_normals)
    assert angular(raw).mean() > 3.0
    for corrected in (fielded, debiased):
        assert angular(corrected).mean() <= 1.0
        assert angular(corrected).mean() < angular(raw).mean() / 5
    # the bias field is real (degrees across the field) and is removed exactly on the target
    assert angular(flat_normals, FLAT_NORMAL).max() > 2.0
    assert angular(rotate_by_bias(flat_normals, flat_normals), FLAT_NORMAL).max() < 1e-6


def _write_layout(folder, images, directions=None):
    """16-bit grey PNGs (+ filenames.txt, and the light files when ``directions`` is given)."""
    import cv2

    folder.mkdir()
    names = [f"{k:03d}.png" for k in range(len(images))]
    for name, image in zip(names, images / images.max()):
        cv2.imwrite(str(folder / name), np.round(image * 65535).astype(np.uint16))
    (folder / "filenames.txt").write_text("\n".join(names) + "\n")
    if directions is not None:
        np.savetxt(folder / "light_directions.txt", directions)
        np.savetxt(folder / "light_intensities.txt", np.ones_like(directions))


def _write_rig(folder, images, leds, pixel_size, directions=None):
    """The frames as by :func:`_write_layout` and ``rig.json``: one LED per image, orthographic
    camera, painting plane z = 0. Returns the manifest's path."""
    _write_layout(folder, images, directions)
    manifest = {"camera": {"pixel_size_mm": pixel_size}, "plane_z_mm": 0.0,
                "images": [{"file": f"{k:03d}.png", "leds": [{"position_mm": list(led)}]}
                           for k, led in enumerate(leds)]}
    (folder / "rig.json").write_text(json.dumps(manifest))
    return folder / "rig.json"


def test_capture_ps_cli_applies_flat_frames(tmp_path):
    """``lightsim capture ps --flat`` on the rendered capture written as 16-bit PNGs: both
    modes bring distant-light least squares from ~5 deg to under 1 deg."""
    from capture_pipeline.integration.io import read_normals

    images, leds, *_, truth = _rendered_nearby_capture()
    directions = leds / np.linalg.norm(leds, axis=1, keepdims=True)
    _write_layout(tmp_path / "paint", images, directions)
    _write_layout(tmp_path / "flat", _rendered_nearby_capture(flat=True)[0])
    errors = {}
    for mode in ("none", "radiometric", "bias"):
        flags = [] if mode == "none" else ["--flat", str(tmp_path / "flat"), "--flat-mode", mode]
        out = tmp_path / mode
        assert main(["capture", "ps", str(tmp_path / "paint"), "--out", str(out),
                     "--method", "ls", *flags]) == 0
        normals = read_normals(out / "normal.exr")
        cosine = np.clip(np.sum(normals * truth, axis=2), -1, 1)
        errors[mode] = np.degrees(np.arccos(cosine)).mean()
        report = json.loads((out / "report.json").read_text())
        assert report["flat_field"] == (None if mode == "none" else
                                        {"frames": str(tmp_path / "flat"), "mode": mode})
    assert errors["none"] > 3.0
    assert errors["radiometric"] <= 1.0 and errors["bias"] <= 1.0
    (tmp_path / "flat" / "filenames.txt").write_text("000.png\n")
    assert main(["capture", "ps", str(tmp_path / "paint"), "--out", str(tmp_path / "bad"),
                 "--flat", str(tmp_path / "flat")]) != 0


def test_capture_ps_near_on_a_rig_manifest_with_led_groups(tmp_path):
    """``lightsim capture ps MANIFEST --method near``: 8 images, 4 LEDs each (the reference
    rig's groups), 16-bit PNGs; mean angular error <= 1 deg (measured 0.93; 0.82 with flat
    frames in either mode), and the distant-light reading of the same manifest measurably
    worse (measured 4.9)."""
    from capture_pipeline.integration.io import read_normals

    images, leds, px, py, pixel_size, truth = _rendered_nearby_capture(groups=True)
    flats = _rendered_nearby_capture(flat=True, groups=True)[0]
    _write_layout(tmp_path / "paint", images)
    _write_layout(tmp_path / "flat", flats)
    manifest = {"camera": {"pixel_size_mm": pixel_size}, "plane_z_mm": 0.0,
                "images": [{"file": f"{g:03d}.png",
                            "leds": [{"position_mm": list(led)} for led in leds[4 * g:4 * g + 4]]}
                           for g in range(8)]}
    path = tmp_path / "paint" / "rig.json"
    path.write_text(json.dumps(manifest))
    import yaml

    (tmp_path / "paint" / "rig.yaml").write_text(yaml.safe_dump(json.loads(path.read_text())))
    errors = {}
    for name, flags in {"near": ["--method", "near"], "ls": ["--method", "ls"],
                        "near+flat": ["--method", "near", "--flat", str(tmp_path / "flat")],
                        "near+bias": ["--method", "near", "--flat", str(tmp_path / "flat"),
                                      "--flat-mode", "bias"]}.items():
        out = tmp_path / name
        assert main(["capture", "ps", str(path), "--out", str(out), *flags]) == 0
        normals = read_normals(out / "normal.exr")
        errors[name] = np.degrees(np.arccos(np.clip(np.sum(normals * truth, 2), -1, 1))).mean()
    out = tmp_path / "yaml"  # the same manifest as YAML gives the same normals
    assert main(["capture", "ps", str(tmp_path / "paint" / "rig.yaml"), "--out", str(out),
                 "--method", "near"]) == 0
    np.testing.assert_allclose(read_normals(out / "normal.exr"),
                               read_normals(tmp_path / "near" / "normal.exr"))
    assert errors["near"] <= 1.0 and errors["near+flat"] <= 1.0 and errors["near+bias"] <= 1.0
    assert errors["ls"] > 2 * errors["near"]
    del manifest["images"][0]["leds"]
    path.write_text(json.dumps(manifest))
    assert main(["capture", "ps", str(path), "--out", str(tmp_path / "bad"), "--method",
                 "near"]) != 0
    assert main(["capture", "ps", str(tmp_path / "paint"), "--out", str(tmp_path / "bad2"),
                 "--method", "near"]) != 0


def _fit_lobe(alpha, base=0.5):
    from capture_pipeline.ps.nearby import light_field
    from capture_pipeline.ps.specular import fit_ggx_lobe

    images, leds, px, py, _, truth = _rendered_nearby_capture(alpha=alpha, base=base)
    unit, factor = light_field(np.stack([px, py, np.zeros_like(px)], 2), leds)
    k = len(leds)
    return fit_ggx_lobe(images.reshape(k, -1), truth.reshape(-1, 3), unit.reshape(k, -1, 3),
                        factor.reshape(k, -1))


@pytest.mark.parametrize("alpha", [0.15, 0.3])
def test_ggx_lobe_fit_recovers_the_rendered_varnish(alpha):
    """Mitsuba roughplastic (GGX, ior 1.55, base 0.5) on the bumpy patch: roughness within 20 %
    (measured 0.158 and 0.288) and the clear coat's specular albedo 1 (W/sr and mm -> x 1e6)
    within 10 %. Broader lobes are not recovered (alpha 0.5 -> 0.36; see the module)."""
    fit = _fit_lobe(alpha)
    assert abs(fit["alpha"] - alpha) <= 0.2 * alpha
    assert abs(fit["specular"] / 1e6 - 1.0) <= 0.1


def test_ggx_lobe_model_matches_mitsuba_exactly_without_a_base():
    """With no diffuse base the observation is the lobe alone: alpha to 2 % and s to 10 %
    (measured 0.495 and 0.94; the free diffuse bases absorb a little of the lobe)."""
    fit = _fit_lobe(0.5, base=0.0)
    assert abs(fit["alpha"] - 0.5) <= 0.01
    assert abs(fit["specular"] / 1e6 - 1.0) <= 0.1


def test_capture_ps_near_writes_the_lobe_maps(tmp_path):
    """``capture ps RIG.json --method near`` on the varnished patch (GGX 0.3, ior 1.55) writes
    roughness.exr and specular.exr; roughness within 20 % from the estimated normals (measured
    0.274 after removing the fitted highlights and re-estimating; 0.231 without) and normals
    within 1 deg (measured 0.30, max 1.75)."""
    from capture_pipeline.integration.io import read_normals
    from lightsim.exr import read_render_exr

    images, leds, *_, pixel_size, truth = _rendered_nearby_capture(alpha=0.3)
    _write_rig(tmp_path / "paint", images, leds, pixel_size)
    out = tmp_path / "out"
    assert main(["capture", "ps", str(tmp_path / "paint" / "rig.json"), "--out", str(out),
                 "--method", "near", "--ior", "1.55"]) == 0
    lobe = json.loads((out / "report.json").read_text())["specular_lobe"]
    normals = read_normals(out / "normal.exr")
    error = np.degrees(np.arccos(np.clip(np.sum(normals * truth, 2), -1, 1)))
    assert error.mean() <= 1.0
    assert abs(lobe["roughness"] - 0.3) <= 0.06
    assert np.allclose(read_render_exr(out / "roughness.exr")[0]["Y"], lobe["roughness"])
    assert read_render_exr(out / "specular.exr")[0]["Y"].max() > 0


def test_capture_ps_near_fits_a_lobe_per_material(tmp_path):
    """Two varnishes side by side (GGX 0.15 over a dark base, 0.35 over a light one): one lobe
    for both averages them; ``--materials 2`` separates the halves by albedo and recovers each
    roughness within 20 % (measured 0.153 and 0.289; one lobe: 0.207, 41 % off the second)."""
    import cv2

    split = ((0.15, 0.25), (0.35, 0.7))
    images, leds, px, py, pixel_size, truth = _rendered_nearby_capture(split=split)
    _write_rig(tmp_path / "paint", images, leds, pixel_size)
    lobes = {}
    for count in (1, 2):
        out = tmp_path / f"m{count}"
        assert main(["capture", "ps", str(tmp_path / "paint" / "rig.json"), "--out", str(out),
                     "--method", "near", "--materials", str(count)]) == 0
        lobes[count] = json.loads((out / "report.json").read_text())["specular_lobe"]
    dark, light = lobes[2]["clusters"]
    assert abs(dark["roughness"] - 0.15) <= 0.2 * 0.15
    assert abs(light["roughness"] - 0.35) <= 0.2 * 0.35
    assert 0.15 < lobes[1]["roughness"] < 0.35
    assert abs(lobes[1]["roughness"] - 0.35) > 0.2 * 0.35
    material = cv2.imread(str(tmp_path / "m2" / "materials.png"), cv2.IMREAD_UNCHANGED)
    assert (material[:, :28] == 1).mean() > 0.95 and (material[:, 36:] == 2).mean() > 0.95


def test_bias_rotation_is_an_isometry():
    """Rotating by the bias keeps the angle between any two normals (Rodrigues' formula)."""
    from capture_pipeline.ps.flatfield import rotate_by_bias

    rng = np.random.default_rng(3)
    a, b, bias = (v / np.linalg.norm(v, axis=-1, keepdims=True)
                  for v in (rng.normal(size=(3, 16, 16, 3)) + [0, 0, 2]))
    before = np.sum(a * b, axis=-1)
    after = np.sum(rotate_by_bias(a, bias) * rotate_by_bias(b, bias), axis=-1)
    np.testing.assert_allclose(after, before, atol=1e-12)
    np.testing.assert_allclose(rotate_by_bias(bias, bias), np.broadcast_to([0, 0, 1.0], a.shape),
                               atol=1e-12)


def test_flat_field_rejects_mismatched_or_unlit_frames():
    from capture_pipeline.ps.flatfield import correct_radiometric, rotate_by_bias

    with pytest.raises(ValueError, match="one flat frame per light"):
        correct_radiometric(np.ones((4, 8, 8)), np.ones((3, 8, 8)))
    flats = np.ones((4, 8, 8))
    flats[2, 3, 3] = 0
    with pytest.raises(ValueError, match="1 non-positive"):
        correct_radiometric(np.ones((4, 8, 8)), flats)
    with pytest.raises(ValueError, match="flat-target normals"):
        rotate_by_bias(np.ones((8, 8, 3)), np.ones((4, 8, 3)))


def test_the_lobe_fit_survives_a_pixel_whose_diffuse_bases_are_parallel():
    """A pixel whose two diffuse bases are proportional (every LED that reaches it at one
    incidence, as for a failed normal) makes its Gram matrix singular: the fit must still give
    the cluster's specular albedo (0.5 here, to 1e-6) and reproduce that pixel's observation.
    With the absolute 1e-30 ridge the inverse was noise: s 0.467, or LinAlgError on the demo."""
    from capture_pipeline.ps.specular import _fit_linear

    rng = np.random.default_rng(1)
    diffuse = rng.uniform(0.1, 1.0, (2, 6, 4))
    diffuse[1, :, 0] = 0.3 * diffuse[0, :, 0]
    specular = rng.uniform(0.0, 1.0, (6, 4))
    observed = 0.7 * diffuse[0] + 0.2 * diffuse[1] + 0.5 * specular
    coefficients, s, residual = _fit_linear(observed, diffuse, specular)
    assert abs(s - 0.5) < 1e-6
    np.testing.assert_allclose(coefficients[:, 1:], [[0.7] * 3, [0.2] * 3], atol=1e-6)
    fitted = np.einsum("ip,ikp->kp", coefficients, diffuse) + s * specular
    np.testing.assert_allclose(fitted, observed, atol=1e-5)
    assert residual.max() < 1e-9
