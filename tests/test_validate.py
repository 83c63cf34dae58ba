"""The reference real-time shader and the validation tool."""

import json
import shutil
import subprocess

import numpy as np
import pytest

from lightsim.cli import main
from lightsim.validate.shader import (fresnel_dielectric, ggx_distribution,
                                      internal_diffuse_reflectance, rough_reflectance)
from tests import usd_builders as ub


def test_fresnel_normal_incidence_and_total_internal_reflection():
    assert fresnel_dielectric(np.array(1.0), 1.55) == pytest.approx(((1.55 - 1) / 2.55) ** 2)
    assert fresnel_dielectric(np.array(0.3), 1 / 1.5) == 1.0  # beyond the critical angle
    assert fresnel_dielectric(np.array(1e-6), 1.45) == pytest.approx(1.0, abs=1e-4)


@pytest.mark.parametrize("alpha", [0.05, 0.3, 0.8])
def test_ggx_is_normalised(alpha):
    """The projected microfacet area integrates to one: integral D(h) cos(h) dw = 1."""
    mu = (np.arange(20000) + 0.5) / 20000
    assert 2 * np.pi * np.sum(ggx_distribution(mu, alpha) * mu) / mu.size == pytest.approx(
        1.0, rel=1e-3)


def test_smooth_limit_of_the_rough_interface_tables():
    """At alpha -> 0 the single-scattering reflectance is Fresnel's, and the internal diffuse
    reflectance approaches the closed form 1 - (1 - F_dr,ext) / eta^2."""
    eta = 1.5
    mu = np.array([0.2, 0.6, 1.0])
    np.testing.assert_allclose(rough_reflectance(mu, 1e-3, eta), fresnel_dielectric(mu, eta),
                               atol=2e-3)
    external = 2 * np.trapezoid(fresnel_dielectric(np.linspace(1e-4, 1, 400), eta)
                                * np.linspace(1e-4, 1, 400), np.linspace(1e-4, 1, 400))
    assert internal_diffuse_reflectance(1e-3, eta) == pytest.approx(
        1 - (1 - external) / eta**2, abs=0.01)


def _painting_scene(path, roughness=0.3, ior=1.55):
    """A flat varnished painting lit by a white sphere light, seen by a camera in front."""
    from pxr import UsdGeom, UsdLux, UsdShade

    stage = ub.new_stage(path)
    material, _ = ub.preview_material(stage, "/World/Paint", diffuse=(0.45, 0.30, 0.20),
                                      ior=ior, roughness=roughness)
    mesh = UsdGeom.Mesh.Define(stage, "/World/Painting")
    w, h = 0.6, 0.75
    mesh.CreatePointsAttr([(-w, -h, 0), (w, -h, 0), (w, h, 0), (-w, h, 0)])
    mesh.CreateFaceVertexCountsAttr([4])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2, 3])
    mesh.CreateSubdivisionSchemeAttr("none")
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(material)
    lamp = UsdLux.SphereLight.Define(stage, "/World/Lamp")
    lamp.CreateRadiusAttr(0.05)
    lamp.CreateIntensityAttr(20000.0)
    UsdGeom.XformCommonAPI(lamp).SetTranslate((0.8, 0.9, 1.2))
    ub.camera(stage, "/World/Camera", (0, 0, 2.2), focal=35.0)
    stage.Save()


@pytest.fixture(scope="module")
def painting(tmp_path_factory):
    path = tmp_path_factory.mktemp("painting") / "painting.usda"
    _painting_scene(path)
    return path


def _mean_de(painting, tmp_path, *extra):
    out = tmp_path / "out"
    args = ["validate", str(painting), "--candidate", "builtin", "--out", str(out),
            "--resolution", "48x32", "--spp", "1024", "--force", *extra]
    assert main(args) == 0
    report = json.loads((out / "report.json").read_text())
    return report, report["ground_truths"]["direct"]["delta_e2000"]["mean"]


