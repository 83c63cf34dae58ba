"""`lightsim capture run`: a Mitsuba-rendered capture session to a painting asset, stage by
stage, checked against the surface it was rendered from; reruns keep what still holds."""

import json

import numpy as np
import pytest

from lightsim.cli import main
from tests.test_ps import _rendered_nearby_capture, _write_layout

PITCH_MM = 0.875      # the rendered capture: 64 px over 56 mm


@pytest.fixture(scope="module")
def capture(tmp_path_factory):
    """The rig's 32 frames of the bumpy patch (16-bit PNGs + rig.json) and the truth."""
    folder = tmp_path_factory.mktemp("capture")
    images, leds, px, py, pixel_size, normals = _rendered_nearby_capture()
    assert pixel_size == PITCH_MM
    _write_layout(folder / "rig", images)      # 16-bit PNGs, divided by the brightest pixel
    # Mitsuba's pixel is (rho / pi) I cos / d^2 (1 W/sr, metres): the LED intensity in the
    # frames' units per mm^2 that makes the albedo a reflectance, as a white target would.
    intensity = float(1e6 / (np.pi * images.max()))
    manifest = {"camera": {"pixel_size_mm": pixel_size}, "plane_z_mm": 0.0,
                "images": [{"file": f"{k:03d}.png", "leds": [
                    {"position_mm": [float(v) for v in led], "intensity": [intensity] * 3}]}
                    for k, led in enumerate(leds)]}
    (folder / "rig" / "rig.json").write_text(json.dumps(manifest))
    relief = 0.6 * np.sin(px / 4) * np.cos(py / 5) + 0.3 * np.sin((px + py) / 2.5)
    return folder, {"normals": normals, "relief_mm": relief}


def _session(folder, name="session.yaml", integration="lsq", **painting):
    size = 63 * PITCH_MM
    text = (f"painting: {{title: Bumpy test panel, size_mm: [{size}, {size}], "
            f"support: {painting.get('support', 'wood')}}}\n"
            "rig: rig/rig.json\n"
            f"integration: {{method: {integration}}}\n")
    (folder / name).write_text(text)
    return folder / name


def test_capture_run_from_frames_to_asset_matches_the_rendered_surface(capture, tmp_path,
                                                                      capsys):
    """Normals within 0.5 deg of the rendered surface's (mean), relief within 5 % RMS of its
    heights in mm (no --pixel-size anywhere: the pitch travels with the maps), the albedo 0.5
    it was rendered with within 2 %; the asset, its glTF and the preview sheet written; every
    stage says it ran."""
    from capture_pipeline.maps import read_map

    folder, truth = capture
    out = tmp_path / "run"
    assert main(["capture", "run", str(_session(folder)), "--out", str(out)]) == 0
    said = capsys.readouterr().out
    for stage in ("ps", "integration", "asset", "preview"):
        assert f"{stage}: ran" in said
    summary = json.loads((out / "report.json").read_text())
    assert summary["figures"]["depth_units"] == "mm"
    normals, _ = read_map(out / "ps", "normal")
    mask, _ = read_map(out / "ps", "mask")
    angle = np.degrees(np.arccos(np.clip(np.sum(normals * truth["normals"], axis=2), -1, 1)))
    assert angle[mask].mean() < 0.5
    depth, meta = read_map(out / "integration", "depth")
    assert meta["units"] == "mm" and meta["pixel_pitch_mm"] == pytest.approx(PITCH_MM)
    heights = truth["relief_mm"] - truth["relief_mm"][mask].mean()
    error = (depth - depth[mask].mean() - heights)[mask]
    assert np.sqrt(np.mean(error**2)) < 0.05 * np.sqrt(np.mean(heights[mask] ** 2))
    albedo, _ = read_map(out / "ps", "albedo")
    grey = albedo[mask].mean(axis=1)
    assert grey.mean() == pytest.approx(0.5, rel=0.02) and grey.std() < 0.01
    asset = json.loads((out / "asset" / "report.json").read_text())
    assert asset["relief_mm"] == pytest.approx(np.ptp(truth["relief_mm"]), rel=0.1)
    assert (out / "asset" / "painting.glb").is_file()
    assert (out / "preview" / "sheet.png").stat().st_size > 10_000
    preview = json.loads((out / "preview" / "report.json").read_text())
    assert preview["relief_3d"] == "pyvista" and len(preview["panels"]) == 5   # make test has it
    from pxr import Usd

    stage = Usd.Stage.Open(str(out / "asset" / "painting.usda"))
    assert stage.GetDefaultPrim().GetAttribute("lightsim:title").Get() == "Bumpy test panel"


