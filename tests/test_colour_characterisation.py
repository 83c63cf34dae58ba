"""ColorChecker characterisation on simulated captures (spectra x LED x measured cameras)."""

import numpy as np
import pytest

from capture_pipeline.colour.characterisation import apply_profile, delta_e2000, fit_profile
from capture_pipeline.colour.simulation import CAMERAS, reference_xyz, simulate_patch_rgb


def test_models_are_chosen_by_leave_one_out_not_training_error():
    """Degree-3 root-polynomial has the lowest training error on 24 patches and a worse
    leave-one-out error: it overfits, and the choice must not fall on it."""
    _, report = fit_profile(simulate_patch_rgb("Nikon 5100 (NPL)", "LED-B3"), reference_xyz())
    models = report["delta_e2000"]
    cubic = models["Finlayson 2015 root-polynomial, degree 3"]
    assert cubic["mean"] == min(m["mean"] for m in models.values())
    assert cubic["loo_mean"] > 1.5 * cubic["mean"]
    assert report["chosen"] != "Finlayson 2015 root-polynomial, degree 3"
    assert models[report["chosen"]]["loo_mean"] == min(m["loo_mean"] for m in models.values())


@pytest.mark.parametrize("camera, ratio", [("Nikon 5100 (NPL)", 0.70),
                                           ("Sigma SDMerill (NPL)", 0.58),
                                           ("Canon EOS 5D Mark II", 0.77)])
def test_root_polynomial_beats_the_matrix_out_of_sample(camera, ratio):
    """Leave-one-out CIEDE2000 of the degree-2 root-polynomial over Cheung's 3x3 matrix,
    measured 0.70, 0.58, 0.77: held within 15 %, and the root-polynomial is the one chosen."""
    _, report = fit_profile(simulate_patch_rgb(camera, "LED-B3"), reference_xyz())
    models = report["delta_e2000"]
    root = models["Finlayson 2015 root-polynomial, degree 2"]["loo_mean"]
    assert root <= 1.15 * ratio * models["Cheung 2004 (3x3)"]["loo_mean"]
    assert report["chosen"] == "Finlayson 2015 root-polynomial, degree 2"


def test_canon_meets_the_targets_under_a_4000_k_led():
    """Canon EOS 5D Mark II, CIE LED-B3: mean CIEDE2000 <= 0.6 and leave-one-out <= 0.8."""
    _, report = fit_profile(simulate_patch_rgb("Canon EOS 5D Mark II", "LED-B3"),
                            reference_xyz())
    chosen = report["delta_e2000"][report["chosen"]]
    assert chosen["mean"] <= 0.6 and chosen["loo_mean"] <= 0.8


def test_profile_applies_to_new_pixels_and_round_trips_json():
    import json

    rgb = simulate_patch_rgb("Nikon 5100 (NPL)", "LED-B3")
    profile, report = fit_profile(rgb, reference_xyz())
    profile = json.loads(json.dumps(profile))
    image = np.broadcast_to(rgb[None, :, :], (2, 24, 3))  # (H, W, 3)
    xyz = apply_profile(image, profile)
    errors = delta_e2000(xyz[0], reference_xyz())
    np.testing.assert_allclose(errors.mean(), report["delta_e2000"][report["chosen"]]["mean"],
                               rtol=1e-6)
    with pytest.raises(ValueError, match="24 patches"):
        fit_profile(rgb[:20], reference_xyz()[:20])


@pytest.mark.parametrize("camera", ["Nikon 5100 (NPL)", "Canon EOS 5D Mark II"])
def test_simulated_dng_through_rawpy_to_a_profile_and_report(tmp_path, camera):
    """A Bayer DNG written with pidng, read back by rawpy/LibRaw, sampled from its corners and
    characterised: the targets are met through the real file format (measured Nikon 0.55 /
    0.74, Canon 0.28 / 0.38)."""
    import json

    from capture_pipeline.colour.simulation import write_chart_dng
    from lightsim.cli import main

    dng = tmp_path / "chart.dng"
    corners = write_chart_dng(dng, camera, "LED-B3")
    text = ",".join(f"{v:g}" for v in corners.ravel())
    assert main(["capture", "colour", "calibrate", str(dng), "--out", str(tmp_path / "p.json"),
                 "--report", str(tmp_path / "report"), "--chart-corners", text]) == 0
    report = json.loads((tmp_path / "report" / "report.json").read_text())
    chosen = report["delta_e2000"][report["chosen"]]
    assert chosen["mean"] <= 0.6 and chosen["loo_mean"] <= 0.8
    assert report["verdicts"]["FADGI 4-star"]["pass"]
    assert (tmp_path / "report" / "report.png").is_file()
    assert json.loads((tmp_path / "p.json").read_text())["model"] == report["chosen"]


