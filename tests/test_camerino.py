"""The bundled camerino: reproducible build, USD validation, both lighting variants render."""

import json

import numpy as np
import pytest

import abacus

from lightsim.render import RenderSettings, render_xyz
from lightsim.usd.stage import open_stage
from scenes.camerino import DEFAULT_SCENE, PAINTINGS, build_camerino
from scenes.compliance import check_compliance
from scenes.textures import NORMAL_MAPS, TEXTURES


def test_rebuild_is_byte_identical(tmp_path):
    rebuilt = build_camerino(tmp_path / "camerino.usda")
    assert rebuilt.read_bytes() == DEFAULT_SCENE.read_bytes()
    committed = sorted(p.name for p in (DEFAULT_SCENE.parent / "textures").iterdir())
    assert committed == sorted(p.name for p in (tmp_path / "textures").iterdir())
    assert {*TEXTURES, *NORMAL_MAPS} < set(committed)       # and the skies' EXRs
    for name in committed:
        assert (tmp_path / "textures" / name).read_bytes() == \
            (DEFAULT_SCENE.parent / "textures" / name).read_bytes()


def test_usd_validation_reports_no_errors():
    errors, warnings = check_compliance(DEFAULT_SCENE)
    assert errors == []


def test_room_contents():
    from pxr import Usd, UsdGeom, UsdLux

    stage = Usd.Stage.Open(str(DEFAULT_SCENE))
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    root = stage.GetDefaultPrim()
    assert set(root.GetVariantSets().GetVariantSet("lighting").GetVariantNames()) == {
        "day", "day_morning", "day_noon", "day_overcast", "night_candles", "night_torches",
        "night_oil_lamps", "museum_led"}
    window = stage.GetPrimAtPath("/Camerino/Window")
    assert set(window.GetVariantSets().GetVariantSet("shutters").GetVariantNames()) == {
        "open", "closed"}
    alfonso = PAINTINGS["Alfonso"]
    assert alfonso["frame_mm"] == (1230, 1540)
    frame = UsdGeom.BBoxCache(Usd.TimeCode.Default(), ["default"]).ComputeWorldBound(
        stage.GetPrimAtPath("/Camerino/Paintings/Alfonso/Frame")).ComputeAlignedRange()
    size = frame.GetSize()
    assert (size[0], size[1]) == pytest.approx((1.230, 1.540), abs=1e-6)
    camera = UsdGeom.Camera(stage.GetPrimAtPath("/Camerino/Cameras/Visitor"))
    eye = camera.ComputeLocalToWorldTransform(Usd.TimeCode.Default()).ExtractTranslation()
    assert eye[1] == pytest.approx(1.6)
    root.GetVariantSets().SetSelection("lighting", "night_candles")
    flames = [p for p in stage.Traverse() if p.IsA(UsdLux.SphereLight)]
    assert len(flames) >= 4
    assert all(p.GetAttribute("abacus:source").Get() == "candle/beeswax" for p in flames)
    assert window.GetVariantSets().GetVariantSelection("shutters") == "closed"


@pytest.mark.parametrize("variant", ["day_morning", "day_noon", "day_overcast", "night_torches",
                                     "night_oil_lamps", "museum_led"])
def test_every_lighting_hypothesis_renders_without_warnings(variant):
    xyz, record = render_xyz(DEFAULT_SCENE, {"lighting": variant},
                             settings=RenderSettings(spp=2, resolution=(24, 16)))
    assert record["warnings"] == []
    assert xyz[..., 1].mean() > 0
    # every light the render used comes from the abacus (skies included), by name
    stage = open_stage(DEFAULT_SCENE, {"lighting": variant}).stage
    for light in record["lights"]:
        source = stage.GetPrimAtPath(light["prim"]).GetAttribute("abacus:source").Get()
        assert abacus.get(source).name == source
        assert light.get("abacus_source", source) == source


