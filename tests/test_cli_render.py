"""``lightsim render``: outputs, EXR channels and provenance, overwrite protection, bad input."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from lightsim.cli import main
from lightsim.exr import read_render_exr
from lightsim.render import RenderSettings, render_xyz
from tests import usd_builders as ub


def _lit_plane(path):
    return ub.lit_plane(ub.new_stage(path))


@pytest.fixture
def plane_scene(tmp_path):
    path = tmp_path / "plane.usda"
    _lit_plane(path).Save()
    return path


def test_render_writes_exr_png_json_with_provenance(plane_scene, tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["render", str(plane_scene), "--out", str(out), "--spp", "8",
                 "--resolution", "12x8", "--seed", "3"])
    assert code == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == ["plane.exr", "plane.json", "plane.png"]  # no temporary files left
    channels, header = read_render_exr(out / "plane.exr")
    assert set(channels) == set("XYZRGB") | {"scotopic.Y", "cone.L", "cone.M", "cone.S",
                                             "Y.stderr", "albedo.R", "albedo.G", "albedo.B",
                                             "normal.X", "normal.Y", "normal.Z"}
    # The light is D65-white: scotopic / photopic = the S/P ratio of D65, 2.46.
    assert channels["scotopic.Y"].mean() / channels["Y"].mean() == pytest.approx(2.46, rel=0.02)
    assert min(channels[f"cone.{c}"].mean() for c in "LMS") > 0
    assert channels["Y"].shape == (8, 12) and channels["Y"].dtype == np.float32
    assert channels["Y"].mean() == pytest.approx(1.25, rel=0.05)  # absolute cd/m^2
    # RGB is the same absolute scale: Y from RGB with Rec.709 weights equals Y.
    y_from_rgb = 0.2126 * channels["R"] + 0.7152 * channels["G"] + 0.0722 * channels["B"]
    np.testing.assert_allclose(y_from_rgb, channels["Y"], rtol=2e-3)
    np.testing.assert_allclose(header["chromaticities"],
                               (0.64, 0.33, 0.30, 0.60, 0.15, 0.06, 0.3127, 0.3290), atol=1e-6)
    provenance = json.loads(header["lightsim:provenance"])
    assert provenance["spp"] == 8 and provenance["seed"] == 3
    assert provenance["camera"] == "/World/Camera"
    assert provenance["mitsuba_variant"].endswith("spectral")
    assert provenance["versions"]["mitsuba"]
    record = json.loads((out / "plane.json").read_text())
    assert record["luminance_cd_m2"]["mean"] == pytest.approx(channels["Y"].mean(), rel=1e-5)
    from PIL import Image

    with Image.open(out / "plane.png") as png:
        assert png.size == (12, 8) and png.mode == "RGB"
        assert "lightsim:tonemap" in png.text
    assert "plane.exr" in capsys.readouterr().out


def test_refuses_to_overwrite_without_force(plane_scene, tmp_path, capsys):
    out = tmp_path / "out"
    args = ["render", str(plane_scene), "--out", str(out), "--spp", "1", "--resolution", "4x4"]
    assert main(args) == 0
    before = (out / "plane.exr").read_bytes()
    assert main(args) == 2
    assert "--force" in capsys.readouterr().err
    assert (out / "plane.exr").read_bytes() == before
    assert main(args + ["--force", "--seed", "9"]) == 0


def test_variant_selection_names_the_outputs(tmp_path):
    from pxr import UsdGeom

    path = tmp_path / "variants.usda"
    stage = _lit_plane(path)
    plane = stage.GetPrimAtPath("/World/Plane")
    vset = plane.GetVariantSets().AddVariantSet("height")
    for name, y in (("low", 0.0), ("high", 0.3)):
        vset.AddVariant(name)
        vset.SetVariantSelection(name)
        with vset.GetVariantEditContext():
            UsdGeom.XformCommonAPI(plane).SetTranslate((0, y, 0))
    vset.SetVariantSelection("low")
    stage.Save()
    before = path.read_bytes()
    out = tmp_path / "out"
    assert main(["render", str(path), "--out", str(out), "--variant", "height=high",
                 "--spp", "16", "--resolution", "4x4"]) == 0
    assert path.read_bytes() == before  # the input is never modified
    record = json.loads((out / "variants__height-high.json").read_text())
    assert record["variants"] == {"height": "high"}
    # The plane is 0.7 m from the light: E = pi L (r/d)^2 grows by (1/0.7)^2.
    assert record["luminance_cd_m2"]["mean"] == pytest.approx(1.25 / 0.7**2, rel=0.05)
    assert main(["render", str(path), "--out", str(out), "--variant", "height=nope"]) == 2
    assert main(["render", str(path), "--out", str(out), "--variant", "colour=red"]) == 2


def _broken(kind, tmp_path):
    from pxr import Sdf, UsdGeom

    path = tmp_path / f"{kind}.usda"
    stage = _lit_plane(path)
    if kind == "nan":
        UsdGeom.Mesh(stage.GetPrimAtPath("/World/Plane")).GetPointsAttr().Set(
            [(0, 0, 0), (1, 0, float("nan")), (1, 0, 1), (0, 0, 1)])
    elif kind == "index":
        UsdGeom.Mesh(stage.GetPrimAtPath("/World/Plane")).GetFaceVertexIndicesAttr().Set(
            [0, 1, 2, 9])
    elif kind == "texture":
        from pxr import UsdShade

        shader = UsdShade.Shader(stage.GetPrimAtPath("/World/Looks/Matte/Surface"))
        tex = UsdShade.Shader.Define(stage, "/World/Looks/Matte/Tex")
        tex.CreateIdAttr("UsdUVTexture")
        tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(Sdf.AssetPath("./gone.png"))
        tex.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
        shader.GetInput("diffuseColor").ConnectToSource(tex.ConnectableAPI(), "rgb")
    elif kind == "reference":
        stage.DefinePrim("/World/Asset").GetReferences().AddReference("./missing_asset.usda")
    stage.Save()
    return path


@pytest.mark.parametrize("kind, names", [
    ("nan", ["/World/Plane", "non-finite"]),
    ("index", ["/World/Plane", "outside"]),
    ("texture", ["/World/Looks/Matte/Tex", "gone.png"]),
    ("reference", ["/World/Asset", "missing_asset.usda"]),
])
def test_invalid_scenes_exit_2_naming_the_prim_and_write_nothing(tmp_path, kind, names):
    path = _broken(kind, tmp_path)
    out = tmp_path / "out"
    result = subprocess.run([sys.executable, "-m", "lightsim.cli", "render", str(path), "--out",
                             str(out), "--spp", "1", "--resolution", "4x4"],
                            capture_output=True, text=True)
    assert result.returncode == 2, result.stderr
    for name in names:
        assert name in result.stderr
    assert not out.exists() or not any(out.iterdir())


def test_not_a_usd_file_and_bad_parameters(tmp_path, capsys):
    (tmp_path / "scene.txt").write_text("hello")
    assert main(["render", str(tmp_path / "scene.txt"), "--out", str(tmp_path)]) == 2
    assert main(["render", str(tmp_path / "absent.usda"), "--out", str(tmp_path)]) == 2
    assert "no such file" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["render", "x.usda", "--out", "o", "--resolution", "big"])


def test_interrupted_render_resumes_from_its_checkpoint(plane_scene, tmp_path, monkeypatch):
    """Kill the render after its first pass; the rerun continues and matches a clean run."""
    import mitsuba as mi

    settings = RenderSettings(spp=32, pass_spp=8, resolution=(8, 8), seed=5)
    checkpoint = tmp_path / "ckpt.npz"
    clean, _ = render_xyz(plane_scene, settings=settings)
    real_render = mi.render
    calls = []

    def interrupted(*args, **kwargs):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real_render(*args, **kwargs)

    monkeypatch.setattr(mi, "render", interrupted)
    with pytest.raises(KeyboardInterrupt):
        render_xyz(plane_scene, settings=settings, checkpoint=checkpoint)
    monkeypatch.setattr(mi, "render", real_render)
    with np.load(checkpoint) as saved:
        assert int(saved["spp"]) == 16
    resumed, _ = render_xyz(plane_scene, settings=settings, checkpoint=checkpoint)
    np.testing.assert_allclose(resumed, clean, rtol=1e-5)


def test_doctor_reports_variant_llvm_and_versions(capsys):
    assert main(["doctor", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["variant"] in ("llvm_ad_spectral", "scalar_spectral")
    for key in ("llvm", "mitsuba", "drjit", "usd-core", "threads"):
        assert key in report


def test_painting_mask_and_illuminance_channels(tmp_path):
    """A canvas (with lightsim:support) lit by a point: painting.id marks it, painting.E is the
    illuminance I cos(theta) / d^2 whatever the canvas albedo; its frame is not the painting."""
    from pxr import Sdf, UsdGeom, UsdLux, UsdShade

    path = tmp_path / "painting.usda"
    stage = ub.new_stage(path)
    painting = UsdGeom.Xform.Define(stage, "/World/Portrait").GetPrim()
    painting.CreateAttribute("lightsim:support", Sdf.ValueTypeNames.Token).Set("canvas")
    material, _ = ub.preview_material(stage, "/World/Looks/Dark", diffuse=(0.1, 0.1, 0.1),
                                      ior=1.0)
    for name, half, z in (("Canvas", 0.5, 0.0), ("Frame/Top", 0.7, -0.01)):
        mesh = UsdGeom.Mesh.Define(stage, f"/World/Portrait/{name}")
        mesh.CreatePointsAttr([(-half, -half, z), (half, -half, z), (half, half, z),
                               (-half, half, z)])
        mesh.CreateFaceVertexCountsAttr([4])
        mesh.CreateFaceVertexIndicesAttr([0, 1, 2, 3])
        mesh.CreateSubdivisionSchemeAttr("none")
        UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(material)
    light = UsdLux.SphereLight.Define(stage, "/World/Lamp")
    light.CreateRadiusAttr(0.01)
    light.CreateIntensityAttr(100.0 / (math.pi * 0.01**2))  # 100 cd
    light.CreateTreatAsPointAttr(True)
    UsdGeom.XformCommonAPI(light).SetTranslate((0, 0, 1.0))
    ub.camera(stage, "/World/Camera", (0, 0, 3.0), focal=35.0, aperture=(24.0, 24.0))
    stage.Save()
    out = tmp_path / "out"
    assert main(["render", str(path), "--out", str(out), "--spp", "64",
                 "--resolution", "32x32"]) == 0
    channels, _ = read_render_exr(out / "painting.exr")
    record = json.loads((out / "painting.json").read_text())
    assert record["paintings"][0]["prim"] == "/World/Portrait"
    ids, illuminance = channels["painting.id"], channels["painting.E"]
    assert ids[16, 16] == 1 and ids[0, 0] == 0  # the corner sees the frame or nothing
    assert float(illuminance[15:17, 15:17].mean()) == pytest.approx(100.0, rel=0.03)


def test_noise_target_stops_the_render_and_its_standard_error_is_honest(plane_scene, tmp_path):
    """``--noise``: the render stops once the view noise is reached, and the Y.stderr channel
    predicts the spread between two independent renders (normalised RMS difference near 1)."""
    renders = []
    for seed in (1, 2):
        out = tmp_path / f"seed{seed}"
        assert main(["render", str(plane_scene), "--out", str(out), "--noise", "3%",
                     "--resolution", "24x16", "--seed", str(seed)]) == 0
        record = json.loads((out / "plane.json").read_text())
        sampling = record["sampling"]
        assert sampling["stopped_because"] == "noise" and sampling["noise_target_met"]
        assert sampling["noise"] <= 0.03 and sampling["passes"] >= 4
        channels, _ = read_render_exr(out / "plane.exr")
        renders.append(channels)
        relative = channels["Y.stderr"] / channels["Y"]
        assert np.median(relative) == pytest.approx(sampling["noise"], rel=1e-3)
    a, b = renders
    z = (a["Y"] - b["Y"]) / np.sqrt(a["Y.stderr"] ** 2 + b["Y.stderr"] ** 2)
    assert 0.7 < float(np.sqrt(np.mean(z**2))) < 1.4


def test_noise_target_out_of_reach_says_so(plane_scene, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["render", str(plane_scene), "--out", str(out), "--noise", "0.01%",
                 "--time-budget", "2s", "--resolution", "12x8"]) == 0
    sampling = json.loads((out / "plane.json").read_text())["sampling"]
    assert sampling["noise_target_met"] is False
    assert sampling["stopped_because"] == "time budget"
    assert "not met" in capsys.readouterr().err


