"""Grid meshes and the painting asset (USD + glTF), from synthetic maps written to files."""

import json
import struct

import numpy as np
import pytest

from capture_pipeline.mesh import export_mesh, grid_mesh
from lightsim.cli import main


def test_grid_mesh_area_orientation_and_uvs():
    depth = np.zeros((11, 21))
    mesh = grid_mesh(depth, pixel_pitch_mm=0.5)
    tm = mesh.to_trimesh()
    assert tm.area == pytest.approx(10.0 * 5.0)  # 20 x 10 pixels of 0.5 mm
    assert np.all(tm.face_normals[:, 2] > 0.999)  # facing the viewer
    np.testing.assert_allclose(mesh.st.min(axis=0), [0, 0])
    np.testing.assert_allclose(mesh.st.max(axis=0), [1, 1])
    top_left = mesh.vertices[np.argmin(mesh.vertices[:, 0] - mesh.vertices[:, 1])]
    assert top_left[1] == pytest.approx(5.0)  # row 0 is the top (y up)
    masked = np.ones(depth.shape, bool)
    masked[:, :10] = False
    assert len(grid_mesh(depth, masked).faces) < len(mesh.faces)
    with pytest.raises(ValueError, match="fewer than three"):
        grid_mesh(depth, np.zeros(depth.shape, bool))


@pytest.mark.parametrize("suffix", [".ply", ".obj", ".glb"])
def test_mesh_export_round_trips(tmp_path, suffix):
    import trimesh

    y, x = np.mgrid[0:16, 0:24]
    mesh = grid_mesh(0.2 * np.sin(x / 3.0) * np.cos(y / 4.0), pixel_pitch_mm=0.1, step=2)
    path = export_mesh(mesh, tmp_path / f"relief{suffix}")
    loaded = trimesh.load(path, force="mesh", process=False)
    assert len(loaded.faces) == len(mesh.faces)


def _maps(folder, size=(48, 60), checkered_blue=False):
    """A canvas with a bumpy relief: albedo PNG (sRGB, as a foreign file), normal EXR from the
    relief, roughness and depth (mm) through the map contract."""
    from PIL import Image

    from capture_pipeline.maps import write_map

    h, w = size
    folder.mkdir(parents=True, exist_ok=True)
    y, x = np.mgrid[0:h, 0:w].astype(float)
    pitch = 0.5
    depth = 0.3 * np.sin(x / 4.0) * np.sin(y / 5.0)
    dzdx, dzdy_rows = np.gradient(depth, axis=1) / pitch, np.gradient(depth, axis=0) / pitch
    n = np.stack([-dzdx, dzdy_rows, np.ones_like(depth)], axis=2)
    n /= np.linalg.norm(n, axis=2, keepdims=True)
    # checkered_blue: a pixel checkerboard, whose mip level keeps its light only if averaged
    # in linear light
    blue = np.where((x + y) % 2, 0.6, 0.1) if checkered_blue else np.full_like(x, 0.3)
    albedo = np.stack([x / w, y / h, blue], axis=2)
    Image.fromarray(np.round(albedo * 255).astype(np.uint8)).save(folder / "albedo.png")
    write_map(folder, "normal", n)
    write_map(folder, "roughness", np.full((h, w), 0.35))
    write_map(folder, "depth", depth, units="mm")
    return (w - 1) * pitch, (h - 1) * pitch