def test_capture_run_resumes_and_reruns_only_what_changed(capture, tmp_path, capsys):
    folder, _ = capture
    out = tmp_path / "run"
    session = _session(folder, "resume.yaml")
    assert main(["capture", "run", str(session), "--out", str(out)]) == 0
    capsys.readouterr()
    normal_time = (out / "ps" / "normal.exr").stat().st_mtime_ns
    assert main(["capture", "run", str(session), "--out", str(out)]) == 0
    said = capsys.readouterr().out
    assert said.count(": kept") == 4
    assert (out / "ps" / "normal.exr").stat().st_mtime_ns == normal_time
    _session(folder, "resume.yaml", integration="dct")         # another integration method
    assert main(["capture", "run", str(session), "--out", str(out)]) == 0
    said = capsys.readouterr().out
    assert "ps: kept" in said and "integration: ran" in said and "asset: ran" in said
    assert json.loads((out / "integration" / "report.json").read_text())["method"] == "dct"
    # an interrupted stage (started, never finished) is run again, not kept
    (out / "asset" / ".stage.json").rename(out / "asset" / ".stage-started.json")
    assert main(["capture", "run", str(session), "--out", str(out)]) == 0
    assert "asset: ran" in capsys.readouterr().out
    # a folder of that name the session did not write is never replaced without --force
    (out / "preview" / ".stage.json").unlink()
    assert main(["capture", "run", str(session), "--out", str(out)]) == 2
    assert "was not written by lightsim capture run" in capsys.readouterr().err
    assert (out / "preview" / "sheet.png").exists()


def test_capture_run_bad_input_names_the_stage_and_file_and_keeps_finished_stages(capture,
                                                                                 tmp_path,
                                                                                 capsys):
    import shutil

    folder, _ = capture
    work = tmp_path / "capture"
    shutil.copytree(folder / "rig", work / "rig")
    session = _session(work)
    out = tmp_path / "run"
    # a painting size that does not match the frames: the asset stage refuses it
    bad = work / "bad_size.yaml"
    bad.write_text(session.read_text().replace(f"{63 * PITCH_MM}, {63 * PITCH_MM}",
                                               f"{63 * PITCH_MM}, {2 * 63 * PITCH_MM}"))
    assert main(["capture", "run", str(bad), "--out", str(out)]) == 2
    error = capsys.readouterr().err
    assert "stage asset:" in error and "aspect" in error
    assert (out / "ps" / ".stage.json").is_file() and (out / "integration" / ".stage.json").is_file()
    # the session file itself
    (work / "no_size.yaml").write_text("painting: {support: wood}\nrig: rig/rig.json\n")
    assert main(["capture", "run", str(work / "no_size.yaml"), "--out", str(out)]) == 2
    assert "no_size.yaml: painting.size_mm" in capsys.readouterr().err
    (work / "typo.yaml").write_text(session.read_text() + "integraton: {method: dct}\n")
    assert main(["capture", "run", str(work / "typo.yaml"), "--out", str(out)]) == 2
    assert "unknown key(s) ['integraton']" in capsys.readouterr().err
    (work / "no_chart.yaml").write_text(session.read_text() + "colour: {transfer: linear}\n")
    assert main(["capture", "run", str(work / "no_chart.yaml"), "--out", str(out)]) == 2
    assert "colour.chart" in capsys.readouterr().err
    # a frame that is not an image: photometric stereo names it
    (work / "rig" / "005.png").write_bytes(b"not a png")
    assert main(["capture", "run", str(session), "--out", str(out)]) == 2
    error = capsys.readouterr().err
    assert "stage ps:" in error and "005.png" in error


@pytest.mark.parametrize("command", [
    ["scene", "build", "--out", "{file}/camerino.usda"],
    ["capture", "synthesize", "--out", "{file}/session"],
    ["capture", "run", "{session}", "--out", "{file}/run"],
])
def test_an_out_that_is_a_file_is_a_clear_error(capture, tmp_path, capsys, command):
    """Not a traceback: exit 2 with the path and what to do, nothing written beside it."""
    folder, _ = capture
    blocker = tmp_path / "a_file"
    blocker.write_text("in the way")
    args = [part.format(file=blocker, session=_session(folder, "blocked.yaml"))
            for part in command]
    assert main(args) == 2
    error = capsys.readouterr().err
    assert "lightsim: error:" in error and "a_file" in error and "Traceback" not in error
    assert blocker.read_text() == "in the way"