def test_night_is_darker_than_day(tmp_path):
    settings = RenderSettings(spp=8, resolution=(48, 32))
    day, day_record = render_xyz(DEFAULT_SCENE, {"lighting": "day"}, settings=settings)
    night, night_record = render_xyz(DEFAULT_SCENE, {"lighting": "night_candles"},
                                     settings=settings)
    assert day_record["warnings"] == [] and night_record["warnings"] == []
    assert night[..., 1].mean() > 0
    assert night[..., 1].mean() < day[..., 1].mean()
    # Candlelight is reddish against daylight: x chromaticity well above D65's 0.3127.
    import colour

    assert colour.XYZ_to_xy(night.reshape(-1, 3).mean(axis=0))[0] > 0.45
    sun = [light for light in day_record["lights"] if light["mitsuba"] == "sunsky"][0]
    assert 0 < sun["sun_elevation_deg"] < 90
    json.dumps(day_record)  # the record is serialisable as written to NAME.json


def _stage(**selections):
    from pxr import Usd

    stage = Usd.Stage.Open(str(DEFAULT_SCENE))
    for prim_path, (set_name, variant) in selections.items():
        stage.GetPrimAtPath(prim_path).GetVariantSets().SetSelection(set_name, variant)
    return stage


def test_every_element_has_an_evidence_level_in_every_variant():
    """Every gprim, material and light, in every lighting and walls variant, has a level of
    its own or of an ancestor; the walls' level follows the variant (the corami are
    documented, bare plaster is the hypothesis)."""
    from scenes.camerino import LIGHTING, WALLS
    from scenes.evidence import LEVELS, evidence_gaps, level_of

    for lighting in LIGHTING:
        for walls in WALLS:
            stage = _stage(**{"/Camerino": ("lighting", lighting),
                              "/Camerino/Looks/Walls": ("walls", walls)})
            assert evidence_gaps(stage) == [], (lighting, walls)
            level, source, _ = level_of(stage.GetPrimAtPath("/Camerino/Looks/Walls"))
            assert level == WALLS[walls][0] and source
            for prim in stage.Traverse():
                found = level_of(prim)
                assert found is None or found[0] in LEVELS


def test_the_paintings_of_1572_hang_at_their_documented_sizes():
    """Seven paintings, each canvas the size its entry gives (from the build's geometry, not
    the table), every size flagged documented or hypothetical with its source, and every
    canvas a placeholder that says so until an asset replaces it."""
    from pxr import Usd, UsdGeom

    stage = _stage()
    assert len(PAINTINGS) == 7
    cache = UsdGeom.BBoxCache(Usd.TimeCode.Default(), ["default"])
    for name, spec in PAINTINGS.items():
        prim = stage.GetPrimAtPath(f"/Camerino/Paintings/{name}")
        assert prim.GetAttribute("lightsim:sizeEvidence").Get() == spec["size"]
        assert spec["size"] in ("documented", "hypothetical") and spec["size_source"]
        canvas = prim.GetChild("Canvas")
        assert canvas.GetAttribute("lightsim:placeholder").Get() is True
        size = cache.ComputeWorldBound(canvas).ComputeAlignedRange().GetSize()
        width = size[0] if spec["wall"] in ("north", "south") else size[2]
        assert (1000 * width, 1000 * size[1]) == pytest.approx(spec["canvas_mm"], abs=0.01)
    raphael = PAINTINGS["HolyFamily"]
    assert raphael["canvas_mm"] == (215, 280) and "P000296" in raphael["size_source"]
    assert {PAINTINGS[n]["frame"] for n in ("Massacre", "Circumcision")} == {"mordant_gilt"}


def test_a_visitor_before_each_painting_sees_it():
    """Each ``View<name>`` camera stands at eye height 1.6 m and the viewing distance, and
    its painting fills the centre of its picture (the painting-id channel of a real render
    at its centre; no candle, torch or frame in the way)."""
    from pxr import Usd, UsdGeom

    from lightsim.paintings import painting_ids
    from lightsim.usd.translate import translate_stage
    from scenes.paintings import viewing_distance_m

    stage = _stage()
    for name in PAINTINGS:
        camera = stage.GetPrimAtPath(f"/Camerino/Cameras/View{name}")
        eye = UsdGeom.Camera(camera).ComputeLocalToWorldTransform(
            Usd.TimeCode.Default()).ExtractTranslation()
        assert eye[1] == pytest.approx(1.6)
    for lighting in ("night_candles", "night_torches"):
        info = open_stage(DEFAULT_SCENE, {"lighting": lighting})
        for name in PAINTINGS:
            translation = translate_stage(info, f"/Camerino/Cameras/View{name}")
            ids, listing = painting_ids(info, translation, 36, 24)
            seen = {entry["id"]: entry["prim"] for entry in listing}
            middle = ids[10:14, 16:20]
            assert middle.min() > 0 and {seen[int(i)] for i in np.unique(middle)} == {
                f"/Camerino/Paintings/{name}"}, (lighting, name)
    assert viewing_distance_m("Alfonso") == pytest.approx(3.0, abs=0.05)