def test_calibrate_bad_inputs(tmp_path, capsys):
    from lightsim.cli import main

    (tmp_path / "broken.dng").write_bytes(b"II*\x00not a raw file")
    args = ["capture", "colour", "calibrate", str(tmp_path / "broken.dng"), "--out",
            str(tmp_path / "p.json"), "--report", str(tmp_path / "r")]
    assert main(args) == 2
    assert "broken.dng" in capsys.readouterr().err
    assert main(args + ["--chart-corners", "0,0,10,0,10,10,0,10"]) == 2
    assert "broken.dng" in capsys.readouterr().err
    assert not (tmp_path / "p.json").exists()
    import cv2

    cv2.imwrite(str(tmp_path / "grey.png"), np.full((300, 400, 3), 128, np.uint8))
    assert main(["capture", "colour", "calibrate", str(tmp_path / "grey.png"), "--out",
                 str(tmp_path / "p.json"), "--report", str(tmp_path / "r")]) == 2
    assert "--chart-corners" in capsys.readouterr().err  # not found: say how to go on
    assert not (tmp_path / "p.json").exists()


def test_apply_profile_to_a_batch_with_a_bad_file(tmp_path, capsys):
    """The chart image itself, through the profile, demosaicked at full resolution, lands on the
    reference colours in linear ProPhoto; a corrupt file in the batch is listed and makes the
    exit code non-zero."""
    import colour

    from capture_pipeline.colour.chart import sample_chart
    from capture_pipeline.colour.simulation import write_chart_dng
    from lightsim.cli import main
    from lightsim.exr import read_render_exr

    dng = tmp_path / "chart.dng"
    corners = write_chart_dng(dng, "Canon EOS 5D Mark II", "LED-B3")
    text = ",".join(f"{v:g}" for v in corners.ravel())
    profile = tmp_path / "p.json"
    assert main(["capture", "colour", "calibrate", str(dng), "--out", str(profile), "--report",
                 str(tmp_path / "r"), "--chart-corners", text]) == 0
    (tmp_path / "bad.dng").write_bytes(b"II*\x00truncated")
    out = tmp_path / "out"
    code = main(["capture", "colour", "apply", str(profile), str(dng), str(tmp_path / "bad.dng"),
                 "--out", str(out), "--space", "prophoto"])
    assert code == 2 and "bad.dng" in capsys.readouterr().err
    channels, header = read_render_exr(out / "chart.exr")
    rgb = np.stack([channels[c] for c in "RGB"], axis=2)
    assert rgb.shape[:2] == (448, 640)  # full resolution: twice the binned chart frame
    patches, _ = sample_chart(rgb, 2 * corners)
    xyz = colour.RGB_to_XYZ(patches, colour.RGB_COLOURSPACES["ProPhoto RGB"],
                            illuminant=np.array([0.3457, 0.3585]))
    assert delta_e2000(xyz, reference_xyz()).mean() < 0.6
    assert header["chromaticities"][0] == pytest.approx(0.7347, abs=1e-3)  # ProPhoto red x
    assert main(["capture", "colour", "apply", str(profile), str(dng), "--out", str(out),
                 "--format", "tiff", "--space", "srgb"]) == 0
    assert (out / "chart.tiff").is_file() and (out / "chart.json").is_file()


