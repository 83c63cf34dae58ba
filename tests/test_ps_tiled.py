"""Photometric stereo by bands of rows under a memory budget, with resume
(capture_pipeline.ps.tiled), against one band (all the frames at once) on the same data."""

import json

from pathlib import Path

import numpy as np
import pytest

from capture_pipeline.integration.io import read_normals
from lightsim.cli import main
from tests.test_ps import (DATA, _angular_error, _rendered_nearby_capture, _write_layout,
                           _write_rig)

DATA_MARK = pytest.mark.data(DATA)


@DATA_MARK
@pytest.mark.parametrize("method", ["ls", "robust"])
def test_tiled_route_equals_the_in_memory_route_on_the_diligent_ball(tmp_path, method):
    """48 real frames solved in 16-row bands under a 400 MB budget give the one-band normals
    (to float32 storage) and its angular error (4.15 / 2.08 deg)."""
    whole, bands = tmp_path / "whole", tmp_path / "bands"
    assert main(["capture", "ps", str(DATA), "--out", str(whole), "--method", method]) == 0
    assert main(["capture", "ps", str(DATA), "--out", str(bands), "--method", method,
                 "--memory", "400MB"]) == 0
    report = json.loads((bands / "report.json").read_text())
    assert report["route"] == "bands" and report["band_rows"] == 16 and report["bands"] == 32
    assert json.loads((whole / "report.json").read_text())["bands"] == 1
    a, b = read_normals(whole / "normal.exr"), read_normals(bands / "normal.exr")
    mask = np.isfinite(a).all(axis=2)
    assert np.array_equal(mask, np.isfinite(b).all(axis=2))
    assert np.abs(a[mask] - b[mask]).max() < 1e-5
    assert _angular_error(np.nan_to_num(b), mask) == pytest.approx(
        _angular_error(np.nan_to_num(a), mask), abs=1e-4)
    assert not (bands / ".tiles").exists()


@DATA_MARK
def test_an_interrupted_tiled_run_resumes_from_its_finished_bands(tmp_path, caplog):
    """Stopped after 5 of 32 bands, a rerun solves only the other 27 and writes the same maps
    as an uninterrupted run; a rerun with other parameters discards the bands and says so,
    --force restarts."""
    from capture_pipeline.ps.dataset import diligent_layout
    from capture_pipeline.ps.tiled import parse_memory, run_tiled

    layout = diligent_layout(DATA)
    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        run_tiled(layout, out, "ls", parse_memory("400MB"), stop_after=5)
    assert len(list((out / ".tiles").glob("band_*.npz"))) == 5
    assert not (out / "normal.exr").exists()
    assert main(["capture", "ps", str(DATA), "--out", str(out), "--method", "ls",
                 "--memory", "400MB"]) == 0
    report = json.loads((out / "report.json").read_text())
    assert report["bands_resumed"] == 5
    assert "resumed: 5 of 32 bands" in caplog.text
    clean = tmp_path / "clean"
    assert main(["capture", "ps", str(DATA), "--out", str(clean), "--method", "ls",
                 "--memory", "400MB"]) == 0
    np.testing.assert_array_equal(read_normals(out / "normal.exr"),
                                  read_normals(clean / "normal.exr"))
    other = tmp_path / "other"
    with pytest.raises(KeyboardInterrupt):
        run_tiled(layout, other, "ls", parse_memory("400MB"), stop_after=5)
    caplog.clear()
    assert main(["capture", "ps", str(DATA), "--out", str(other), "--method", "robust",
                 "--memory", "400MB"]) == 0
    assert json.loads((other / "report.json").read_text())["bands_resumed"] == 0
    assert "discarding the finished bands" in caplog.text
    with pytest.raises(KeyboardInterrupt):
        run_tiled(layout, tmp_path / "forced", "robust", parse_memory("400MB"), stop_after=1)
    run_tiled(layout, tmp_path / "forced", "ls", parse_memory("400MB"), force=True)
    assert json.loads((tmp_path / "forced" / "report.json").read_text())["bands_resumed"] == 0