def test_painting_asset_usd_gltf_and_pyramids(tmp_path):
    from pxr import Usd, UsdGeom

    from lightsim.mitsuba.variant import mitsuba
    from lightsim.usd.materials import MaterialTranslator
    from lightsim.usd.stage import open_stage
    from scenes.compliance import check_compliance

    width, height = _maps(tmp_path / "maps", size=(300, 400), checkered_blue=True)
    out = tmp_path / "asset"
    assert main(["capture", "asset", str(tmp_path / "maps"), "--support", "canvas",
                 "--size-mm", str(width), str(height), "--out", str(out)]) == 0
    errors, _ = check_compliance(out / "painting.usda")
    assert errors == []
    stage = Usd.Stage.Open(str(out / "painting.usda"))
    assert UsdGeom.GetStageMetersPerUnit(stage) == 0.001
    painting = stage.GetDefaultPrim()
    assert Usd.ModelAPI(painting).GetKind() == "component"
    assert painting.GetAttribute("lightsim:support").Get() == "canvas"
    extent = UsdGeom.Mesh(stage.GetPrimAtPath("/Painting/Canvas")).GetExtentAttr().Get()
    assert (extent[1][0] - extent[0][0], extent[1][1] - extent[0][1]) == pytest.approx(
        (width, height), rel=1e-5)
    # The varnish keeps its refractive index through the translator.
    from pxr import UsdShade

    mi, _ = mitsuba()
    info = open_stage(out / "painting.usda")
    surface = UsdShade.Shader(info.stage.GetPrimAtPath("/Painting/Looks/Paint/PreviewSurface"))
    bsdf = MaterialTranslator(mi, info, lambda p, m: None).preview_surface(surface)
    assert bsdf["bsdf"]["type"] == "normalmap"
    assert bsdf["bsdf"]["bsdf"]["eta"] == pytest.approx(1.45)
    # glTF: KHR_materials_ior with the same index, textures embedded.
    data = (out / "painting.glb").read_bytes()
    length = struct.unpack_from("<I", data, 12)[0]
    document = json.loads(data[20:20 + length])
    assert "KHR_materials_ior" in document["extensionsUsed"]
    material = document["materials"][0]
    assert material["extensions"]["KHR_materials_ior"]["ior"] == pytest.approx(1.45)
    assert {"normalTexture", "pbrMetallicRoughness"} <= set(material)
    import trimesh

    assert len(trimesh.load(out / "painting.glb", force="mesh").faces) > 1000
    report = json.loads((out / "report.json").read_text())
    assert report["pyramids"]["albedo.png"] == ["albedo_mip1.png"]  # 400 px -> 200 px
    assert (out / "textures" / "albedo_mip1.png").is_file()
    assert report["relief_mm"] == pytest.approx(0.6, rel=0.05)
    from PIL import Image

    from lightsim.display import srgb_decode

    def linear_mean(name):  # the albedo's mean in linear light, per channel
        pixels = np.asarray(Image.open(out / "textures" / name), np.float64)[..., :3] / 255
        return srgb_decode(pixels).reshape(-1, 3).mean(axis=0)

    # the mip level keeps the light the albedo reflects (8-bit rounding: within 1 %)
    assert linear_mean("albedo_mip1.png") == pytest.approx(linear_mean("albedo.png"), rel=0.01)


def test_mip_levels_of_colour_are_averaged_in_linear_light():
    """A pixel checkerboard of sRGB 0 and 255 halves to linear 0.5, which sRGB encodes as
    1.055 * 0.5^(1/2.4) - 0.055 = 0.7354: 188 of 255 (16-bit: 48191 of 65535); data maps
    (normals, roughness) halve as they are (128)."""
    from capture_pipeline.asset.pyramid import fit_texture, mip_levels

    board = np.indices((512, 512)).sum(axis=0) % 2
    for dtype, top, expected in ((np.uint8, 255, 188), (np.uint16, 65535, 48191)):
        pixels = np.repeat((board * top).astype(dtype)[..., None], 3, axis=2)
        (level, half), = list(mip_levels(pixels, min_size=256, srgb=True))
        assert level == 1 and half.shape == (256, 256, 3) and half.dtype == dtype
        assert np.all(np.abs(half.astype(int) - expected) <= 1), np.unique(half)
    data = np.repeat((board * 255).astype(np.uint8)[..., None], 3, axis=2)
    assert np.all(np.abs(next(mip_levels(data, 256))[1].astype(int) - 128) <= 1)
    assert fit_texture(data, srgb=True) is data                       # it fits a GPU


def test_asset_bad_inputs(tmp_path, capsys):
    width, height = _maps(tmp_path / "maps")
    args = ["capture", "asset", str(tmp_path / "maps"), "--support", "canvas", "--out",
            str(tmp_path / "asset")]
    assert main(args + ["--size-mm", str(width), str(2 * height)]) == 2
    assert "aspect" in capsys.readouterr().err
    assert main(["capture", "asset", str(tmp_path / "none"), "--support", "wood",
                 "--size-mm", "10", "10", "--out", str(tmp_path / "b")]) == 2
    (tmp_path / "maps" / "roughness.exr").unlink()
    assert main(args + ["--size-mm", str(width), str(height)]) == 2
    assert "roughness" in capsys.readouterr().err


def test_camerino_references_a_captured_painting(tmp_path):
    """`lightsim scene build --asset Alfonso=...` replaces the placeholder canvas by the asset,
    scaled from millimetres and set in the frame; the composed scene still validates."""
    from pxr import Usd, UsdGeom

    from scenes.camerino import PAINTINGS
    from scenes.compliance import check_compliance

    width, height = PAINTINGS["Alfonso"]["canvas_mm"]
    maps = tmp_path / "maps"
    _maps(maps, size=(128, 100))
    asset = tmp_path / "scene" / "assets" / "alfonso"
    assert main(["capture", "asset", str(maps), "--support", "canvas", "--size-mm",
                 str(width), str(width * 127 / 99), "--out", str(asset)]) == 0
    scene = tmp_path / "scene" / "camerino.usda"
    assert main(["scene", "build", "--out", str(scene), "--asset",
                 "Alfonso=./assets/alfonso/painting.usda"]) == 0
    stage = Usd.Stage.Open(str(scene))
    canvas = stage.GetPrimAtPath("/Camerino/Paintings/Alfonso/Canvas")
    box = UsdGeom.BBoxCache(Usd.TimeCode.Default(), ["default"]).ComputeWorldBound(
        canvas).ComputeAlignedRange()
    size = box.GetSize()
    assert size[0] == pytest.approx(width / 1000.0, rel=1e-3)
    frame = stage.GetPrimAtPath("/Camerino/Paintings/Alfonso/Frame")
    frame_box = UsdGeom.BBoxCache(Usd.TimeCode.Default(), ["default"]).ComputeWorldBound(
        frame).ComputeAlignedRange()
    centre, frame_centre = box.GetMidpoint(), frame_box.GetMidpoint()
    assert centre[0] == pytest.approx(frame_centre[0], abs=0.01)
    assert check_compliance(scene)[0] == []


