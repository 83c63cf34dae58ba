"""Materials of the camerino: UsdPreviewSurface for every client, and lightsim's layered metals.

Every material is a UsdPreviewSurface, so any USD client shows it. The metals (the corami's
silver leaf under a yellow varnish, the frames' gold leaf) are also described physically on the
Material prim, for lightsim's path tracer (:mod:`lightsim.usd.layered`):

* ``lightsim:bsdf`` = ``"coated_conductor"``: a metal under an absorbing coat;
* ``lightsim:conductor``: the metal, a name of Mitsuba's complex-index tables (``Ag``, ``Au``);
* ``lightsim:roughness``: the metal's GGX roughness (``alpha = roughness^2``);
* ``lightsim:coatIor`` and ``lightsim:coatTransmittance``: the coat's index (1 for none) and its
  single-pass, normal-incidence transmittance as a linear Rec.709 colour;
* ``lightsim:coatRoughness``: the GGX roughness of the coat's surface (0: a mirror).

The UsdPreviewSurface fallback of such a material is ``metallic`` 1 with the model's
normal-incidence reflectance as its colour (``fallback``, computed by
:func:`lightsim.mitsuba.coated_conductor.normal_incidence_reflectance` under D65; a test checks
the constants) and a clear coat where there is one.
"""

from __future__ import annotations

__all__ = ["preview_material", "layered_metal", "METALS"]

METALS = {
    # Silver leaf under a yellow varnish: the coat's colour is chosen so that the coated
    # silver has gold's chromaticity at normal incidence, which is what the technique
    # imitated (hypothetical: no measurement of the camerino's varnish survives).
    # The varnish is not a mirror (hand-laid over embossed leather; roughness assumed): its
    # reflection of a flame is then a glint that light sampling finds, where a mirror's
    # was light only BSDF sampling finds, fireflies on everything the walls face.
    "corami": {"conductor": "Ag", "roughness": 0.25, "coat_ior": 1.52, "coat_roughness": 0.15,
               "coat_transmittance": (1.0, 0.88, 0.57), "fallback": (0.92, 0.71, 0.30)},
    # Gold leaf on an oil mordant: no burnishing, so rougher than water gilding.
    "mordant_gilt": {"conductor": "Au", "roughness": 0.45, "coat_ior": 1.0, "coat_roughness": 0.0,
                     "coat_transmittance": (1.0, 1.0, 1.0), "fallback": (1.0, 0.78, 0.34)},
    # Water gilding, burnished: the frames no source describes (hypothetical).
    "gilt": {"conductor": "Au", "roughness": 0.3, "coat_ior": 1.0, "coat_roughness": 0.0,
             "coat_transmittance": (1.0, 1.0, 1.0), "fallback": (1.0, 0.78, 0.34)},
}
"""Layered metals: conductor, GGX roughness, coat index, coat roughness (GGX, 0 a mirror) and
transmittance (linear Rec.709), and the UsdPreviewSurface colour other clients get."""