def test_a_resumed_run_whose_manifest_changed_starts_again(tmp_path, caplog):
    """The issue's stale resume: a tiled run stopped, the rig's LED intensities changed, rerun.
    The bands of the old intensities are discarded (their digest is the manifest's bytes), and
    the albedo equals a clean run's with the new intensities (it would be 2x off otherwise)."""
    from capture_pipeline.ps.manifest import manifest_layout
    from capture_pipeline.ps.tiled import parse_memory, run_tiled
    from capture_pipeline.synthetic import render_capture_session
    from capture_pipeline.maps import read_map

    facts = render_capture_session(tmp_path / "session", size_px=(48, 32), alpha=0.0, seed=2)
    rig = Path(facts["session"]).with_name("rig.json")
    budget = parse_memory("260MB")          # 16 rows a band: three bands
    with pytest.raises(KeyboardInterrupt):
        run_tiled({**manifest_layout(rig), "layout": manifest_layout(rig)}, tmp_path / "run",
                  "ls", budget, stop_after=1)
    manifest = json.loads(rig.read_text())
    for image in manifest["images"]:
        for led in image["leds"]:
            led["intensity"] = [2 * v for v in led["intensity"]]
    rig.write_text(json.dumps(manifest))
    layout = manifest_layout(rig)
    report = run_tiled({**layout, "layout": layout}, tmp_path / "run", "ls", budget)
    assert report["bands"] > 1 and report["bands_resumed"] == 0
    assert "discarding the finished bands" in caplog.text
    run_tiled({**layout, "layout": layout}, tmp_path / "clean", "ls", budget)
    resumed = read_map(tmp_path / "run", "albedo")[0]
    clean = read_map(tmp_path / "clean", "albedo")[0]
    np.testing.assert_allclose(resumed, clean, atol=1e-6)


def test_a_damaged_band_is_solved_again(tmp_path, caplog):
    """A finished band that cannot be read (a disk error, a copy cut short) is solved again
    with a warning, not trusted; the maps equal an uninterrupted run's."""
    from capture_pipeline.maps import read_map
    from capture_pipeline.ps.manifest import manifest_layout
    from capture_pipeline.ps.tiled import parse_memory, run_tiled
    from capture_pipeline.synthetic import render_capture_session

    facts = render_capture_session(tmp_path / "session", size_px=(48, 32), alpha=0.0, seed=4)
    layout = manifest_layout(Path(facts["session"]).with_name("rig.json"))
    source, budget = {**layout, "layout": layout}, parse_memory("260MB")
    with pytest.raises(KeyboardInterrupt):
        run_tiled(source, tmp_path / "run", "ls", budget, stop_after=2)
    bands = sorted((tmp_path / "run" / ".tiles").glob("band_*.npz"))
    assert len(bands) == 2
    bands[1].write_bytes(bands[1].read_bytes()[:100])
    report = run_tiled(source, tmp_path / "run", "ls", budget)
    assert report["bands_resumed"] == 1 and "unreadable" in caplog.text
    run_tiled(source, tmp_path / "clean", "ls", budget)
    np.testing.assert_array_equal(read_map(tmp_path / "run", "normal")[0],
                                  read_map(tmp_path / "clean", "normal")[0])


def test_tiled_nearby_leds_and_flat_frames_on_a_rendered_capture(tmp_path):
    """The rendered 32-LED capture in 16-row bands: the nearby model (plane prior, one pass)
    stays under 1 deg (measured 0.27, as in one band) and the distant-light route with
    radiometric flat frames matches the in-memory one."""
    images, leds, px, py, pixel_size, truth = _rendered_nearby_capture()
    directions = leds / np.linalg.norm(leds, axis=1, keepdims=True)
    _write_rig(tmp_path / "paint", images, leds, pixel_size, directions)
    _write_layout(tmp_path / "flat", _rendered_nearby_capture(flat=True)[0])
    budget = ["--memory", "270MB"]
    assert main(["capture", "ps", str(tmp_path / "paint" / "rig.json"), "--out",
                 str(tmp_path / "near"), "--method", "near", *budget]) == 0
    report = json.loads((tmp_path / "near" / "report.json").read_text())
    assert report["route"] == "bands" and report["bands"] >= 2
    normals = read_normals(tmp_path / "near" / "normal.exr")
    error = np.degrees(np.arccos(np.clip(np.sum(normals * truth, 2), -1, 1))).mean()
    assert error <= 1.0
    flat = ["--flat", str(tmp_path / "flat")]
    for route, extra in (("whole", []), ("bands", budget)):
        assert main(["capture", "ps", str(tmp_path / "paint"), "--out", str(tmp_path / route),
                     "--method", "ls", *flat, *extra]) == 0
    np.testing.assert_allclose(read_normals(tmp_path / "bands" / "normal.exr"),
                               read_normals(tmp_path / "whole" / "normal.exr"), atol=1e-5)
    # the nearby model with the flat frames as its gain, in bands as in one
    for route, extra in (("near_whole", []), ("near_bands", budget)):
        assert main(["capture", "ps", str(tmp_path / "paint" / "rig.json"), "--out",
                     str(tmp_path / route), "--method", "near", *flat, *extra]) == 0
        normals = read_normals(tmp_path / route / "normal.exr")
        assert np.degrees(np.arccos(np.clip(np.sum(normals * truth, 2), -1, 1))).mean() <= 1.0
    np.testing.assert_allclose(read_normals(tmp_path / "near_bands" / "normal.exr"),
                               read_normals(tmp_path / "near_whole" / "normal.exr"), atol=2e-3)