def _strokes(h=120, w=160, count=40, seed=0):
    """A painting-like relief (mm): flat ground with elongated brush strokes 0.2 mm high."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:h, 0:w].astype(float)
    depth = np.zeros((h, w))
    for _ in range(count):
        cx, cy, angle = rng.uniform(0, w), rng.uniform(0, h), rng.uniform(0, np.pi)
        u = (x - cx) * np.cos(angle) + (y - cy) * np.sin(angle)
        v = -(x - cx) * np.sin(angle) + (y - cy) * np.cos(angle)
        depth += 0.2 * np.exp(-(u / 12) ** 2 - (v / 1.5) ** 2)
    return depth


def _heights_on_grid(mesh, pitch, shape):
    """Rasterise a height-field mesh back onto the pixel grid (barycentric interpolation)."""
    h, w = shape
    out = np.full(shape, np.nan)
    triangles = mesh.vertices[mesh.faces]
    for cols, rows, z in zip(triangles[..., 0] / pitch, (h - 1) - triangles[..., 1] / pitch,
                             triangles[..., 2]):
        rr, cc = np.mgrid[int(np.floor(rows.min())):int(np.ceil(rows.max())) + 1,
                          int(np.floor(cols.min())):int(np.ceil(cols.max())) + 1]
        basis = np.array([[cols[0] - cols[2], cols[1] - cols[2]],
                          [rows[0] - rows[2], rows[1] - rows[2]]])
        weights = np.linalg.solve(basis, np.stack([cc.ravel() - cols[2], rr.ravel() - rows[2]]))
        weights = np.vstack([weights, 1 - weights.sum(axis=0)])
        inside = (weights >= -1e-9).all(axis=0)
        out[rr.ravel()[inside], cc.ravel()[inside]] = (weights[:, inside] * z[:, None]).sum(axis=0)
    return out


def test_quadric_decimation_keeps_the_relief_better_than_subsampling():
    """At the triangle count of every 4th vertex (5 % of the grid), quadric error metrics keep
    brush strokes 5x better than uniform subsampling (RMS 0.005 vs 0.027 mm, measured), cover
    the whole painting (the border is kept) and keep the texture map."""
    from capture_pipeline.mesh import decimate_Garland1997

    depth = _strokes()
    full = grid_mesh(depth, pixel_pitch_mm=0.1)
    uniform = grid_mesh(depth, pixel_pitch_mm=0.1, step=4)
    decimated = decimate_Garland1997(full, len(uniform.faces) / len(full.faces))
    assert len(decimated.faces) == pytest.approx(len(uniform.faces), rel=0.02)
    h_uniform = _heights_on_grid(uniform, 0.1, depth.shape)
    h_quadric = _heights_on_grid(decimated, 0.1, depth.shape)
    assert not np.isnan(h_quadric).any()
    rms_quadric = np.sqrt(np.mean((h_quadric - depth) ** 2))
    rms_uniform = np.sqrt(np.nanmean((h_uniform - depth) ** 2))
    # measured 0.0051 against 0.0272 mm (ratio 0.189): the README's 5x, held within 15 %
    assert rms_quadric < 0.22 * rms_uniform and rms_quadric < 0.02 * np.ptp(depth)
    # st stays the affine map of (x, y) that the full grid defines.
    np.testing.assert_allclose(decimated.st[:, 0], decimated.vertices[:, 0] / (159 * 0.1),
                               atol=1e-9)
    with pytest.raises(ValueError, match="fraction"):
        decimate_Garland1997(full, 0.0)


@pytest.mark.parametrize("decimate", [None, 0.1])
def test_solid_panel_is_closed_with_the_exact_volume(decimate):
    """Front + flat back + walls: watertight, outward (positive volume), and its volume is the
    integral of (z - z_back) over the front's triangles."""
    import trimesh

    from capture_pipeline.mesh import decimate_Garland1997, solid_panel

    front = grid_mesh(_strokes(40, 60, 8), pixel_pitch_mm=0.5)
    if decimate:
        front = decimate_Garland1997(front, decimate)
    panel = solid_panel(front, 12.0)
    closed = trimesh.Trimesh(panel.vertices, panel.faces, process=False)
    assert closed.is_watertight and closed.is_winding_consistent
    z_back = front.vertices[:, 2].min() - 12.0
    tri = front.vertices[front.faces]
    edge1, edge2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    area_xy = 0.5 * (edge1[:, 0] * edge2[:, 1] - edge1[:, 1] * edge2[:, 0])
    expected = float(np.sum(area_xy * (tri[:, :, 2].mean(axis=1) - z_back)))
    assert closed.volume == pytest.approx(expected, rel=1e-9)
    painted, wood = panel.parts()
    assert len(painted.faces) == len(front.faces)
    assert np.all(trimesh.Trimesh(wood.vertices, wood.faces).face_normals[:, 2] < 0.5)
    with pytest.raises(ValueError, match="thickness"):
        solid_panel(front, 0.0)


