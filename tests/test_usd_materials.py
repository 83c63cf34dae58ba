"""UsdPreviewSurface to Mitsuba: BSDF choice, varnish ior, textures and their orientation."""

import numpy as np
import pytest

from lightsim.errors import SceneError
from lightsim.mitsuba.variant import mitsuba
from lightsim.render import RenderSettings, render_xyz
from lightsim.usd.materials import MaterialTranslator
from lightsim.usd.stage import open_stage
from tests import usd_builders as ub


def _texture(stage, material_path, shader, input_name, file, output="rgb", colorspace="sRGB",
             scale=None, bias=None, varname="st"):
    from pxr import Gf, Sdf, UsdShade

    reader = UsdShade.Shader.Define(stage, f"{material_path}/St")
    reader.CreateIdAttr("UsdPrimvarReader_float2")
    reader.CreateInput("varname", Sdf.ValueTypeNames.String).Set(varname)
    reader.CreateOutput("result", Sdf.ValueTypeNames.Float2)
    tex = UsdShade.Shader.Define(stage, f"{material_path}/Tex{input_name}")
    tex.CreateIdAttr("UsdUVTexture")
    tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(Sdf.AssetPath(file))
    tex.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set(colorspace)
    tex.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(reader.ConnectableAPI(),
                                                                     "result")
    if scale is not None:
        tex.CreateInput("scale", Sdf.ValueTypeNames.Float4).Set(Gf.Vec4f(*scale))
        tex.CreateInput("bias", Sdf.ValueTypeNames.Float4).Set(Gf.Vec4f(*bias))
    kind = Sdf.ValueTypeNames.Float3 if output == "rgb" else Sdf.ValueTypeNames.Float
    tex.CreateOutput(output, kind)
    target = Sdf.ValueTypeNames.Normal3f if input_name == "normal" else (
        Sdf.ValueTypeNames.Color3f if output == "rgb" else Sdf.ValueTypeNames.Float)
    shader.CreateInput(input_name, target).ConnectToSource(tex.ConnectableAPI(), output)


def _bsdf_dict(tmp_path, **material_kw):
    path = tmp_path / "m.usda"
    stage = ub.new_stage(path)
    material, shader = ub.preview_material(stage, "/World/M", **material_kw)
    stage.Save()
    return _translate(path, "/World/M/Surface")


def _translate(path, shader_path):
    from pxr import UsdShade

    mi, _ = mitsuba()
    info = open_stage(path)
    warnings = []
    translator = MaterialTranslator(mi, info, lambda p, m: warnings.append(m))
    surface = UsdShade.Shader(info.stage.GetPrimAtPath(shader_path))
    return translator.preview_surface(surface), warnings


def test_varnished_paint_is_a_dielectric_coat_with_its_ior(tmp_path):
    bsdf, _ = _bsdf_dict(tmp_path, diffuse=(0.3, 0.2, 0.1), ior=1.55, roughness=0.3)
    inner = bsdf["bsdf"]
    assert bsdf["type"] == "twosided" and inner["type"] == "roughplastic"
    assert inner["int_ior"] == pytest.approx(1.55)
    assert inner["alpha"] == pytest.approx(0.09)
    assert inner["distribution"] == "ggx"


def test_ior_one_is_lambertian_and_zero_roughness_is_smooth_plastic(tmp_path):
    assert _bsdf_dict(tmp_path, ior=1.0)[0]["bsdf"]["type"] == "diffuse"
    smooth = _bsdf_dict(tmp_path, ior=1.45, roughness=0.0)[0]["bsdf"]
    assert smooth["type"] == "plastic" and smooth["int_ior"] == pytest.approx(1.45)


def test_metal_and_clearcoat_use_principled(tmp_path):
    metal = _bsdf_dict(tmp_path, ior=1.5, metallic=1.0, clearcoat=0.5)[0]["bsdf"]
    assert metal["type"] == "principled" and metal["metallic"] == 1.0
    assert metal["eta"] == pytest.approx(1.5) and metal["clearcoat"] == 0.5


def test_opacity_wraps_in_mask(tmp_path):
    bsdf, _ = _bsdf_dict(tmp_path, opacity=0.25)
    assert bsdf["type"] == "mask" and bsdf["opacity"] == pytest.approx(0.25)


