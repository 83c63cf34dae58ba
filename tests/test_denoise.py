"""Display denoising (Open Image Denoise): it keeps each painting's luminance, invents no detail on
a flat wall, keeps highlights, leaves the EXR alone, and can be turned off."""

import hashlib
import json

import numpy as np
import pytest

from tests import usd_builders as ub
from lightsim.render import RenderSettings, render_channels, render_scene

RESOLUTION = (128, 96)
WALL = (slice(22, 42), slice(30, 98))
"""Back wall above the two paintings, in the 128 x 96 view: flat, one albedo, one normal."""


def _quad(stage, path, corners, material, painting=False):
    from pxr import Sdf, UsdGeom, UsdShade

    if painting:
        parent = UsdGeom.Xform.Define(stage, path).GetPrim()
        parent.CreateAttribute("lightsim:support", Sdf.ValueTypeNames.Token).Set("canvas")
        path = f"{path}/Surface"
    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.CreatePointsAttr(corners)
    mesh.CreateFaceVertexCountsAttr([4])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2, 3])
    mesh.CreateSubdivisionSchemeAttr("none")
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(material)


@pytest.fixture(scope="module")
def room(tmp_path_factory):
    """A closed Lambertian room (4 x 3 x 4 m, rho 0.6) lit by a candle behind the camera, two
    matte paintings on the back wall: a noisy render (8 spp, with its guides), one whose
    painting means have converged to a few tenths of a per cent while its pixels are still
    noisy (128 spp), and a reference of the same view (1024 spp). (The flame patch makes this
    room converge fast: these sample counts keep the renders as noisy as the camerino's.)"""
    import abacus
    from scenes.lights import author_light

    folder = tmp_path_factory.mktemp("denoise")
    path = folder / "room.usda"
    stage = ub.new_stage(path)
    wall, _ = ub.preview_material(stage, "/World/Looks/Wall", diffuse=(0.6, 0.6, 0.6))
    red, _ = ub.preview_material(stage, "/World/Looks/Red", diffuse=(0.6, 0.15, 0.1))
    blue, _ = ub.preview_material(stage, "/World/Looks/Blue", diffuse=(0.1, 0.25, 0.6))
    x, y, z = 2.0, 3.0, 2.0
    faces = {"Back": [(-x, 0, -z), (x, 0, -z), (x, y, -z), (-x, y, -z)],
             "Front": [(x, 0, z), (-x, 0, z), (-x, y, z), (x, y, z)],
             "Left": [(-x, 0, z), (-x, 0, -z), (-x, y, -z), (-x, y, z)],
             "Right": [(x, 0, -z), (x, 0, z), (x, y, z), (x, y, -z)],
             "Floor": [(-x, 0, z), (x, 0, z), (x, 0, -z), (-x, 0, -z)],
             "Ceiling": [(-x, y, -z), (x, y, -z), (x, y, z), (-x, y, z)]}
    for name, corners in faces.items():
        _quad(stage, f"/World/Room/{name}", corners, wall)
    for name, material, x0 in (("Red", red, -1.2), ("Blue", blue, 0.3)):
        _quad(stage, f"/World/Paintings/{name}", [(x0, 0.8, -1.99), (x0 + 0.9, 0.8, -1.99),
                                                  (x0 + 0.9, 1.6, -1.99), (x0, 1.6, -1.99)],
              material, painting=True)
    author_light(stage, "/World/Candle", abacus.get("candle/beeswax"), (0.0, 0.4, 1.7))
    ub.camera(stage, "/World/Camera", (0, 1.5, 1.2), focal=20.0)
    stage.Save()
    noisy = render_scene(path, folder / "noisy", settings=RenderSettings(
        spp=8, pass_spp=2, resolution=RESOLUTION))
    moderate = render_scene(path, folder / "moderate", settings=RenderSettings(
        spp=128, pass_spp=32, resolution=RESOLUTION, seed=5))
    reference, _ = render_channels(path, settings=RenderSettings(
        spp=1024, pass_spp=512, resolution=RESOLUTION, seed=11), vision=False)
    return noisy, reference[..., :3].astype(np.float64), moderate


def _denoised(result):
    """The render as ``lightsim tonemap`` denoises it for display."""
    from lightsim.exr import read_render_exr
    from lightsim.perception.denoise import guides_of
    from lightsim.perception.display import denoised_for_display
    from lightsim.perception.models import perceive

    channels, _ = read_render_exr(result.exr)
    xyz = np.stack([channels[c] for c in "XYZ"], axis=2).astype(np.float64)
    scotopic = channels["scotopic.Y"].astype(np.float64)
    display, _ = perceive(xyz, scotopic)
    denoised, rods, parameters = denoised_for_display(xyz, scotopic, display,
                                                      channels["Y.stderr"], guides_of(channels),
                                                      channels["painting.id"])
    return channels, xyz, denoised, rods, parameters


