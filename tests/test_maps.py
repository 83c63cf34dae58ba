"""The map contract: every map says what it is, and a stage refuses what it cannot use."""

import json

import numpy as np
import pytest

from capture_pipeline.maps import MAPS, MapError, read_map, write_map


@pytest.mark.parametrize("name", sorted(MAPS))
def test_every_map_round_trips_with_its_metadata(tmp_path, name):
    rng = np.random.default_rng(1)
    shape = (7, 9)
    if name == "normal":
        values = rng.normal(size=shape + (3,))
        values /= np.linalg.norm(values, axis=2, keepdims=True)
    elif name == "mask":
        values = rng.random(shape) > 0.5
    elif name == "materials":
        values = rng.integers(0, 4, shape)
    elif name == "albedo":
        values = rng.random(shape + (3,))
    else:
        values = rng.random(shape)
    units = "px" if name == "depth" else None
    write_map(tmp_path, name, values, units=units, pitch_mm=0.043)
    back, meta = read_map(tmp_path, name, shape=shape)
    assert meta["map"] == name and meta["pixel_pitch_mm"] == 0.043
    assert meta["units"] == (units or MAPS[name].units[0]) and meta["size"] == [9, 7]
    np.testing.assert_allclose(back, values, atol=1e-6)      # float32 EXR, exact PNG masks
    if MAPS[name].png and MAPS[name].channels:    # the PNG companion carries it too
        png, png_meta = read_map(tmp_path / f"{name}.png", name)
        assert png_meta == meta
        np.testing.assert_allclose(png, values, atol=1.5 / 65535)


def test_refusals_name_the_file(tmp_path):
    write_map(tmp_path, "depth", np.zeros((4, 5)), units="px", pitch_mm=0.1)
    path = tmp_path / "depth.exr"
    with pytest.raises(MapError, match="depth.exr.*'px', expected 'mm'"):
        read_map(path, "depth", units="mm")
    with pytest.raises(MapError, match="depth.exr.*5x4, the normals 6x4"):
        read_map(path, "depth", shape=(4, 6), against="the normals")
    with pytest.raises(MapError, match="pitch is 0.1 mm, expected 0.2 mm"):
        read_map(path, "depth", pitch_mm=0.2)
    read_map(path, "depth", pitch_mm=0.1005)            # within 1 %
    path.rename(tmp_path / "normal.exr")
    with pytest.raises(MapError, match="holds the 'depth' map, not 'normal'"):
        read_map(tmp_path / "normal.exr", "normal")
    with pytest.raises(MapError, match="no roughness.exr or roughness.png"):
        read_map(tmp_path, "roughness")
    (tmp_path / "bad.exr").write_bytes(b"not an exr")
    with pytest.raises(MapError, match="bad.exr: not a readable EXR"):
        read_map(tmp_path / "bad.exr", "albedo")
    with pytest.raises(ValueError, match="units 'inches'"):
        write_map(tmp_path, "depth", np.zeros((2, 2)), units="inches")
    with pytest.raises(ValueError, match="pixel pitch"):
        write_map(tmp_path, "albedo", np.zeros((2, 2, 3)), pitch_mm=float("nan"))


def test_foreign_files_are_read_with_assumed_units_except_depth(tmp_path):
    """A file without the metadata (another tool's) is read as the contract's default, said
    so; depth without declared units is refused: pixels are never read as millimetres."""
    import OpenEXR

    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    OpenEXR.File(header, {"R": np.ones((3, 4), np.float32), "G": np.zeros((3, 4), np.float32),
                          "B": np.zeros((3, 4), np.float32)}).write(str(tmp_path / "normal.exr"))
    normals, meta = read_map(tmp_path, "normal")
    assert meta["assumed"] and normals.shape == (3, 4, 3)
    OpenEXR.File(header, {"Z": np.ones((3, 4), np.float32)}).write(str(tmp_path / "depth.exr"))
    with pytest.raises(MapError, match="declares no units"):
        read_map(tmp_path, "depth")


def test_photometric_stereo_writes_the_contract_with_the_rigs_pitch(tmp_path):
    """A rig manifest's camera gives the maps their pitch; roughness (an assumed lobe, said so)
    and specular (observed minus Lambertian) are written for every method; integration then
    writes depth in mm by itself."""
    from lightsim.cli import main
    from tests.test_ps import _rendered_nearby_capture, _write_rig

    images, leds, _, _, pixel_size, _ = _rendered_nearby_capture()
    _write_rig(tmp_path / "rig", images, leds, pixel_size)
    out = tmp_path / "ps"
    assert main(["capture", "ps", str(tmp_path / "rig" / "rig.json"), "--method", "ls",
                 "--out", str(out)]) == 0
    report = json.loads((out / "report.json").read_text())
    assert report["maps"]["pixel_pitch_mm"] == pytest.approx(pixel_size)
    assert report["maps"]["roughness"].startswith("assumed")
    for name in ("albedo", "normal", "mask", "residual", "roughness", "specular"):
        assert read_map(out, name)[1]["pixel_pitch_mm"] == pytest.approx(pixel_size)
    depth_dir = tmp_path / "depth"
    assert main(["capture", "integrate", str(out / "normal.exr"), "--mask",
                 str(out / "mask.png"), "--out", str(depth_dir)]) == 0
    _, meta = read_map(depth_dir, "depth")
    assert meta["units"] == "mm" and meta["pixel_pitch_mm"] == pytest.approx(pixel_size)
    assert main(["capture", "integrate", str(out / "normal.exr"), "--pixel-size",
                 str(2 * pixel_size), "--out", str(tmp_path / "d2")]) == 2