def test_textured_roughness_and_normal_map(tmp_path):
    path = tmp_path / "tex.usda"
    ub.write_png(tmp_path / "rough.png", np.full((4, 4, 3), 0.5))
    ub.write_png(tmp_path / "normal.png", np.full((4, 4, 3), (0.5, 0.5, 1.0)))
    stage = ub.new_stage(path)
    material, shader = ub.preview_material(stage, "/World/M", ior=1.55)
    _texture(stage, "/World/M", shader, "roughness", "./rough.png", output="r", colorspace="raw")
    _texture(stage, "/World/M", shader, "normal", "./normal.png", colorspace="raw",
             scale=(2, 2, 2, 1), bias=(-1, -1, -1, 0))
    stage.Save()
    bsdf, warnings = _translate(path, "/World/M/Surface")
    normalmap = bsdf["bsdf"]
    assert normalmap["type"] == "normalmap" and normalmap["normalmap"]["raw"] is True
    principled = normalmap["bsdf"]
    assert principled["type"] == "principled" and principled["roughness"]["type"] == "bitmap"
    assert principled["eta"] == pytest.approx(1.55)
    encoded = np.array(normalmap["normalmap"]["bitmap"])
    np.testing.assert_allclose(encoded[0, 0], [0.5, 0.5, 1.0], atol=0.01)
    assert warnings == []


def test_missing_texture_names_the_shader_and_file(tmp_path):
    path = tmp_path / "missing.usda"
    stage = ub.new_stage(path)
    material, shader = ub.preview_material(stage, "/World/M")
    _texture(stage, "/World/M", shader, "diffuseColor", "./nowhere.png")
    stage.Save()
    with pytest.raises(SceneError, match="nowhere.png") as caught:
        _translate(path, "/World/M/Surface")
    assert caught.value.prim_path == "/World/M/TexdiffuseColor"


@pytest.mark.parametrize("varname", ["st", "uvMap"])
def test_texture_orientation_and_srgb_decoding_in_a_render(tmp_path, varname):
    """Top half of the image file red, bottom blue: seen from above, the plane's -Z half (image
    top under the look-down camera) is red, and the sRGB value 188 decodes to albedo 0.5."""
    from pxr import UsdLux

    image = np.zeros((8, 8, 3))
    image[:4, :, 0] = 188 / 255  # sRGB 188 = linear 0.503
    image[4:, :, 2] = 188 / 255
    ub.write_png(tmp_path / "halves.png", image)
    path = tmp_path / "textured.usda"
    stage = ub.new_stage(path)
    material, shader = ub.preview_material(stage, "/World/M", ior=1.0)
    _texture(stage, "/World/M", shader, "diffuseColor", "./halves.png", varname=varname)
    ub.plane(stage, "/World/Plane", 1.0, material=material, st=True, st_name=varname)
    UsdLux.DomeLight.Define(stage, "/World/Sky").CreateIntensityAttr(1.0)
    ub.look_down_camera(stage, 1.0, aperture_units=20.0)
    stage.Save()
    xyz, _ = render_xyz(path, settings=RenderSettings(spp=64, resolution=(16, 16),
                                                      max_depth=2, rfilter="box"))
    from lightsim.exr import xyz_to_rec709

    rgb = xyz_to_rec709(xyz)
    top, bottom = rgb[2:6, 4:12].mean(axis=(0, 1)), rgb[10:14, 4:12].mean(axis=(0, 1))
    assert top[0] > 5 * top[2] and bottom[2] > 5 * bottom[0]
    # A uniform sky of 1 cd/m^2 over albedo a gives luminance a * Y(colour).
    assert top[0] == pytest.approx(0.503, rel=0.05)


def _varnished_paint(stage, path, albedo, roughness, ior, transmission):
    from pxr import Sdf

    material, shader = ub.preview_material(stage, path, diffuse=albedo, ior=ior,
                                           roughness=roughness)
    prim = material.GetPrim()
    prim.CreateAttribute("lightsim:bsdf", Sdf.ValueTypeNames.Token).Set("varnished_paint")
    for name, value in (("roughness", roughness), ("coatIor", ior),
                        ("coatTransmission", transmission)):
        prim.CreateAttribute(f"lightsim:{name}", Sdf.ValueTypeNames.Float).Set(value)
    return material