@pytest.mark.parametrize("camera", ["Nikon 5100 (NPL)", "Canon EOS 5D Mark II"])
def test_nikon_and_canon_meet_the_targets_under_a_4000_k_led(camera):
    """CIE LED-B3 (about 4100 K), BabelColor Average reflectances, shot and read noise: mean
    CIEDE2000 <= 0.6 and leave-one-out <= 0.8 (measured Nikon 0.55 / 0.74, Canon 0.28 / 0.39)."""
    _, report = fit_profile(simulate_patch_rgb(camera, "LED-B3"), reference_xyz())
    chosen = report["delta_e2000"][report["chosen"]]
    assert chosen["mean"] <= 0.6 and chosen["loo_mean"] <= 0.8


def test_linearisation_is_chosen_by_leave_one_out_both_ways():
    """Linear sensor data keep no linearisation (a cubic through six imperfect neutrals costs
    the Nikon 0.16 out of sample); the same data through an unknown tone curve need the
    neutral-row cubic, and get it (leave-one-out 0.96 against 1.33 without)."""
    rgb = simulate_patch_rgb("Nikon 5100 (NPL)", "LED-B3")
    _, linear = fit_profile(rgb, reference_xyz())
    assert linear["linearisation"] == "none"
    assert linear["loo_mean_by_linearisation"]["neutral-row cubic"] > \
        linear["loo_mean_by_linearisation"]["none"] + 0.1
    _, toned = fit_profile(rgb ** (1 / 1.6), reference_xyz())
    assert toned["linearisation"] == "neutral-row cubic"
    assert toned["loo_mean_by_linearisation"]["none"] > \
        1.25 * toned["loo_mean_by_linearisation"]["neutral-row cubic"]


def _srgb_encode(v):
    return np.where(v <= 0.0031308, 12.92 * v, 1.055 * np.clip(v, 0, None) ** (1 / 2.4) - 0.055)


def _chart_in_a_painting(tmp_path, rotate=1, vignette=0.0, dark=0.0):
    """The simulated Canon chart (binned DNG) inside a larger frame of painting-like texture,
    rotated by ``rotate`` quarter turns; optional vignetting and dark offset. Returns the linear
    image and the chart DNG's own figures."""
    import json

    from capture_pipeline.colour.raw import read_raw_binned
    from capture_pipeline.colour.simulation import write_chart_dng
    from lightsim.cli import main

    dng = tmp_path / "chart.dng"
    corners = write_chart_dng(dng, "Canon EOS 5D Mark II", "LED-B3")
    assert main(["capture", "colour", "calibrate", str(dng), "--out", str(tmp_path / "dng.json"),
                 "--report", str(tmp_path / "dng"), "--chart-corners",
                 ",".join(f"{v:g}" for v in corners.ravel())]) == 0
    chart, _ = read_raw_binned(dng)
    rng = np.random.default_rng(3)
    from scipy import ndimage

    texture = ndimage.gaussian_filter(rng.random((700, 900, 3)), (6, 6, 0)) * 0.5 + 0.1
    frame = texture.copy()
    frame[240:240 + chart.shape[0], 300:300 + chart.shape[1]] = chart
    if vignette:
        yy, xx = np.mgrid[0:700, 0:900]
        r2 = ((xx - 450) ** 2 + (yy - 350) ** 2) / (450 ** 2 + 350 ** 2)
        frame = frame * (1 - vignette * r2)[..., None]
    frame = np.rot90(frame + dark, rotate)
    report = json.loads((tmp_path / "dng" / "report.json").read_text())
    return np.ascontiguousarray(frame), report["delta_e2000"][report["chosen"]]


def _write_tiff(path, linear, encode="srgb"):
    import tifffile
    from PIL import ImageCms

    codes = _srgb_encode(linear) if encode == "srgb" else linear
    icc = ImageCms.ImageCmsProfile(ImageCms.createProfile("sRGB")).tobytes() \
        if encode == "srgb" else None
    tifffile.imwrite(path, np.round(np.clip(codes, 0, 1) * 65535).astype(np.uint16),
                     photometric="rgb", iccprofile=icc)


