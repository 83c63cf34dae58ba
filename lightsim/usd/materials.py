"""UsdPreviewSurface to Mitsuba BSDFs.

The choice of BSDF follows what each UsdPreviewSurface can mean physically:

* dielectric (metallic 0), scalar roughness: ``roughplastic`` (GGX, ``alpha = roughness^2``) or
  ``plastic`` at roughness 0, with ``int_ior = ior``: a dielectric coat over a textured diffuse
  base, energy-conserving, which is what varnished paint is (ior 1.55 oil on wood, 1.45 oil on
  canvas);
* textured roughness, metallic, clearcoat or the specular workflow: ``principled`` (``eta = ior``,
  textured ``base_color``/``roughness``/``metallic``), which Mitsuba documents as gaining a few
  per cent of energy at mid roughness;
* ``ior`` of 1 (no interface): ``diffuse``;
* a Material prim with ``lightsim:bsdf`` (a metal under a coat, a captured varnished paint):
  that BSDF (:mod:`lightsim.usd.layered`), the UsdPreviewSurface being the other clients'
  fallback.

Every surface BSDF is wrapped in ``twosided`` (USD gprims are seen from both sides by default),
``opacity < 1`` in ``mask``, and a ``normal`` input bound to a texture in ``normalmap``.

Textures are read here (Pillow), decoded to linear floats when ``sourceColorSpace`` is sRGB,
given UsdUVTexture's ``scale`` and ``bias``, and handed to Mitsuba as in-memory bitmaps.

References
----------
Pixar (2023). UsdPreviewSurface Specification, version 2.5.
Walter, B., Marschner, S., Li, H. and Torrance, K. (2007). Microfacet Models for Refraction
through Rough Surfaces. EGSR. doi:10.2312/EGWR/EGSR07/195-206
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lightsim.errors import SceneError
from lightsim.usd.layered import layered_bsdf

__all__ = ["PREVIEW_SURFACE_DEFAULTS", "MaterialTranslator", "mip_files"]


def mip_files(path) -> list[Path]:
    """``path`` and the mip levels beside it, ``NAME_mip1.png``, ``NAME_mip2.png``... (as the
    capture chain writes them, :func:`capture_pipeline.asset.pyramid.write_mip_pngs`) up to
    the first level missing."""
    path = Path(path)
    files = [path]
    while (level := path.with_name(f"{path.stem}_mip{len(files)}.png")).is_file():
        files.append(level)
    return files


PREVIEW_SURFACE_DEFAULTS = {
    "diffuseColor": (0.18, 0.18, 0.18),
    "emissiveColor": (0.0, 0.0, 0.0),
    "useSpecularWorkflow": 0,
    "specularColor": (0.0, 0.0, 0.0),
    "metallic": 0.0,
    "roughness": 0.5,
    "clearcoat": 0.0,
    "clearcoatRoughness": 0.01,
    "opacity": 1.0,
    "opacityThreshold": 0.0,
    "ior": 1.5,
    "displacement": 0.0,
}
"""Fallback values of the UsdPreviewSurface specification."""

_WRAP_MODES = {"repeat": "repeat", "mirror": "mirror", "clamp": "clamp", "black": "clamp",
               "useMetadata": "repeat"}
_CHANNELS = {"r": [0], "g": [1], "b": [2], "a": [3], "rgb": [0, 1, 2]}


def _srgb_to_linear(values: np.ndarray) -> np.ndarray:
    from lightsim.display import srgb_decode

    return srgb_decode(values)


class MaterialTranslator:
    """Translate bound materials, caching BSDFs per material and textures per file.

    Parameters
    ----------
    mi : module
        Mitsuba, with its variant set.
    info : lightsim.usd.stage.StageInfo
    warn : callable(prim, message)
        Reports what cannot be represented, once per prim.
    """

    def __init__(self, mi, info, warn):
        self.mi = mi
        self.info = info
        self.warn = warn
        self._bsdfs: dict[str, object] = {}
        self._images: dict[tuple, np.ndarray] = {}
        self.emission: dict[str, tuple] = {}
        self.uv_primvar: dict[str, str] = {}
        self._material_path: str | None = None

    # -- textures ---------------------------------------------------------------------------
    def _image(self, shader, file_attr, colorspace: str, level: Path | None = None) -> np.ndarray:
        """The texture file's pixels, linear where sRGB, RGBA; ``level``: one of its mip
        files (:func:`mip_files`) read in its place."""
        asset = file_attr.Get()
        authored = asset.path if asset is not None else ""
        resolved = asset.resolvedPath if asset is not None else ""
        if level is not None:
            authored = resolved = str(level)
        prim_path = str(shader.GetPath())
        if not resolved or not Path(resolved).is_file():
            raise SceneError(f"texture {authored!r} not found; fix inputs:file",
                             prim_path=prim_path, file=authored or None)
        key = (resolved, colorspace)
        if key not in self._images:
            from PIL import Image

            try:
                with Image.open(resolved) as image:
                    bits16 = image.mode in ("I;16", "I;16B", "I", "I;16L")
                    if image.mode not in ("RGB", "RGBA", "L", "LA") and not bits16:
                        image = image.convert("RGBA")
                    data = np.asarray(image)
            except Exception as error:  # Pillow raises many types for corrupt files
                raise SceneError(f"texture cannot be read: {error}", prim_path=prim_path,
                                 file=resolved) from None
            scale = 65535.0 if data.dtype == np.uint16 or bits16 else 255.0
            data = data.astype(np.float32) / scale
            if data.ndim == 2:
                data = data[:, :, None]
            if data.shape[2] in (1, 2):  # grey (+ alpha) -> rgb (+ alpha)
                grey = np.repeat(data[:, :, :1], 3, axis=2)
                data = np.concatenate([grey, data[:, :, 1:]], axis=2)
            if colorspace == "sRGB" or (colorspace == "auto" and scale == 255.0):
                data[:, :, :3] = _srgb_to_linear(data[:, :, :3])
            if data.shape[2] == 3:
                data = np.concatenate([data, np.ones_like(data[:, :, :1])], axis=2)
            self._images[key] = data
        return self._images[key]

    def _note_varname(self, reader) -> None:
        """Remember which primvar a UsdPrimvarReader_float2 reads for the current material."""
        varname = reader.GetInput("varname")
        name = str(varname.Get()) if varname and varname.Get() else "st"
        known = self.uv_primvar.setdefault(self._material_path, name)
        if known != name:
            self.warn(reader.GetPrim(), f"textures of one material read primvars {known!r} and "
                      f"{name!r}; only {known!r} is used")

    def _uv_transform(self, shader) -> np.ndarray | None:
        """3x3 matrix from mesh uv (v down) to texture uv, from a UsdTransform2d on st."""
        st_input = shader.GetInput("st")
        if not st_input or not st_input.HasConnectedSource():
            return None
        source = st_input.GetConnectedSource()[0]
        node = source.GetPrim()
        from pxr import UsdShade

        node_shader = UsdShade.Shader(node)
        node_id = str(node_shader.GetIdAttr().Get())
        if node_id == "UsdPrimvarReader_float2":
            self._note_varname(node_shader)
            return None
        if node_id != "UsdTransform2d":
            return None
        upstream = node_shader.GetInput("in")
        if upstream and upstream.HasConnectedSource():
            reader = UsdShade.Shader(upstream.GetConnectedSource()[0].GetPrim())
            if str(reader.GetIdAttr().Get()) == "UsdPrimvarReader_float2":
                self._note_varname(reader)

        def value(name, default):
            inp = node_shader.GetInput(name)
            return inp.Get() if inp and inp.Get() is not None else default

        scale = np.asarray(value("scale", (1.0, 1.0)), dtype=np.float64)
        angle = np.radians(float(value("rotation", 0.0)))
        translation = np.asarray(value("translation", (0.0, 0.0)), dtype=np.float64)
        c, s = np.cos(angle), np.sin(angle)
        # UsdTransform2d: st' = T * R * S * st (column vectors)
        st_matrix = np.array([[c * scale[0], -s * scale[1], translation[0]],
                              [s * scale[0], c * scale[1], translation[1]],
                              [0.0, 0.0, 1.0]])
        flip = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 1.0], [0.0, 0.0, 1.0]])
        return flip @ st_matrix @ flip

    def _texture(self, shader, output_name: str, raw: bool, channels: int,
                 level: Path | None = None):
        """A Mitsuba bitmap texture dict for a UsdUVTexture output (of its file's mip file
        ``level``)."""
        from pxr import UsdShade

        uv_shader = UsdShade.Shader(shader)
        colorspace = str(uv_shader.GetInput("sourceColorSpace").Get() or "auto") \
            if uv_shader.GetInput("sourceColorSpace") else "auto"
        image = self._image(shader, uv_shader.GetInput("file"), colorspace, level)
        data = image.copy()
        for name, default in (("scale", (1, 1, 1, 1)), ("bias", (0, 0, 0, 0))):
            inp = uv_shader.GetInput(name)
            if inp and inp.Get() is not None:
                value = np.asarray(inp.Get(), dtype=np.float32)
                data = data * value if name == "scale" else data + value
        picked = data[:, :, _CHANNELS.get(output_name, [0, 1, 2])]
        if channels == 1 and picked.shape[2] != 1:
            picked = picked[:, :, :1]
        texture = {
            "type": "bitmap",
            "bitmap": self.mi.Bitmap(np.ascontiguousarray(picked, dtype=np.float32)),
            "raw": raw,
            "filter_type": "bilinear",
        }
        wrap_s = str(uv_shader.GetInput("wrapS").Get()) if uv_shader.GetInput("wrapS") else "useMetadata"
        wrap_t = str(uv_shader.GetInput("wrapT").Get()) if uv_shader.GetInput("wrapT") else "useMetadata"
        texture["wrap_mode"] = _WRAP_MODES.get(wrap_s, "repeat")
        if wrap_s != wrap_t:
            self.warn(shader, f"wrapS={wrap_s} and wrapT={wrap_t} differ; Mitsuba uses "
                      f"{texture['wrap_mode']} for both")
        if "black" in (wrap_s, wrap_t):
            self.warn(shader, "wrap mode 'black' is rendered as 'clamp'")
        uv_matrix = self._uv_transform(uv_shader)
        if uv_matrix is not None:
            texture["to_uv"] = self.mi.ScalarTransform3f(uv_matrix)
        return texture, picked

    def texture_levels(self, surface, name: str, largest: int | None = None) -> list:
        """The arrays an input's texture gives at each mip level its file has beside it
        (:func:`mip_files`), largest first, decoded as :meth:`_input` (``diffuseColor``...)
        or :meth:`normal_texture` (``normal``) decodes the file itself; [] without mip files
        or without a texture. ``largest``: levels longer than this (pixels) are not read."""
        from PIL import Image
        from pxr import UsdShade

        inp = surface.GetInput(name)
        if not inp or not inp.HasConnectedSource():
            return []
        source, output_name, _ = inp.GetConnectedSource()
        shader = UsdShade.Shader(source.GetPrim())
        asset = shader.GetInput("file").Get() if shader.GetInput("file") else None
        if str(shader.GetIdAttr().Get()) != "UsdUVTexture" or asset is None \
                or not asset.resolvedPath:
            return []
        files = mip_files(asset.resolvedPath)
        if len(files) < 2:
            return []

        def fits(path):
            with Image.open(path) as image:         # the header only
                return largest is None or max(image.size) <= largest

        levels = [path for path in files if fits(path)]
        if name == "normal":
            return [self._encoded_normals(source.GetPrim(), self._texture(
                source.GetPrim(), "rgb", raw=True, channels=3, level=level)[1])
                for level in levels]
        kind = "color" if name == "diffuseColor" else "float"
        return [self._texture(source.GetPrim(), output_name, kind != "color",
                              3 if kind == "color" else 1, level)[1] for level in levels]

    def _input(self, surface, name, kind):
        """``(value, texture dict or None, texture array or None)`` for an input."""
        from pxr import UsdShade

        inp = surface.GetInput(name)
        default = PREVIEW_SURFACE_DEFAULTS[name]
        if not inp:
            return default, None, None
        if inp.HasConnectedSource():
            source, output_name, _ = inp.GetConnectedSource()
            node = UsdShade.Shader(source.GetPrim())
            shader_id = str(node.GetIdAttr().Get())
            if shader_id == "UsdUVTexture":
                channels = 3 if kind == "color" else 1
                raw = kind != "color"
                texture, data = self._texture(source.GetPrim(), output_name, raw, channels)
                return default, texture, data
            value = source.GetOutput(output_name).Get() if source.GetOutput(output_name) else None
            if value is None:
                self.warn(surface.GetPrim(), f"inputs:{name} is connected to {shader_id}, which "
                          "lightsim does not evaluate; its fallback is used")
                return default, None, None
            return value, None, None
        value = inp.Get()
        return (default if value is None else value), None, None

    # -- BSDFs ------------------------------------------------------------------------------
    def bsdf_for(self, gprim):
        """The Mitsuba BSDF for a gprim's bound material (display colour if none)."""
        from pxr import UsdGeom, UsdShade

        material, _ = UsdShade.MaterialBindingAPI(gprim).ComputeBoundMaterial()
        if not material:
            colour = UsdGeom.Gprim(gprim).GetDisplayColorAttr().Get()
            rgb = tuple(float(c) for c in colour[0]) if colour else (0.5, 0.5, 0.5)
            key = f"displayColor{rgb}"
            if key not in self._bsdfs:
                self._bsdfs[key] = self.mi.load_dict({"type": "twosided", "bsdf": {
                    "type": "diffuse", "reflectance": {"type": "rgb", "value": rgb}}})
            return self._bsdfs[key], None
        key = str(material.GetPath())
        self._material_path = key
        if key not in self._bsdfs:
            surface = material.ComputeSurfaceSource()[0]
            if not surface or str(surface.GetIdAttr().Get()) != "UsdPreviewSurface":
                self.warn(material.GetPrim(), "surface is not a UsdPreviewSurface; rendered as "
                          "grey diffuse (0.18)")
                self._bsdfs[key] = self.mi.load_dict({"type": "twosided", "bsdf": {
                    "type": "diffuse", "reflectance": {"type": "rgb", "value": [0.18] * 3}}})
            else:
                self._bsdfs[key] = self.mi.load_dict(self.preview_surface(
                    surface, material.GetPrim()))
        return self._bsdfs[key], self.emission.get(key)

    def uv_primvar_for(self, gprim) -> str:
        """Name of the primvar the gprim's bound textures read (``st`` by default)."""
        from pxr import UsdShade

        material, _ = UsdShade.MaterialBindingAPI(gprim).ComputeBoundMaterial()
        return self.uv_primvar.get(str(material.GetPath()), "st") if material else "st"

    def preview_surface(self, surface, material_prim=None) -> dict:
        """The Mitsuba BSDF dict of a UsdPreviewSurface shader, or of the layered material
        its Material prim describes (:mod:`lightsim.usd.layered`), which the surface's normal
        map, two-sidedness and opacity then wrap."""
        prim = surface.GetPrim()
        material_path = str(prim.GetParent().GetPath()) if prim.GetParent() else str(prim.GetPath())
        diffuse, diffuse_tex, diffuse_data = self._input(surface, "diffuseColor", "color")
        roughness, rough_tex, _ = self._input(surface, "roughness", "float")
        metallic, metal_tex, _ = self._input(surface, "metallic", "float")
        ior, ior_tex, _ = self._input(surface, "ior", "float")
        clearcoat, _, _ = self._input(surface, "clearcoat", "float")
        clearcoat_roughness, _, _ = self._input(surface, "clearcoatRoughness", "float")
        opacity, opacity_tex, _ = self._input(surface, "opacity", "float")
        specular_workflow, _, _ = self._input(surface, "useSpecularWorkflow", "float")
        specular_colour, _, _ = self._input(surface, "specularColor", "color")
        emissive, emissive_tex, _ = self._input(surface, "emissiveColor", "color")
        normal_inp = surface.GetInput("normal")
        displacement = surface.GetInput("displacement")
        if displacement and (displacement.HasConnectedSource() or (displacement.Get() or 0.0)):
            self.warn(prim, "displacement is not rendered (Mitsuba has no displacement)")
        if ior_tex is not None:
            self.warn(prim, "a textured ior is not supported; the fallback 1.5 is used")
        if emissive_tex is not None:
            self.warn(prim, "a textured emissiveColor is not supported; emission dropped")
        elif any(float(c) > 0 for c in emissive):
            # emissiveColor is read as luminance in nits per unit, like UsdLux intensity.
            self.emission[material_path] = tuple(float(c) for c in emissive)

        base = diffuse_tex if diffuse_tex is not None else {
            "type": "rgb", "value": [float(c) for c in diffuse]}
        ior = float(ior)
        if ior <= 0:
            raise SceneError(f"ior {ior} must be positive", prim_path=str(prim.GetPath()))
        use_principled = (rough_tex is not None or metal_tex is not None or float(metallic) > 0
                          or float(clearcoat) > 0 or int(specular_workflow) == 1)
        if use_principled:
            bsdf = {"type": "principled", "base_color": base,
                    "roughness": rough_tex if rough_tex is not None else float(roughness),
                    "metallic": metal_tex if metal_tex is not None else float(metallic)}
            if int(specular_workflow) == 1:
                f0 = float(np.clip(np.dot([0.2126, 0.7152, 0.0722], specular_colour), 0, 0.99))
                eta = (1 + np.sqrt(f0)) / max(1 - np.sqrt(f0), 1e-4)
                bsdf["eta"] = float(max(eta, 1.0001))
                self.warn(prim, f"specular workflow: specularColor reduced to Fresnel F0 {f0:.3f} "
                          f"(eta {bsdf['eta']:.3f}); its tint is dropped")
            else:
                bsdf["eta"] = max(ior, 1.0001)
            if float(clearcoat) > 0:
                bsdf["clearcoat"] = float(clearcoat)
                bsdf["clearcoat_gloss"] = float(np.clip(1.0 - float(clearcoat_roughness), 0, 1))
        elif abs(ior - 1.0) < 1e-3:
            bsdf = {"type": "diffuse", "reflectance": base}
        else:
            alpha = float(roughness) ** 2
            bsdf = {"type": "plastic", "int_ior": ior, "diffuse_reflectance": base} if alpha < 1e-4 \
                else {"type": "roughplastic", "distribution": "ggx", "alpha": alpha,
                      "int_ior": ior, "diffuse_reflectance": base}
        layered = layered_bsdf(self.mi, material_prim, base) if material_prim is not None \
            else None
        if layered is not None:
            bsdf = layered
        if normal_inp and normal_inp.HasConnectedSource():
            bsdf = self._normal_mapped(surface, normal_inp, bsdf)
        bsdf = {"type": "twosided", "bsdf": bsdf}
        if opacity_tex is not None or float(opacity) < 1.0:
            bsdf = {"type": "mask", "opacity": opacity_tex if opacity_tex is not None
                    else float(opacity), "bsdf": bsdf}
        return bsdf

    def normal_texture(self, surface):
        """(Mitsuba bitmap texture dict, (h, w, 3) encoded normals in [0, 1]) of a
        UsdPreviewSurface's ``normal`` input, or None when it is not a UsdUVTexture."""
        from pxr import UsdShade

        normal_inp = surface.GetInput("normal")
        if not normal_inp or not normal_inp.HasConnectedSource():
            return None
        source, _, _ = normal_inp.GetConnectedSource()
        if str(UsdShade.Shader(source.GetPrim()).GetIdAttr().Get()) != "UsdUVTexture":
            self.warn(surface.GetPrim(), "inputs:normal is not a UsdUVTexture; normal map dropped")
            return None
        texture, data = self._texture(source.GetPrim(), "rgb", raw=True, channels=3)
        encoded = self._encoded_normals(source.GetPrim(), data, surface.GetPrim())
        texture["bitmap"] = self.mi.Bitmap(np.ascontiguousarray(encoded, dtype=np.float32))
        return texture, encoded

    def _encoded_normals(self, shader, data, owner=None) -> np.ndarray:
        """(h, w, 3) tangent-space normals encoded in [0, 1] from a normal UsdUVTexture's
        (h, w, 3) ``data`` (scale and bias applied); ``owner``: the prim a missing scale and
        bias is reported on."""
        from pxr import UsdShade

        # UsdPreviewSurface asks for scale (2,2,2,1) and bias (-1,-1,-1,0) so that the texture
        # yields a tangent-space normal in [-1, 1]; Mitsuba's normalmap decodes 2 v - 1 itself.
        scale = UsdShade.Shader(shader).GetInput("scale")
        if scale and scale.Get() is not None and float(np.asarray(scale.Get())[0]) > 1.5:
            length = np.linalg.norm(data, axis=2, keepdims=True)
            return (data / np.where(length > 0, length, 1.0) + 1.0) / 2.0
        if owner is not None:
            self.warn(owner, "normal texture has no scale (2,2,2,1) / bias (-1,-1,-1,0); it is "
                      "read as normals encoded in [0, 1]")
        return data

    def _normal_mapped(self, surface, normal_inp, bsdf):
        found = self.normal_texture(surface)
        if found is None:
            return bsdf
        return {"type": "normalmap", "normalmap": found[0], "bsdf": bsdf}