def test_numpy_shader_matches_mitsuba_direct_light(painting, tmp_path):
    """With the varnish crossed twice (Mitsuba roughplastic's diffuse term) the numpy shader and
    Mitsuba agree to mean CIEDE2000 <= 1; equation (1) as published (plain Lambert under the
    varnish) is the documented disagreement: about 10% too bright at roughness 0.3."""
    report, coat = _mean_de(painting, tmp_path, "--diffuse-model", "coat")
    assert coat <= 0.70, coat  # the README's 0.61, within 15 %
    reference_report, reference = _mean_de(painting, tmp_path, "--diffuse-model", "reference")
    assert 1.53 <= reference <= 2.07, reference  # the README's 1.80, within 15 %
    ratio = reference_report["ground_truths"]["direct"]["luminance_ratio"]["median"]
    assert 1.10 < ratio < 1.13, ratio  # 11.5 % too bright
    for name in ("direct_de2000", "direct_flip", "direct_luminance_ratio", "full_de2000"):
        assert (tmp_path / "out" / f"{name}.exr").is_file()
        assert (tmp_path / "out" / f"{name}.png").is_file()
    assert report["ground_truths"]["direct"]["hdr_flip_mean"] < 0.2


def test_a_shader_without_fresnel_is_flagged(painting, tmp_path):
    from lightsim.exr import XYZ_TO_REC709, write_render_exr
    from lightsim.usd.stage import open_stage
    from lightsim.usd.translate import translate_stage
    from lightsim.validate.tool import builtin_candidate

    info = open_stage(painting)
    wrong = builtin_candidate(info, translate_stage(info), 48, 32, "coat", fresnel=False)
    candidate = tmp_path / "no_fresnel.exr"
    write_render_exr(candidate, wrong @ np.linalg.inv(XYZ_TO_REC709).T, {"shader": "no F"})
    assert main(["validate", str(painting), "--candidate", str(candidate), "--out",
                 str(tmp_path / "wrong"), "--resolution", "48x32", "--spp", "1024"]) == 0
    wrong_de = json.loads((tmp_path / "wrong" / "report.json").read_text())[
        "ground_truths"]["direct"]["delta_e2000"]["mean"]
    _, right_de = _mean_de(painting, tmp_path, "--diffuse-model", "coat")
    assert wrong_de > 5 * right_de


def test_candidate_of_another_size_or_empty_is_a_clear_error(painting, tmp_path, capsys):
    ub.write_png(tmp_path / "small.png", np.full((10, 10, 3), 0.5))
    args = ["validate", str(painting), "--out", str(tmp_path / "o"), "--resolution", "48x32",
            "--spp", "16", "--candidate-space", "srgb"]
    assert main(args + ["--candidate", str(tmp_path / "small.png")]) == 2
    assert "10x10" in capsys.readouterr().err
    ub.write_png(tmp_path / "black.png", np.zeros((32, 48, 3)))
    assert main(args + ["--candidate", str(tmp_path / "black.png")]) == 2
    assert "share no lit pixel" in capsys.readouterr().err
    assert main(args + ["--candidate", str(tmp_path / "missing.png")]) == 2


def test_an_srgb_candidate_with_exposure_match(painting, tmp_path):
    """A display-referred PNG of the right picture, exposure-matched, is close to the truth."""
    from lightsim.display import srgb_encode
    from lightsim.usd.stage import open_stage
    from lightsim.usd.translate import translate_stage
    from lightsim.validate.tool import builtin_candidate
    from PIL import Image

    info = open_stage(painting)
    image = builtin_candidate(info, translate_stage(info), 48, 32, "coat")
    rgb = tmp_path / "display_rgb.png"
    Image.fromarray(np.round(srgb_encode(image / image.max()) * 255).astype(np.uint8)).save(rgb)
    assert main(["validate", str(painting), "--candidate", str(rgb), "--candidate-space", "srgb",
                 "--exposure-match", "--out", str(tmp_path / "srgb"), "--resolution", "48x32",
                 "--spp", "1024"]) == 0
    report = json.loads((tmp_path / "srgb" / "report.json").read_text())["ground_truths"]
    assert report["direct"]["delta_e2000"]["mean"] < 2.0
    assert report["direct"]["exposure_scale"] == pytest.approx(image.max(), rel=0.1)