def test_a_captured_varnished_paint_gives_back_its_albedo_where_it_was_measured(tmp_path):
    """A ``varnished_paint`` of measured albedo 0.4 whose coat lets through T of its base under
    a light 60 deg from the normal, seen along the normal (T from the coat's factors,
    capture_pipeline.ps.varnish): rendered there, it is the Lambertian surface of albedo 0.4
    within 0.5 % (measured 0.01 %; a glossy coat, GGX 0.01, keeps the highlight away from the
    camera); with T
    left out it is T (0.93) times darker."""
    from pxr import UsdGeom, UsdLux

    from capture_pipeline.ps.varnish import coat_factor

    alpha, ior = 0.01, 1.55
    transmission = float(coat_factor(0.5, alpha, ior) * coat_factor(1.0, alpha, ior))
    means = {}
    for name, kind in (("lambert", None), ("paint", transmission), ("uncorrected", 1.0)):
        path = tmp_path / f"{name}.usda"
        stage = ub.new_stage(path)
        material = ub.preview_material(stage, "/World/M", diffuse=(0.4,) * 3)[0] if kind is None \
            else _varnished_paint(stage, "/World/M", (0.4,) * 3, np.sqrt(alpha), ior, kind)
        ub.plane(stage, "/World/Plane", 1.0, material=material)
        sun = UsdLux.DistantLight.Define(stage, "/World/Sun")
        sun.CreateIntensityAttr(1000.0)
        UsdGeom.Xformable(sun).AddRotateXOp().Set(-30.0)   # 60 deg from the plane's normal
        ub.look_down_camera(stage, 1.0, aperture_units=20.0)
        stage.Save()
        xyz, _ = render_xyz(path, settings=RenderSettings(spp=64, resolution=(16, 16),
                                                          max_depth=2, rfilter="box"))
        means[name] = float(xyz[4:12, 4:12, 1].mean())
    assert 0.9 < transmission < 0.95
    assert means["paint"] / means["lambert"] == pytest.approx(1.0, abs=0.005)
    assert means["uncorrected"] / means["lambert"] == pytest.approx(transmission, abs=0.015)


def test_the_viewer_puts_a_coat_where_the_renderer_does(tmp_path):
    """The viewer's material (lightsim.view.export) follows the BSDF lightsim renders: a
    varnished_paint is its albedo over the coat's transmission under the coat term; a
    dielectric of textured roughness, rendered ``principled`` (a Lambertian diffuse), has no
    coat term; one of scalar roughness (``roughplastic``) has it."""
    from lightsim.view.export import _material

    path = tmp_path / "coats.usda"
    stage = ub.new_stage(path)
    paint = _varnished_paint(stage, "/World/Paint", (0.35,) * 3, 0.5, 1.55, 0.7)
    ub.plane(stage, "/World/Painted", 1.0, material=paint)
    textured, shader = ub.preview_material(stage, "/World/Textured", ior=1.55)
    ub.write_png(tmp_path / "rough.png", np.full((4, 4, 3), 0.5))
    _texture(stage, "/World/Textured", shader, "roughness", "./rough.png", output="r",
             colorspace="raw")
    ub.plane(stage, "/World/Principled", 1.0, height=1.0, material=textured, st=True)
    scalar = ub.preview_material(stage, "/World/Scalar", ior=1.55, roughness=0.3)[0]
    ub.plane(stage, "/World/Plastic", 1.0, height=2.0, material=scalar)
    stage.Save()
    mi, _ = mitsuba()
    info = open_stage(path)
    translator = MaterialTranslator(mi, info, lambda p, m: None)
    entries = {name: _material(translator, info.stage, f"/World/{name}", {})
               for name in ("Painted", "Principled", "Plastic")}
    assert entries["Painted"]["coat"] and entries["Painted"]["roughness"] == pytest.approx(0.5)
    assert entries["Painted"]["albedo"] == pytest.approx([0.5] * 3)
    assert "coat" not in entries["Principled"]
    assert entries["Plastic"]["coat"]