def test_chart_detected_in_a_rotated_srgb_tiff_of_a_painting(tmp_path):
    """A 16-bit sRGB TIFF (ICC profile) of the chart set in a textured frame and turned a
    quarter: the chart is found (OpenCV mcc), the curve decoded from the ICC profile, and the
    figures are those of the chart's own DNG."""
    import json

    from lightsim.cli import main

    frame, dng = _chart_in_a_painting(tmp_path, rotate=1)
    _write_tiff(tmp_path / "scene.tif", frame)
    assert main(["capture", "colour", "calibrate", str(tmp_path / "scene.tif"), "--out",
                 str(tmp_path / "p.json"), "--report", str(tmp_path / "r")]) == 0
    report = json.loads((tmp_path / "r" / "report.json").read_text())
    assert report["corners_from"].startswith("detected")
    assert report["input"]["transfer"] == "srgb" and "ICC" in report["input"]["transfer_source"]
    chosen = report["delta_e2000"][report["chosen"]]
    assert chosen["mean"] == pytest.approx(dng["mean"], abs=0.05)
    assert chosen["loo_mean"] == pytest.approx(dng["loo_mean"], abs=0.05)
    # Read as linear, the same file gives a much worse fit: the curve matters.
    assert main(["capture", "colour", "calibrate", str(tmp_path / "scene.tif"), "--out",
                 str(tmp_path / "q.json"), "--report", str(tmp_path / "q"), "--transfer",
                 "linear"]) == 0
    wrong = json.loads((tmp_path / "q" / "report.json").read_text())
    assert wrong["delta_e2000"][wrong["chosen"]]["loo_mean"] > 1.5 * chosen["loo_mean"]


def test_dark_and_flat_frames_undo_vignetting_and_offset(tmp_path):
    """A linear TIFF with 40 % corner vignetting and a dark offset: uncorrected the chart fit
    degrades; with the dark frame and a flat of a uniform target it matches the clean chart."""
    import json

    from lightsim.cli import main

    frame, dng = _chart_in_a_painting(tmp_path, rotate=0, vignette=0.4, dark=0.02)
    _write_tiff(tmp_path / "scene.tif", frame, encode="linear")
    flat_target = np.full((700, 900, 3), 0.6)
    yy, xx = np.mgrid[0:700, 0:900]
    r2 = ((xx - 450) ** 2 + (yy - 350) ** 2) / (450 ** 2 + 350 ** 2)
    _write_tiff(tmp_path / "flat.tif", flat_target * (1 - 0.4 * r2)[..., None] + 0.02, "linear")
    _write_tiff(tmp_path / "dark.tif", np.full((700, 900, 3), 0.02), "linear")
    corners = np.array([[300, 240], [300 + 320, 240], [300 + 320, 240 + 224], [300, 240 + 224]])
    corners = corners + np.array([[16, 16], [-16, 16], [-16, -16], [16, -16]])
    text = ",".join(f"{v:g}" for v in corners.ravel())
    results = {}
    for name, extra in (("raw", []), ("corrected", ["--dark", str(tmp_path / "dark.tif"),
                                                    "--flat", str(tmp_path / "flat.tif")])):
        assert main(["capture", "colour", "calibrate", str(tmp_path / "scene.tif"), "--out",
                     str(tmp_path / f"{name}.json"), "--report", str(tmp_path / name),
                     "--chart-corners", text, "--transfer", "linear", *extra]) == 0
        report = json.loads((tmp_path / name / "report.json").read_text())
        results[name] = report["delta_e2000"][report["chosen"]]
    assert results["corrected"]["loo_mean"] == pytest.approx(dng["loo_mean"], abs=0.05)
    assert results["raw"]["loo_mean"] > results["corrected"]["loo_mean"] + 0.2
    _write_tiff(tmp_path / "small.tif", np.full((10, 10, 3), 0.5), "linear")
    assert main(["capture", "colour", "calibrate", str(tmp_path / "scene.tif"), "--out",
                 str(tmp_path / "x.json"), "--report", str(tmp_path / "x"), "--chart-corners",
                 text, "--transfer", "linear", "--flat", str(tmp_path / "small.tif")]) == 2