def test_pyramidal_tiff_levels_and_tiles_read_back_by_tifffile(tmp_path):
    """An independent reader (tifffile) finds tiled levels halving from the exact map."""
    import tifffile

    from capture_pipeline.asset.pyramid import TIFF_TILE, write_pyramidal_tiff

    pixels = (np.random.default_rng(0).random((700, 900, 3)) * 65535).astype(np.uint16)
    write_pyramidal_tiff(tmp_path / "albedo.tif", pixels)
    with tifffile.TiffFile(tmp_path / "albedo.tif") as tif:
        shapes = [page.shape for page in tif.pages]
        assert all(page.is_tiled and page.tilewidth == TIFF_TILE for page in tif.pages)
        np.testing.assert_array_equal(tif.pages[0].asarray(), pixels)
    assert shapes[:3] == [(700, 900, 3), (350, 450, 3), (175, 225, 3)]
    with pytest.raises(ValueError, match="uint8 or uint16"):
        write_pyramidal_tiff(tmp_path / "bad.tif", pixels.astype(np.float32))


def test_asset_with_panel_decimation_and_gigapixel_textures(tmp_path, monkeypatch):
    """--panel-mm adds /Painting/Panel (wood) closing the painting; --decimate thins the
    canvas; a map longer than the GPU limit (patched to 256 px here) is referenced at the
    level that fits and kept whole in a pyramidal TIFF. The stage stays compliant and the
    varnish's ior goes to the paint only."""
    import trimesh
    from pxr import Usd, UsdGeom, UsdShade

    from capture_pipeline.asset import pyramid
    from scenes.compliance import check_compliance

    monkeypatch.setattr(pyramid, "MAX_TEXTURE_SIZE", 256)
    width, height = _maps(tmp_path / "maps", size=(300, 400))
    out = tmp_path / "asset"
    assert main(["capture", "asset", str(tmp_path / "maps"), "--support", "wood", "--size-mm",
                 str(width), str(height), "--out", str(out), "--decimate", "0.2",
                 "--panel-mm", "25"]) == 0
    errors, _ = check_compliance(out / "painting.usda")
    assert errors == []
    report = json.loads((out / "report.json").read_text())
    assert report["triangles"] == pytest.approx(0.2 * report["grid_triangles"], rel=0.02)
    assert report["texture_size"] == [200, 150] and report["pyramidal_tiffs"] == [
        "albedo.tif", "normal.tif", "roughness.tif"]
    stage = Usd.Stage.Open(str(out / "painting.usda"))
    canvas = UsdGeom.Mesh(stage.GetPrimAtPath("/Painting/Canvas"))
    panel = UsdGeom.Mesh(stage.GetPrimAtPath("/Painting/Panel"))
    points = np.concatenate([np.array(canvas.GetPointsAttr().Get()),
                             np.array(panel.GetPointsAttr().Get())])
    assert np.ptp(points[:, 2]) == pytest.approx(25.0 + report["relief_mm"], rel=1e-3)
    bound = UsdShade.MaterialBindingAPI(panel.GetPrim()).ComputeBoundMaterial()[0]
    assert bound.GetPath() == "/Painting/Looks/Wood"
    data = (out / "painting.glb").read_bytes()
    length = struct.unpack_from("<I", data, 12)[0]
    document = json.loads(data[20:20 + length])
    iors = {m["name"]: m.get("extensions", {}).get("KHR_materials_ior") for m in
            document["materials"]}
    assert iors["paint"] == {"ior": 1.55} and iors["wood"] is None
    scene = trimesh.load(out / "painting.glb")
    merged = trimesh.util.concatenate(list(scene.geometry.values()))
    merged.merge_vertices(merge_tex=True, merge_norm=True)
    assert merged.is_watertight


def _gltf_validator_report(path) -> dict:
    """The Khronos glTF validator's report (the npm package ``make bootstrap`` installs)."""
    import subprocess
    import sys
    from pathlib import Path

    modules = Path(sys.prefix) / "node" / "node_modules"       # beside the venv's packages
    assert (modules / "gltf-validator").is_dir(), "run `make bootstrap` (npm gltf-validator)"
    script = ("const v = require('gltf-validator'); const fs = require('fs');"
              "v.validateBytes(new Uint8Array(fs.readFileSync(process.argv[1])))"
              ".then(r => console.log(JSON.stringify(r)))"
              ".catch(e => { console.error(e); process.exit(1); });")
    result = subprocess.run(["node", "-e", script, str(path)], capture_output=True, text=True,
                            env={"NODE_PATH": str(modules), "PATH": "/usr/bin:/bin"},
                            check=True)
    return json.loads(result.stdout)