@pytest.mark.parametrize("lang, args", [("glsl", ["-S", "frag"]),
                                        ("hlsl", ["-D", "-V", "-e", "main", "-S", "frag", "-o"])])
def test_exported_shaders_compile(tmp_path, lang, args):
    validator = shutil.which("glslangValidator")
    if validator is None:
        pytest.fail("glslangValidator is missing: the Makefile bootstrap installs glslang-tools")
    source = tmp_path / f"lightsim.{'frag' if lang == 'glsl' else 'hlsl'}"
    assert main(["validate", "export-shader", "--lang", lang, "--out", str(source)]) == 0
    text = source.read_text()
    assert "fresnelDielectric" in text and "smithLambda" in text
    output = [str(tmp_path / "out.spv")] if args[-1] == "-o" else []
    result = subprocess.run([validator, *args, *output, str(source)] if output else
                            [validator, *args, str(source)], capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def test_the_unity_include_compiles_as_a_custom_function_node(tmp_path):
    """The include's ``LightsimShade_float`` and ``_half`` (Shader Graph's Custom Function
    signature: inputs, then ``out`` Radiance) called from a pixel shader, compiled as HLSL."""
    validator = shutil.which("glslangValidator")
    if validator is None:
        pytest.fail("glslangValidator is missing: the Makefile bootstrap installs glslang-tools")
    include = tmp_path / "lightsim_unity.hlsl"
    assert main(["validate", "export-shader", "--lang", "unity", "--out", str(include)]) == 0
    stub = tmp_path / "stub.hlsl"
    stub.write_text(
        '#include "lightsim_unity.hlsl"\n'
        "float4 main(float4 position : SV_Position, float3 world : TEXCOORD0,\n"
        "            float3 normal : TEXCOORD1) : SV_Target {\n"
        "    float3 r; half3 h;\n"
        "    LightsimShade_float(world, normal, float3(0, 0, 2), float3(0.5, 0.4, 0.3), 0.3,\n"
        "                        1.55, 1.0, 0.6, float3(0.4, 0.3, 0.8), float3(5, 4, 3), r);\n"
        "    LightsimShade_half((half3)world, (half3)normal, half3(0, 0, 2),\n"
        "                       half3(0.5, 0.4, 0.3), 0.3, 1.55, 1.0, 0.6,\n"
        "                       half3(0.4, 0.3, 0.8), half3(5, 4, 3), h);\n"
        "    return float4(r + (float3)h, 1.0);\n}\n")
    result = subprocess.run([validator, "-D", "-V", "-e", "main", "-S", "frag", "-o",
                             str(tmp_path / "out.spv"), str(stub)], capture_output=True,
                            text=True, cwd=tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr


def _normal_mapped_painting(path):
    """The painting with a normal map of vertical ridges (normals tilted +-25 deg about Y)."""
    from pxr import Gf, Sdf, UsdGeom, UsdShade

    _painting_scene(path)
    stage = __import__("pxr").Usd.Stage.Open(str(path))
    tilt = np.radians(25.0)
    stripes = np.zeros((64, 64, 3))
    sign = np.where((np.arange(64) // 8) % 2 == 0, 1.0, -1.0)[None, :]
    stripes[..., 0] = np.sin(tilt) * sign
    stripes[..., 2] = np.cos(tilt)
    ub.write_png(path.parent / "ridges.png", (stripes + 1) / 2)
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/World/Painting"))
    UsdGeom.PrimvarsAPI(mesh).CreatePrimvar(
        "st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.vertex
    ).Set([(0, 0), (1, 0), (1, 1), (0, 1)])
    surface = UsdShade.Shader(stage.GetPrimAtPath("/World/Paint/Surface"))
    reader = UsdShade.Shader.Define(stage, "/World/Paint/St")
    reader.CreateIdAttr("UsdPrimvarReader_float2")
    reader.CreateInput("varname", Sdf.ValueTypeNames.String).Set("st")
    reader.CreateOutput("result", Sdf.ValueTypeNames.Float2)
    tex = UsdShade.Shader.Define(stage, "/World/Paint/Normal")
    tex.CreateIdAttr("UsdUVTexture")
    tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(Sdf.AssetPath("./ridges.png"))
    tex.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set("raw")
    tex.CreateInput("scale", Sdf.ValueTypeNames.Float4).Set(Gf.Vec4f(2, 2, 2, 1))
    tex.CreateInput("bias", Sdf.ValueTypeNames.Float4).Set(Gf.Vec4f(-1, -1, -1, 0))
    tex.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(reader.ConnectableAPI(),
                                                                     "result")
    tex.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
    surface.CreateInput("normal", Sdf.ValueTypeNames.Normal3f).ConnectToSource(
        tex.ConnectableAPI(), "rgb")
    stage.Save()


def test_normal_mapping_agrees_and_ignoring_it_is_flagged(tmp_path):
    from lightsim.exr import XYZ_TO_REC709, write_render_exr
    from lightsim.usd.stage import open_stage
    from lightsim.usd.translate import translate_stage
    from lightsim.validate import gbuffer as gb
    from lightsim.validate.tool import builtin_candidate

    path = tmp_path / "ridged.usda"
    _normal_mapped_painting(path)
    _, mapped = _mean_de(path, tmp_path, "--diffuse-model", "coat")
    info = open_stage(path)
    original = gb._surface

    def without_normal_map(*args):
        albedo, roughness, ior, _, metal, coat = original(*args)
        return albedo, roughness, ior, None, metal, coat

    gb._surface = without_normal_map
    try:
        flat = builtin_candidate(info, translate_stage(info), 48, 32, "coat")
    finally:
        gb._surface = original
    candidate = tmp_path / "flat.exr"
    write_render_exr(candidate, flat @ np.linalg.inv(XYZ_TO_REC709).T, {"shader": "no normals"})
    assert main(["validate", str(path), "--candidate", str(candidate), "--out",
                 str(tmp_path / "flat"), "--resolution", "48x32", "--spp", "1024"]) == 0
    ignored = json.loads((tmp_path / "flat" / "report.json").read_text())[
        "ground_truths"]["direct"]["delta_e2000"]["mean"]
    assert mapped <= 1.5
    assert ignored > 3 * mapped


def test_an_earlier_validations_truths_are_reused_only_if_rendered_alike(painting, tmp_path):
    """``--truths-from``: a ground truth rendered with the same inputs and settings is read, not
    rendered (a truth doubled in place, its record kept, doubles the report's white); with
    other samples per pixel it is rendered again."""
    from lightsim.exr import provenance_of, read_render_exr, write_render_exr

    def white(out, *extra):
        args = ["validate", str(painting), "--candidate", "builtin", "--out", str(out),
                "--resolution", "24x16", "--spp", "16", "--force", *extra]
        assert main(args) == 0
        return json.loads((out / "report.json").read_text())["ground_truths"]["direct"][
            "white_luminance_cd_m2"]

    first = white(tmp_path / "first")
    channels, header = read_render_exr(tmp_path / "first" / "truth_direct.exr")
    xyz = np.stack([channels[c] for c in "XYZ"], axis=-1)
    write_render_exr(tmp_path / "first" / "truth_direct.exr", 2 * xyz, provenance_of(header))
    reused = white(tmp_path / "second", "--truths-from", str(tmp_path / "first"))
    assert reused == pytest.approx(2 * first, rel=1e-6)
    again = white(tmp_path / "third", "--truths-from", str(tmp_path / "first"), "--spp", "17")
    assert again == pytest.approx(first, rel=0.2) and again != pytest.approx(2 * first, rel=0.2)