def test_reference_values_from_cgats_and_csv(tmp_path):
    """The chart's own measured values in CGATS.17 (XYZ 0-100, or D50 Lab) or CSV read back to
    the same XYZ; a file with 23 patches is refused, naming it."""
    import colour

    from capture_pipeline.colour.reference import read_reference

    xyz = reference_xyz()
    lab = colour.XYZ_to_Lab(xyz, np.array([0.3457, 0.3585]))
    header = "CGATS.17\nORIGINATOR \"test\"\nNUMBER_OF_FIELDS 4\nBEGIN_DATA_FORMAT\n"
    for fields, values, name in (("SAMPLE_ID XYZ_X XYZ_Y XYZ_Z", 100 * xyz, "xyz.txt"),
                                 ("SAMPLE_ID LAB_L LAB_A LAB_B", lab, "lab.txt")):
        rows = "\n".join(f"{k + 1} " + " ".join(f"{v:.6f}" for v in row)
                         for k, row in enumerate(values))
        (tmp_path / name).write_text(f"{header}{fields}\nEND_DATA_FORMAT\nNUMBER_OF_SETS 24\n"
                                     f"BEGIN_DATA\n{rows}\nEND_DATA\n")
        np.testing.assert_allclose(read_reference(tmp_path / name), xyz, atol=1e-6)
    (tmp_path / "ref.csv").write_text("name,X,Y,Z\n" + "\n".join(
        f"p{k},{a},{b},{c}" for k, (a, b, c) in enumerate(xyz)))
    np.testing.assert_allclose(read_reference(tmp_path / "ref.csv"), xyz)
    (tmp_path / "short.csv").write_text("name,X,Y,Z\n" + "\n".join(
        f"p{k},{a},{b},{c}" for k, (a, b, c) in enumerate(xyz[:23])))
    with pytest.raises(ValueError, match="short.csv.*23 patches"):
        read_reference(tmp_path / "short.csv")


def test_apply_refuses_another_camera_and_reads_half_resolution(tmp_path, capsys):
    """A profile fitted on the Canon chart refuses a Nikon DNG (named), and still applies at
    half resolution to its own camera's frames."""
    from capture_pipeline.colour.simulation import write_chart_dng
    from lightsim.cli import main

    corners = write_chart_dng(tmp_path / "canon.dng", "Canon EOS 5D Mark II", "LED-B3")
    write_chart_dng(tmp_path / "nikon.dng", "Nikon 5100 (NPL)", "LED-B3")
    text = ",".join(f"{v:g}" for v in corners.ravel())
    assert main(["capture", "colour", "calibrate", str(tmp_path / "canon.dng"), "--out",
                 str(tmp_path / "p.json"), "--report", str(tmp_path / "r"), "--chart-corners",
                 text]) == 0
    code = main(["capture", "colour", "apply", str(tmp_path / "p.json"),
                 str(tmp_path / "canon.dng"), str(tmp_path / "nikon.dng"), "--out",
                 str(tmp_path / "out"), "--resolution", "half"])
    err = capsys.readouterr().err
    assert code == 2 and "nikon.dng" in err and "simulated Nikon" in err
    from lightsim.exr import read_render_exr

    channels, _ = read_render_exr(tmp_path / "out" / "canon.exr")
    assert channels["R"].shape == (224, 320)


def test_ciede2000_matches_colour_science_and_the_metamorfoze_variant_unweights_lightness():
    """Our CIEDE2000 equals colour-science's (itself checked against Sharma et al. 2005) on
    random pairs, and with S_L = 1 a pure lightness difference counts as |dL| at any L."""
    import colour

    from capture_pipeline.colour.ciede2000 import delta_E_CIE2000

    rng = np.random.default_rng(0)
    lab_1 = rng.uniform([0, -80, -80], [100, 80, 80], (2000, 3))
    lab_2 = lab_1 + rng.normal(0, 4, lab_1.shape)
    np.testing.assert_allclose(delta_E_CIE2000(lab_1, lab_2),
                               colour.delta_E(lab_1, lab_2, method="CIE 2000"), atol=1e-9)
    grey = np.array([[10.0, 0, 0], [50.0, 0, 0], [90.0, 0, 0]])
    lighter = grey + [3.0, 0, 0]
    np.testing.assert_allclose(delta_E_CIE2000(grey, lighter, unit_lightness_weight=True), 3.0)
    standard = delta_E_CIE2000(grey, lighter)
    assert standard[0] < 3.0 and standard[2] < 3.0  # S_L > 1 away from L = 50