def test_the_walls_are_silver_under_varnish_in_every_lighting():
    """The walls' material is the coated conductor in every lighting variant (silver, the
    corami's varnish), the gilt frames bare gold; with ``walls=plaster`` a diffuse plaster."""
    from lightsim.mitsuba.variant import mitsuba
    from lightsim.usd.layered import layered_bsdf
    from scenes.camerino import LIGHTING

    mi = mitsuba()[0]
    for lighting in LIGHTING:
        stage = open_stage(DEFAULT_SCENE, {"lighting": lighting}).stage
        walls = layered_bsdf(mi, stage.GetPrimAtPath("/Camerino/Looks/Walls"))
        assert walls["type"] == "lightsim_coated_conductor" and walls["coat_ior"] > 1.4
        assert "coat_transmittance" in walls
    frame = layered_bsdf(mi, stage.GetPrimAtPath("/Camerino/Looks/MordantGilt"))
    assert frame["type"] == "roughconductor"
    plaster = open_stage(DEFAULT_SCENE, {"walls": "plaster"}).stage
    assert layered_bsdf(mi, plaster.GetPrimAtPath("/Camerino/Looks/Walls")) is None


def test_the_render_json_lists_the_evidence(tmp_path):
    """A render's JSON lists every graded element of the variant rendered, most reliable
    first, with the paintings' size evidence."""
    from lightsim.render import render_scene

    result = render_scene(DEFAULT_SCENE, tmp_path, variants={"lighting": "night_torches"},
                          camera="/Camerino/Cameras/ViewHolyFamily",
                          settings=RenderSettings(spp=2, resolution=(24, 16)))
    rows = json.loads(result.json.read_text())["evidence"]
    levels = [row["level"] for row in rows]
    assert levels == sorted(levels, key=["documented", "analogous", "hypothetical"].index)
    by_prim = {row["prim"]: row for row in rows}
    assert by_prim["/Camerino/Paintings/HenryII"]["size"] == "hypothetical"
    assert by_prim["/Camerino/Lights/Torch0"]["kind"] == "light"
    assert "/Camerino/Lights/Candle0" not in by_prim


def test_the_readme_tables_are_the_builds():
    """The README's tables of the scene are what ``lightsim scene describe`` writes of the
    bundled camerino, not a copy by hand."""
    from pathlib import Path

    from lightsim.usd.evidence import describe_markdown

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    block = readme.split("<!-- scene-describe:begin -->\n")[1].split(
        "<!-- scene-describe:end -->")[0]
    assert block == describe_markdown(open_stage(DEFAULT_SCENE).stage)


def test_the_corami_embossing_is_a_unit_normal_map_of_the_stated_relief():
    """The committed normal map decodes to unit normals whose tilt (99th percentile) is the
    README's 11 degrees, and it is what the generator writes, rounded to 8 bits."""
    from PIL import Image

    from scenes.textures import CORAMI_PANEL_M, _corami_normal

    encoded = np.asarray(Image.open(DEFAULT_SCENE.parent / "textures" / "corami_normal.png"),
                         float) / 255.0
    normals = 2.0 * encoded - 1.0
    np.testing.assert_allclose(np.linalg.norm(normals, axis=2), 1.0, atol=0.01)
    tilt = np.degrees(np.arccos(np.clip(normals[..., 2], -1, 1)))
    assert np.percentile(tilt, 99) == pytest.approx(11.0, rel=0.15)
    assert encoded.shape[:2] == (512, 512) and CORAMI_PANEL_M == 0.6
    fresh = _corami_normal(np.random.default_rng(11))
    np.testing.assert_allclose(fresh, encoded, atol=1 / 255 + 1e-9)