def test_the_render_carries_its_guides(room):
    from lightsim.exr import read_render_exr

    channels, _ = read_render_exr(room[0].exr)
    albedo = np.stack([channels[f"albedo.{c}"] for c in "RGB"], axis=2)
    normal = np.stack([channels[f"normal.{c}"] for c in "XYZ"], axis=2)
    assert 0.0 <= albedo.min() and albedo.max() <= 1.0
    # The grey wall (reflectance 0.6; Mitsuba's film shows a reflectance as under illuminant
    # E, slightly red in Rec.709) facing the camera (+Z), uniform over the flat patch.
    grey = albedo[WALL].mean(axis=(0, 1))
    assert grey == pytest.approx([0.6, 0.6, 0.6], abs=0.12)
    assert albedo[WALL].std(axis=(0, 1)).max() < 0.08  # spectral sampling noise
    assert normal[WALL].mean(axis=(0, 1)) == pytest.approx([0.0, 0.0, 1.0], abs=0.02)
    red = albedo[52:58, 34:46].mean(axis=(0, 1))
    assert red[0] > 2 * red[2]


def test_denoising_keeps_the_luminance_of_each_painting_within_one_percent(room):
    """Against the render it denoises and against the converged reference."""
    channels, xyz, denoised, _, parameters = _denoised(room[2])
    assert np.median(channels["Y.stderr"] / channels["Y"]) > 0.03  # noisy pixels
    assert parameters["guides"] == ["albedo", "normal"]
    ids = channels["painting.id"]
    assert sorted(int(v) for v in np.unique(ids) if v > 0) == [1, 2]
    from scipy.ndimage import binary_erosion

    for number in (1, 2):
        mask = binary_erosion(ids == number)  # edge pixels mix painting and wall
        before, after = xyz[..., 1][mask].mean(), denoised[..., 1][mask].mean()
        converged = room[1][..., 1][mask].mean()
        assert after == pytest.approx(before, rel=0.01), (number, before, after, converged)
        assert after == pytest.approx(converged, rel=0.01), (number, before, after, converged)


def test_denoising_invents_no_detail_on_a_flat_wall(room):
    """On the wall the denoised image has almost no texture of its own (its high-pass, what a
    2-pixel Gaussian removes, is under 2 % RMS of the mean, against 15 % or more in the noisy
    render), its mean is the converged one within 3 %, and it follows the converged shading
    within 5 % RMS."""
    from scipy.ndimage import gaussian_filter

    _, xyz, denoised, _, _ = _denoised(room[0])
    truth = gaussian_filter(room[1][..., 1], 3.0)[WALL]

    def texture(image):
        return np.sqrt(np.mean((image - gaussian_filter(image, 2.0))[WALL] ** 2)) / \
            image[WALL].mean()

    shown = denoised[..., 1]
    assert texture(shown) < 0.02 and texture(xyz[..., 1]) > 0.15, (texture(shown),
                                                                   texture(xyz[..., 1]))
    assert shown[WALL].mean() == pytest.approx(truth.mean(), rel=0.03)
    assert np.sqrt(np.mean((shown[WALL] - truth) ** 2)) / truth.mean() < 0.05


def test_tonemap_denoises_the_shown_image_only_and_can_be_told_not_to(room, tmp_path):
    from PIL import Image

    from lightsim.cli import main

    exr = room[0].exr
    digest = hashlib.sha256(exr.read_bytes()).hexdigest()
    assert main(["tonemap", str(exr), "--out", str(tmp_path / "shown.png")]) == 0
    assert main(["tonemap", str(exr), "--out", str(tmp_path / "raw.png"), "--no-denoise"]) == 0
    assert hashlib.sha256(exr.read_bytes()).hexdigest() == digest
    shown = json.loads((tmp_path / "shown.json").read_text())
    raw = json.loads((tmp_path / "raw.json").read_text())
    assert shown["denoised"]["method"].startswith("Intel Open Image Denoise")
    assert raw["denoised"] is None
    assert shown["adaptation"] == raw["adaptation"]  # measured on the EXR as rendered
    from scipy.ndimage import gaussian_filter

    def grain(name):  # what a 2-pixel Gaussian removes from the PNG's wall, RMS, 8-bit levels
        grey = np.asarray(Image.open(tmp_path / f"{name}.png"), float)[..., :3].mean(axis=2)
        return np.sqrt(np.mean((grey - gaussian_filter(grey, 2.0))[WALL] ** 2))

    assert grain("shown") < 0.25 * grain("raw"), (grain("shown"), grain("raw"))


