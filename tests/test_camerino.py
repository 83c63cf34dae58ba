"""The bundled camerino: reproducible build, USD validation, both lighting variants render."""

import json

import pytest

import abacus

from lightsim.render import RenderSettings, render_xyz
from lightsim.usd.stage import open_stage
from scenes.camerino import DEFAULT_SCENE, PAINTINGS, build_camerino
from scenes.compliance import check_compliance
from scenes.textures import TEXTURES


def test_rebuild_is_byte_identical(tmp_path):
    rebuilt = build_camerino(tmp_path / "camerino.usda")
    assert rebuilt.read_bytes() == DEFAULT_SCENE.read_bytes()
    for name in TEXTURES:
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