def _glb_document(path):
    """(JSON document, binary chunk) of a GLB, parsed by hand."""
    data = path.read_bytes()
    length = struct.unpack_from("<I", data, 12)[0]
    document = json.loads(data[20:20 + length])
    return document, data[20 + length + 8:]


def _accessor(document, binary, index):
    accessor = document["accessors"][index]
    view = document["bufferViews"][accessor["bufferView"]]
    width = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}[accessor["type"]]
    dtype = np.uint32 if accessor["componentType"] == 5125 else np.float32
    values = np.frombuffer(binary, dtype, accessor["count"] * width, view["byteOffset"])
    return values.reshape(accessor["count"], width) if width > 1 else values


@pytest.mark.parametrize("panel", [False, True])
def test_gltf_passes_the_khronos_validator_and_is_the_right_way_up(tmp_path, panel):
    """Zero errors and warnings from the Khronos validator; NORMAL and TANGENT present; the
    painting's top-left corner carries texture coordinate (0, 0), which glTF defines as the
    image's first pixel (the file used to be upside down: v flipped twice)."""
    import cv2

    width, height = _maps(tmp_path / "maps", size=(40, 50))
    out = tmp_path / "asset"
    extra = ["--panel-mm", "20"] if panel else []
    assert main(["capture", "asset", str(tmp_path / "maps"), "--support", "wood", "--size-mm",
                 str(width), str(height), "--out", str(out), *extra]) == 0
    report = _gltf_validator_report(out / "painting.glb")
    assert report["issues"]["numErrors"] == 0, report["issues"]["messages"]
    assert report["issues"]["numWarnings"] == 0, report["issues"]["messages"]
    document, binary = _glb_document(out / "painting.glb")
    primitive = document["meshes"][0]["primitives"][0]
    assert {"POSITION", "NORMAL", "TANGENT", "TEXCOORD_0"} <= set(primitive["attributes"])
    position = _accessor(document, binary, primitive["attributes"]["POSITION"])
    uv = _accessor(document, binary, primitive["attributes"]["TEXCOORD_0"])
    top_left = np.argmin(position[:, 0] - position[:, 1])
    bottom_right = np.argmax(position[:, 0] - position[:, 1])
    np.testing.assert_allclose(uv[top_left], [0, 0], atol=1e-6)
    np.testing.assert_allclose(uv[bottom_right], [1, 1], atol=1e-6)
    # and the embedded base colour's first pixel is the albedo's top-left (red 0, green 0)
    image = document["images"][document["textures"][document["materials"][0][
        "pbrMetallicRoughness"]["baseColorTexture"]["index"]]["source"]]
    view = document["bufferViews"][image["bufferView"]]
    png = cv2.imdecode(np.frombuffer(binary[view["byteOffset"]:view["byteOffset"]
                                            + view["byteLength"]], np.uint8), cv2.IMREAD_COLOR)
    assert png[0, 0, 2] < 10 and png[0, 0, 1] < 10 and png[-1, -1, 2] > 200


def test_depth_in_pixels_is_converted_and_relative_depth_refused(tmp_path, capsys):
    """Depth in pixels (an integration without a pitch) becomes mm through the pitch the
    painting's size gives; a perspective integration's relative depth is refused; maps that
    declare another pitch than --size-mm implies are refused with the difference."""
    from capture_pipeline.maps import read_map, write_map

    width, height = _maps(tmp_path / "maps", size=(48, 60))      # pitch 0.5 mm
    depth, _ = read_map(tmp_path / "maps", "depth")
    write_map(tmp_path / "maps", "depth", depth / 0.5, units="px")
    args = ["capture", "asset", str(tmp_path / "maps"), "--support", "canvas", "--size-mm",
            str(width), str(height)]
    assert main(args + ["--out", str(tmp_path / "a")]) == 0
    report = json.loads((tmp_path / "a" / "report.json").read_text())
    assert report["relief_mm"] == pytest.approx(np.ptp(depth), rel=0.02)
    assert report["depth"].startswith("pixels x 0.5 mm")
    write_map(tmp_path / "maps", "depth", depth, units="relative")
    assert main(args + ["--out", str(tmp_path / "b")]) == 2
    assert "relative" in capsys.readouterr().err
    write_map(tmp_path / "maps", "depth", depth, units="mm", pitch_mm=0.25)
    assert main(args + ["--out", str(tmp_path / "c")]) == 2
    assert "+100.0 %" in capsys.readouterr().err


def test_relief_outliers_are_reported(tmp_path):
    from capture_pipeline.maps import read_map, write_map

    width, height = _maps(tmp_path / "maps", size=(48, 60))
    depth, _ = read_map(tmp_path / "maps", "depth")
    depth[10, 10] = 400.0
    write_map(tmp_path / "maps", "depth", depth, units="mm")
    assert main(["capture", "asset", str(tmp_path / "maps"), "--support", "canvas",
                 "--size-mm", str(width), str(height), "--out", str(tmp_path / "a")]) == 0
    report = json.loads((tmp_path / "a" / "report.json").read_text())
    assert report["relief_outliers"] == 1
    assert report["relief_p99_mm"] == pytest.approx(0.6, rel=0.1)