def test_pixels_shown_at_the_peak_are_kept_as_rendered():
    """A flame (a few pixels 10^4 times the room) is not spread or recoloured."""
    from lightsim.perception.denoise import denoise_view

    rng = np.random.default_rng(2)
    xyz = np.tile([0.52, 0.40, 0.06], (48, 48, 1)) * rng.exponential(1.0, (48, 48, 1))
    xyz[20:23, 30:32] = [5200.0, 4000.0, 600.0]
    keep = xyz[..., 1] > 100.0
    denoised, _, parameters = denoise_view(xyz, xyz[..., 1] * 0.85, keep=keep)
    assert parameters["pixels_kept"] == 6 and parameters["guides"] == []
    np.testing.assert_array_equal(denoised[keep], xyz[keep])
    assert denoised[~keep][:, 1].max() < 10.0


def test_the_sky_seen_through_a_window_keeps_its_luminance_and_loses_its_colour_noise():
    """Where no surface is seen (zero normal guide) the denoiser trusts the colour as it is, so
    the sky's wavelength-sampling colour noise is smoothed separately: luminance kept (its mean
    within 1 %, each pixel within the denoiser's own 5 %),
    chromaticity spread cut."""
    from lightsim.perception.denoise import denoise_view

    rng = np.random.default_rng(4)
    h, w = 32, 48
    xyz = np.tile([0.30, 0.32, 0.45], (h, w, 1)) * 1e4
    xyz[..., 2] *= 1 + 0.1 * rng.standard_normal((h, w))  # colour noise of the sky
    albedo = np.full((h, w, 3), 0.6)
    normal = np.tile([0.0, 0.0, 1.0], (h, w, 1))
    albedo[:, :24] = normal[:, :24] = 0.0  # the left half sees the sky
    denoised, _, _ = denoise_view(xyz, xyz[..., 1], albedo, normal)
    sky = (slice(4, -4), slice(4, 20))
    np.testing.assert_allclose(denoised[..., 1][sky], xyz[..., 1][sky], rtol=0.05)
    assert denoised[..., 1][sky].mean() == pytest.approx(xyz[..., 1][sky].mean(), rel=0.01)
    ratio = denoised[..., 2] / denoised[..., 1]
    noisy = xyz[..., 2] / xyz[..., 1]
    assert ratio[sky].std() < 0.4 * noisy[sky].std()
    assert ratio[sky].mean() == pytest.approx(noisy[sky].mean(), rel=0.01)


def test_denoising_keeps_the_colour_of_candlelight(room):
    """Candlelight (CIE x 0.54, y 0.41 on the grey wall) lies outside the Rec.709 gamut: its
    blue primary is negative there. The denoiser takes non-negative input, so it works in a
    gamut that holds every real colour (ACES AP0); cutting the negative blue had raised it, and
    the camerino's gilded walls had turned mauve (CIELAB hue 56 -> 38 deg). Guided by the grey
    albedo, the denoiser also leans the wall's colour towards grey (x 0.003 lower at 8 spp),
    which the render's own local chromaticity undoes. The wall's mean chromaticity stays the
    converged one within 0.001 in x and y, and its colour noise is cut (x spread under a fifth
    of the render's)."""
    from lightsim.exr import XYZ_TO_REC709

    _, xyz, denoised, _, _ = _denoised(room[0])
    converged = room[1][WALL].reshape(-1, 3).mean(axis=0)
    assert (converged @ XYZ_TO_REC709.T)[2] < 0  # out of Rec.709's gamut

    def xy(image):
        mean = image[WALL].reshape(-1, 3).mean(axis=0)
        return mean[:2] / mean.sum()

    def x_spread(image):
        return float(np.std(image[WALL][..., 0] / image[WALL].sum(axis=-1)))

    truth = converged[:2] / converged.sum()
    assert xy(xyz) == pytest.approx(truth, abs=0.001)  # the noisy render's own mean
    assert xy(denoised) == pytest.approx(truth, abs=0.001), (xy(denoised), truth)
    assert x_spread(denoised) < 0.2 * x_spread(xyz), (x_spread(denoised), x_spread(xyz))