@DATA_MARK
def test_memory_budget_parsing_and_too_small_budgets(tmp_path, capsys):
    from capture_pipeline.ps.tiled import band_rows, parse_memory

    assert parse_memory("6GB") == 6 * 2**30 and parse_memory("512MiB") == 512 * 2**20
    with pytest.raises(ValueError, match="--memory"):
        parse_memory("lots")
    assert band_rows(6 * 2**30, 32, 11656, 8742) % 16 == 0
    assert main(["capture", "ps", str(DATA), "--out", str(tmp_path / "a"), "--memory",
                 "100MB"]) == 2
    assert "give at least" in capsys.readouterr().err


@pytest.mark.parametrize("split", [None, ((0.15, 0.25), (0.35, 0.7))])
def test_tiled_near_route_fits_the_specular_lobe(tmp_path, split):
    """The varnished patch (GGX 0.3, ior 1.55) solved in bands: the lobe fitted on the pixel
    sample (here every pixel) with its three normal alternations gives the in-memory route's
    roughness within 20 % and writes roughness.exr, specular.exr and materials.png; with two
    varnishes and ``--materials 2`` each half gets its own roughness within 20 %."""
    import cv2

    from lightsim.exr import read_render_exr

    images, leds, *_, pixel_size, truth = _rendered_nearby_capture(
        alpha=0.0 if split else 0.3, split=split)
    _write_rig(tmp_path / "paint", images, leds, pixel_size)
    out = tmp_path / "out"
    materials = ["--materials", "2"] if split else []
    assert main(["capture", "ps", str(tmp_path / "paint" / "rig.json"), "--out", str(out),
                 "--method", "near", "--memory", "270MB", *materials]) == 0
    report = json.loads((out / "report.json").read_text())
    assert report["route"] == "bands" and report["bands"] >= 2
    lobe = report["specular_lobe"]
    roughness = read_render_exr(out / "roughness.exr")[0]["Y"]
    assert read_render_exr(out / "specular.exr")[0]["Y"].max() > 0
    labels = cv2.imread(str(out / "materials.png"), cv2.IMREAD_UNCHANGED)
    if split:
        dark, light = (cluster["roughness"] for cluster in lobe["clusters"])
        assert abs(dark - 0.15) <= 0.2 * 0.15 and abs(light - 0.35) <= 0.2 * 0.35, lobe
        assert (labels[:, :28] == 1).mean() > 0.95 and (labels[:, 36:] == 2).mean() > 0.95
        assert np.median(roughness[:, 36:]) == pytest.approx(light, rel=1e-5)
    else:
        assert abs(lobe["roughness"] - 0.3) <= 0.2 * 0.3, lobe
        assert np.allclose(roughness[labels > 0], lobe["roughness"], rtol=1e-5)
        # Stopped in the second pass (after one band without highlights), a rerun resumes
        # there and writes the uninterrupted run's maps.
        from capture_pipeline.ps.manifest import manifest_layout
        from capture_pipeline.ps.tiled import parse_memory, run_tiled

        layout = manifest_layout(tmp_path / "paint" / "rig.json")
        again = tmp_path / "again"
        with pytest.raises(KeyboardInterrupt):
            run_tiled({**layout, "layout": layout}, again, "near", parse_memory("270MB"),
                      stop_after=report["bands"] + 1)
        assert len(list((again / ".tiles").glob("clean_*.npz"))) == 1
        assert main(["capture", "ps", str(tmp_path / "paint" / "rig.json"), "--out",
                     str(again), "--method", "near", "--memory", "270MB"]) == 0
        resumed = json.loads((again / "report.json").read_text())
        assert resumed["bands_resumed"] == report["bands"] + 1
        np.testing.assert_array_equal(read_normals(again / "normal.exr"),
                                      read_normals(out / "normal.exr"))