def _front_render(tmp_path, asset, name):
    """Y of the asset seen from the front (orthographic) under a distant light from the upper
    left, rendered by lightsim (Mitsuba), 2 px per map pixel."""
    from pxr import Sdf, UsdGeom, UsdLux

    from lightsim.render import RenderSettings, render_channels
    from tests import usd_builders as ub

    path = tmp_path / f"{name}.usda"
    stage = ub.new_stage(path, meters_per_unit=0.001)
    holder = stage.DefinePrim("/World/Painting")
    holder.GetReferences().AddReference(str(asset / "painting.usda"))
    light = UsdLux.DistantLight.Define(stage, "/World/Sun")
    light.CreateIntensityAttr(1000.0)
    UsdGeom.XformCommonAPI(light).SetRotate((25.0, -35.0, 0.0))
    extent = UsdGeom.Mesh(stage.GetPrimAtPath("/World/Painting/Canvas")).GetExtentAttr().Get()
    (x0, y0, _), (x1, y1, _) = extent
    camera = ub.camera(stage, "/World/Camera", ((x0 + x1) / 2, (y0 + y1) / 2, 100.0),
                       aperture=(x1 - x0, y1 - y0), clipping=(1.0, 1000.0), orthographic=True)
    camera.GetPrim().CreateAttribute("lightsim:dummy", Sdf.ValueTypeNames.Bool)
    stage.Save()
    channels, _ = render_channels(path, settings=RenderSettings(
        spp=16, pass_spp=16, resolution=(94, 118), max_depth=2, rfilter="box"), vision=False)
    return channels[..., 1]


def test_normal_map_on_the_displaced_mesh_shades_as_on_the_flat_one(tmp_path):
    """The tangent-space bake: rendered by Mitsuba from the front, the asset with its relief in
    the mesh (and only the remaining detail in the normal map) shades like the flat asset
    whose normal map holds the whole relief, within 1 % mean; the old map (the full normals on
    the displaced mesh, the relief tilted twice) differs 100 times more. The albedo's
    layout shows: red grows to the right, green downwards (row order of the map)."""
    from capture_pipeline.maps import read_map, write_map

    width, height = _maps(tmp_path / "maps", size=(48, 60))
    depth, _ = read_map(tmp_path / "maps", "depth")
    write_map(tmp_path / "maps", "depth", 4 * depth, units="mm")          # 2.4 mm relief
    depth_mm, _ = read_map(tmp_path / "maps", "depth")
    y, x = np.mgrid[0:60, 0:48].astype(float)
    dzdx = np.gradient(depth_mm, axis=1) / 0.5
    dzdy = -np.gradient(depth_mm, axis=0) / 0.5
    n = np.stack([-dzdx, -dzdy, np.ones_like(dzdx)], axis=2)
    write_map(tmp_path / "maps", "normal", n / np.linalg.norm(n, axis=2, keepdims=True))
    args = ["capture", "asset", "--support", "canvas", "--ior", "1.0", "--size-mm", str(width),
            str(height)]
    assert main([*args[:2], str(tmp_path / "maps"), *args[2:], "--out",
                 str(tmp_path / "relief")]) == 0
    (tmp_path / "flat_maps").mkdir()
    for name in ("albedo.png", "normal.exr", "roughness.exr"):
        (tmp_path / "flat_maps" / name).write_bytes((tmp_path / "maps" / name).read_bytes())
    assert main([*args[:2], str(tmp_path / "flat_maps"), *args[2:], "--out",
                 str(tmp_path / "flat")]) == 0
    relief = _front_render(tmp_path, tmp_path / "relief", "relief")
    flat = _front_render(tmp_path, tmp_path / "flat", "flat")
    # the old asset: the flat asset's map (the full normals) on the displaced mesh
    old = tmp_path / "old"
    old.mkdir()
    (old / "painting.usda").write_text((tmp_path / "relief" / "painting.usda").read_text())
    (old / "textures").symlink_to(tmp_path / "flat" / "textures")
    twice = _front_render(tmp_path, old, "old")
    inner = (slice(4, -4), slice(4, -4))       # away from the silhouette's edge pixels
    error = np.abs(relief - flat)[inner].mean() / flat[inner].mean()
    error_twice = np.abs(twice - flat)[inner].mean() / flat[inner].mean()
    # measured 0.34 % and 33 % (2.4 mm relief, slopes to 37 deg)
    assert error < 0.01 and error_twice > 20 * error, (error, error_twice)
    columns, rows = flat[inner].mean(axis=0), flat[inner].mean(axis=1)
    assert np.corrcoef(np.arange(len(columns)), columns)[0, 1] > 0.9   # more red to the right
    assert np.corrcoef(np.arange(len(rows)), rows)[0, 1] > 0.9         # more green lower down