def preview_material(stage, path, diffuse=(0.5, 0.5, 0.5), texture=None, roughness=0.5,
                     ior=1.5, metallic=0.0, st_scale=None, normal_texture=None,
                     clearcoat=0.0, clearcoat_roughness=0.0):
    """A UsdPreviewSurface material, optionally with an sRGB diffuse texture and a raw
    tangent-space normal map (both read through one ``st`` reader and transform)."""
    from pxr import Sdf, UsdShade

    material = UsdShade.Material.Define(stage, path)
    surface = UsdShade.Shader.Define(stage, f"{path}/PreviewSurface")
    surface.CreateIdAttr("UsdPreviewSurface")
    surface.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(float(roughness))
    surface.CreateInput("ior", Sdf.ValueTypeNames.Float).Set(float(ior))
    surface.CreateInput("metallic", Sdf.ValueTypeNames.Float).Set(float(metallic))
    if clearcoat:
        surface.CreateInput("clearcoat", Sdf.ValueTypeNames.Float).Set(float(clearcoat))
        surface.CreateInput("clearcoatRoughness", Sdf.ValueTypeNames.Float).Set(
            float(clearcoat_roughness))
    material.CreateSurfaceOutput().ConnectToSource(surface.ConnectableAPI(), "surface")
    if texture is None:
        surface.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(tuple(diffuse))
    if texture is None and normal_texture is None:
        return material
    reader = UsdShade.Shader.Define(stage, f"{path}/StReader")
    reader.CreateIdAttr("UsdPrimvarReader_float2")
    reader.CreateInput("varname", Sdf.ValueTypeNames.String).Set("st")
    st_source = reader.ConnectableAPI()
    reader.CreateOutput("result", Sdf.ValueTypeNames.Float2)
    if st_scale is not None:
        transform = UsdShade.Shader.Define(stage, f"{path}/StTransform")
        transform.CreateIdAttr("UsdTransform2d")
        transform.CreateInput("in", Sdf.ValueTypeNames.Float2).ConnectToSource(st_source, "result")
        transform.CreateInput("scale", Sdf.ValueTypeNames.Float2).Set(tuple(st_scale))
        transform.CreateOutput("result", Sdf.ValueTypeNames.Float2)
        st_source = transform.ConnectableAPI()

    def image(name, file, colour_space):
        node = UsdShade.Shader.Define(stage, f"{path}/{name}")
        node.CreateIdAttr("UsdUVTexture")
        node.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(Sdf.AssetPath(f"./textures/{file}"))
        node.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set(colour_space)
        node.CreateInput("wrapS", Sdf.ValueTypeNames.Token).Set("repeat")
        node.CreateInput("wrapT", Sdf.ValueTypeNames.Token).Set("repeat")
        node.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(st_source, "result")
        return node

    if texture is not None:
        albedo = image("Albedo", texture, "sRGB")
        albedo.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
        surface.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(
            albedo.ConnectableAPI(), "rgb")
    if normal_texture is not None:
        normals = image("Normal", normal_texture, "raw")
        normals.CreateInput("scale", Sdf.ValueTypeNames.Float4).Set((2.0, 2.0, 2.0, 1.0))
        normals.CreateInput("bias", Sdf.ValueTypeNames.Float4).Set((-1.0, -1.0, -1.0, 0.0))
        normals.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
        surface.CreateInput("normal", Sdf.ValueTypeNames.Normal3f).ConnectToSource(
            normals.ConnectableAPI(), "rgb")
    return material


def layered_metal(stage, path, name, normal_texture=None, st_scale=None):
    """A material of :data:`METALS` ``name``: its UsdPreviewSurface fallback and, on the
    Material prim, the ``lightsim:*`` description of the layers."""
    from pxr import Sdf

    spec = METALS[name]
    coated = spec["coat_ior"] > 1.0
    material = preview_material(stage, path, diffuse=spec["fallback"], metallic=1.0,
                                roughness=spec["roughness"], ior=spec["coat_ior"] if coated
                                else 1.5, clearcoat=1.0 if coated else 0.0,
                                clearcoat_roughness=spec["coat_roughness"],
                                normal_texture=normal_texture, st_scale=st_scale)
    prim = material.GetPrim()
    prim.CreateAttribute("lightsim:bsdf", Sdf.ValueTypeNames.Token).Set("coated_conductor")
    prim.CreateAttribute("lightsim:conductor", Sdf.ValueTypeNames.Token).Set(spec["conductor"])
    prim.CreateAttribute("lightsim:roughness", Sdf.ValueTypeNames.Float).Set(spec["roughness"])
    prim.CreateAttribute("lightsim:coatIor", Sdf.ValueTypeNames.Float).Set(spec["coat_ior"])
    prim.CreateAttribute("lightsim:coatRoughness", Sdf.ValueTypeNames.Float).Set(
        spec["coat_roughness"])
    prim.CreateAttribute("lightsim:coatTransmittance", Sdf.ValueTypeNames.Color3f).Set(
        spec["coat_transmittance"])
    return material