def test_scene_build_fits_a_small_asset_to_its_frame_and_keeps_the_title(tmp_path, capsys):
    """A 215 x 275 mm asset hung as Alfonso (984 x 1270 mm) is scaled to fit the frame and
    centred, saying by how much it differed; with --keep-size it keeps its size, centred; the
    painting keeps its title for the render's painting probe; --out is required with --asset
    and a malformed --asset is a clear error."""
    from pxr import Usd, UsdGeom

    from lightsim.usd.translate import painting_of
    from scenes.camerino import PAINTINGS

    width, height = PAINTINGS["Alfonso"]["canvas_mm"]
    _maps(tmp_path / "maps", size=(56, 44))
    asset = tmp_path / "scene" / "assets" / "small"
    assert main(["capture", "asset", str(tmp_path / "maps"), "--support", "canvas", "--size-mm",
                 "215", str(215 * 55 / 43), "--out", str(asset)]) == 0
    capsys.readouterr()

    def canvas_box(scene):
        stage = Usd.Stage.Open(str(scene))
        canvas = stage.GetPrimAtPath("/Camerino/Paintings/Alfonso/Canvas")
        frame = stage.GetPrimAtPath("/Camerino/Paintings/Alfonso/Frame")
        cache = UsdGeom.BBoxCache(Usd.TimeCode.Default(), ["default"])
        return (stage, cache.ComputeWorldBound(canvas).ComputeAlignedRange(),
                cache.ComputeWorldBound(frame).ComputeAlignedRange())

    scene = tmp_path / "scene" / "fitted.usda"
    assert main(["scene", "build", "--out", str(scene), "--asset",
                 "Alfonso=./assets/small/painting.usda"]) == 0
    said = capsys.readouterr().out
    assert "the asset is 215 x 275 mm" in said and "(-78.2 % / -78.3 %)" in said
    assert "scaled 4.577x" in said
    stage, box, frame = canvas_box(scene)
    size = box.GetSize()
    assert size[0] == pytest.approx(width / 1000.0, rel=1e-3)      # the width limits the fit
    assert size[1] == pytest.approx(width / 1000.0 * 275 / 215, rel=1e-3)
    assert box.GetMidpoint()[0] == pytest.approx(frame.GetMidpoint()[0], abs=1e-3)
    assert box.GetMidpoint()[1] == pytest.approx(frame.GetMidpoint()[1], abs=1e-3)
    mesh = stage.GetPrimAtPath("/Camerino/Paintings/Alfonso/Canvas/Canvas")
    assert painting_of(mesh) == "/Camerino/Paintings/Alfonso"

    kept = tmp_path / "scene" / "kept.usda"
    assert main(["scene", "build", "--out", str(kept), "--keep-size", "--asset",
                 "Alfonso=./assets/small/painting.usda"]) == 0
    _, box, frame = canvas_box(kept)
    assert box.GetSize()[0] == pytest.approx(0.215, rel=1e-3)
    assert box.GetMidpoint()[1] == pytest.approx(frame.GetMidpoint()[1], abs=1e-3)

    assert main(["scene", "build", "--asset", "Alfonso=./assets/small/painting.usda"]) == 2
    assert "--out is required" in capsys.readouterr().err
    assert main(["scene", "build", "--out", str(kept), "--asset", "Alfonso"]) == 2
    assert "PAINTING=PATH" in capsys.readouterr().err
    assert main(["scene", "build", "--out", str(kept), "--asset", "Alfonso=./none.usda"]) == 2
    assert "none.usda: no such painting asset" in capsys.readouterr().err


@pytest.mark.parametrize("kind", ["painting.glb", "painting.usda"])
def test_blender_shows_the_asset_the_right_way_up(tmp_path, kind):
    """Blender (the bpy wheel in its own venv, which ``make bootstrap`` installs) imports the
    glTF and the USD asset; rendered from the front with the base colour unlit, each matches the
    albedo texture to 1/255 mean (measured 0.39 and 0.40), against 38/255 upside down."""
    import subprocess
    import sys
    from pathlib import Path

    from PIL import Image

    python = Path(sys.prefix) / "blender" / "bin" / "python"    # the venv's own Blender
    assert python.is_file(), "run `make bootstrap` (Blender's bpy wheel in .venv/blender)"
    width, height = _maps(tmp_path / "maps", size=(60, 80))
    out = tmp_path / "asset"
    assert main(["capture", "asset", str(tmp_path / "maps"), "--support", "wood", "--size-mm",
                 str(width), str(height), "--out", str(out)]) == 0
    subprocess.run([str(python), str(Path(__file__).with_name("blender_front.py")),
                    str(out / kind), str(tmp_path / "front.png"), "160"], check=True,
                   capture_output=True, timeout=300)
    albedo = np.asarray(Image.open(out / "textures" / "albedo.png").convert("RGB"), float)
    front = Image.open(tmp_path / "front.png").convert("RGB")
    assert front.size[0] / front.size[1] == pytest.approx(width / height, rel=0.03)
    front = np.asarray(front.resize(albedo.shape[1::-1], Image.BILINEAR), float)
    inner = (slice(3, -3), slice(3, -3))                 # the silhouette's edge pixels aside
    assert np.abs(front - albedo)[inner].mean() < 1.0
    assert np.abs(front[::-1] - albedo)[inner].mean() > 20.0


@pytest.mark.parametrize("extra, said", [
    (["--size-mm", "nan", "10"], "--size-mm"), (["--size-mm", "inf", "10"], "--size-mm"),
    (["--ior", "-1"], "--ior"), (["--panel-mm", "0"], "--panel-mm"),
    (["--decimate", "nan"], "--decimate")])
def test_asset_refuses_impossible_numbers(tmp_path, capsys, extra, said):
    """Refused at the door by the CLI's argument types (argparse exits 2)."""
    width, height = _maps(tmp_path / "maps")
    args = ["capture", "asset", str(tmp_path / "maps"), "--support", "canvas", "--out",
            str(tmp_path / "asset"), "--size-mm", str(width), str(height)]
    with pytest.raises(SystemExit) as stop:
        main(args + extra)
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert said in err and "finite number in" in err
    assert not (tmp_path / "asset").exists()


def test_asset_refuses_nan_albedo(tmp_path, capsys):
    from capture_pipeline.maps import write_map

    width, height = _maps(tmp_path / "maps")
    albedo = np.full((48, 60, 3), 0.5)
    albedo[3, 4] = np.nan
    (tmp_path / "maps" / "albedo.png").unlink()
    write_map(tmp_path / "maps", "albedo", albedo)
    import OpenEXR      # write_map writes NaN as 0: put the NaN in by hand, as a foreign tool

    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    OpenEXR.File(header, {c: albedo[..., k].astype(np.float32) for k, c in enumerate("RGB")}
                 ).write(str(tmp_path / "maps" / "albedo.exr"))
    assert main(["capture", "asset", str(tmp_path / "maps"), "--support", "canvas", "--out",
                 str(tmp_path / "asset"), "--size-mm", str(width), str(height)]) == 2
    assert "1 pixels of the albedo map are NaN" in capsys.readouterr().err


def test_a_varnished_capture_carries_its_coat_for_lightsim_and_its_albedo_for_the_rest(
        tmp_path, capsys):
    """An albedo measured through a varnish (its ``varnish`` metadata, from capture ps) makes a
    Material with ``lightsim:bsdf`` varnished_paint of that transmission, the maps' mean
    roughness and the albedo's index, while the UsdPreviewSurface keeps the albedo; another
    index is refused with the file named and what to do; ior 1 (a matte painting) has no coat."""
    from pxr import Usd

    from capture_pipeline.maps import write_map

    width, height = _maps(tmp_path / "maps")
    (tmp_path / "maps" / "albedo.png").unlink()
    write_map(tmp_path / "maps", "albedo", np.full((48, 60, 3), 0.3),
              varnish={"ior": 1.55, "alpha": 0.35, "transmission": 0.7})
    args = ["capture", "asset", str(tmp_path / "maps"), "--support", "canvas", "--size-mm",
            str(width), str(height), "--out"]
    assert main(args + [str(tmp_path / "asset")]) == 0
    stage = Usd.Stage.Open(str(tmp_path / "asset" / "painting.usda"))
    material = stage.GetPrimAtPath("/Painting/Looks/Paint")
    assert material.GetAttribute("lightsim:bsdf").Get() == "varnished_paint"
    assert material.GetAttribute("lightsim:coatIor").Get() == pytest.approx(1.55)
    assert material.GetAttribute("lightsim:coatTransmission").Get() == pytest.approx(0.7)
    assert material.GetAttribute("lightsim:roughness").Get() == pytest.approx(np.sqrt(0.35))
    report = json.loads((tmp_path / "asset" / "report.json").read_text())
    assert report["ior"] == 1.55 and report["varnish"]["transmission"] == 0.7
    assert main(args + [str(tmp_path / "other"), "--ior", "1.45"]) == 2
    err = capsys.readouterr().err
    assert "albedo.exr" in err and "--ior 1.55" in err
    assert not (tmp_path / "other").exists()
    assert main(args + [str(tmp_path / "matte"), "--ior", "1"]) == 0
    matte = Usd.Stage.Open(str(tmp_path / "matte" / "painting.usda"))
    assert not matte.GetPrimAtPath("/Painting/Looks/Paint").HasAttribute("lightsim:bsdf")
    write_map(tmp_path / "maps", "albedo", np.full((48, 60, 3), 0.3),
              varnish={"ior": 1.55, "alpha": 0.35, "transmission": float("nan")})
    assert main(args + [str(tmp_path / "nan")]) == 2
    err = capsys.readouterr().err
    assert "albedo.exr" in err and "coat transmission of nan" in err and "--ior 1" in err
    assert not (tmp_path / "nan").exists()
