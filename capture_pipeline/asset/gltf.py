"""A glTF 2.0 binary (GLB) writer for painting assets, with nothing left to the exporter.

The painted surface is one primitive with ``POSITION`` (metres), ``NORMAL`` (the vertex normals
the normal map was baked against), ``TANGENT`` (+x orthogonalised, w = +1: see
:mod:`.tangent_space`) and ``TEXCOORD_0`` (``u = s``, ``v = 1 - t``: glTF's origin is the
image's top-left, USD's its bottom-left), and a metallic-roughness material with base colour,
normal and roughness textures and ``KHR_materials_ior``. A panel (back and sides) is a second
primitive with flat normals and an untextured wood material. The scene is +Y up, +Z towards
the viewer of the painting, as glTF and the maps' camera frame both have it.

References
----------
Khronos Group (2021). glTF 2.0 Specification; KHR_materials_ior extension.
"""

from __future__ import annotations

import json
import struct

import numpy as np

__all__ = ["glb_bytes"]

_ARRAY_BUFFER, _ELEMENT_ARRAY_BUFFER = 34962, 34963
_FLOAT, _UNSIGNED_INT = 5126, 5125
_LINEAR, _LINEAR_MIPMAP_LINEAR, _CLAMP = 9729, 9987, 33071


class _Buffer:
    """The GLB's binary chunk and its bufferViews and accessors."""

    def __init__(self):
        self.data, self.views, self.accessors = bytearray(), [], []

    def view(self, payload: bytes, target: int | None = None) -> int:
        self.data += b"\0" * (-len(self.data) % 4)
        entry = {"buffer": 0, "byteOffset": len(self.data), "byteLength": len(payload)}
        if target is not None:
            entry["target"] = target
        self.data += payload
        self.views.append(entry)
        return len(self.views) - 1

    def accessor(self, values: np.ndarray, kind: str, indices: bool = False,
                 bounds: bool = False) -> int:
        array = np.ascontiguousarray(values, np.uint32 if indices else np.float32)
        entry = {"bufferView": self.view(array.tobytes(),
                                         _ELEMENT_ARRAY_BUFFER if indices else _ARRAY_BUFFER),
                 "componentType": _UNSIGNED_INT if indices else _FLOAT,
                 "count": int(len(array) if array.ndim > 1 else array.size), "type": kind}
        if bounds:
            entry["min"] = array.min(axis=0).tolist()
            entry["max"] = array.max(axis=0).tolist()
        self.accessors.append(entry)
        return len(self.accessors) - 1


def _png(pixels: np.ndarray) -> bytes:
    import cv2

    image = pixels[..., ::-1] if pixels.ndim == 3 else pixels
    ok, encoded = cv2.imencode(".png", np.ascontiguousarray(image))
    if not ok:
        raise OSError("cannot encode a texture as PNG")
    return encoded.tobytes()


def glb_bytes(vertices_mm, faces, st, normals, tangents, textures: dict, ior: float,
              panel=None, panel_colour=(0.5, 0.5, 0.5), panel_roughness: float = 0.7) -> bytes:
    """The GLB file of a painting.

    Parameters
    ----------
    vertices_mm : (n, 3) float, mm
    faces : (m, 3) int
    st : (n, 2) float, USD texture coordinates (t up)
    normals : (n, 3) float, unit vertex normals
    tangents : (n, 4) float, unit tangents and handedness
    textures : dict
        ``albedo`` (H, W, 3) uint8 sRGB, ``normal`` (H, W, 3) uint8 tangent-space
        ``(n + 1) / 2 * 255``, ``metal_rough`` (H, W, 3) uint8 (G: perceptual roughness).
    ior : float
        The varnish's refractive index (``KHR_materials_ior``).
    panel : (vertices_mm, faces), optional
        Back and sides, shaded flat with the wood material.
    """
    buffer = _Buffer()
    uv = np.column_stack([st[:, 0], 1.0 - st[:, 1]])
    canvas = {"attributes": {
        "POSITION": buffer.accessor(np.asarray(vertices_mm) / 1000.0, "VEC3", bounds=True),
        "NORMAL": buffer.accessor(normals, "VEC3"),
        "TANGENT": buffer.accessor(tangents, "VEC4"),
        "TEXCOORD_0": buffer.accessor(uv, "VEC2")},
        "indices": buffer.accessor(np.asarray(faces).ravel(), "SCALAR", indices=True),
        "material": 0}
    images = [{"bufferView": buffer.view(_png(textures[name])), "mimeType": "image/png",
               "name": name} for name in ("albedo", "normal", "metal_rough")]
    materials = [{"name": "paint", "pbrMetallicRoughness": {
        "baseColorTexture": {"index": 0}, "metallicFactor": 0.0, "roughnessFactor": 1.0,
        "metallicRoughnessTexture": {"index": 2}},
        "normalTexture": {"index": 1},
        "extensions": {"KHR_materials_ior": {"ior": float(ior)}}}]
    meshes = [{"name": "Canvas", "primitives": [canvas]}]
    nodes = [{"name": "Canvas", "mesh": 0}]
    if panel is not None:
        corners = np.asarray(panel[0], np.float64)[np.asarray(panel[1])]      # (m, 3, 3)
        face_normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
        face_normals /= np.linalg.norm(face_normals, axis=1, keepdims=True)
        meshes.append({"name": "Panel", "primitives": [{"attributes": {
            "POSITION": buffer.accessor(corners.reshape(-1, 3) / 1000.0, "VEC3", bounds=True),
            "NORMAL": buffer.accessor(np.repeat(face_normals, 3, axis=0), "VEC3")},
            "indices": buffer.accessor(np.arange(corners.shape[0] * 3), "SCALAR",
                                       indices=True),
            "material": 1}]})
        materials.append({"name": "wood", "pbrMetallicRoughness": {
            "baseColorFactor": [*(float(c) for c in panel_colour), 1.0],
            "metallicFactor": 0.0, "roughnessFactor": float(panel_roughness)}})
        nodes.append({"name": "Panel", "mesh": 1})
    document = {
        "asset": {"version": "2.0", "generator": "lightsim capture asset"},
        "extensionsUsed": ["KHR_materials_ior"],
        "scene": 0, "scenes": [{"name": "Painting", "nodes": [len(nodes)]}],
        "nodes": nodes + [{"name": "Painting", "children": list(range(len(nodes)))}],
        "meshes": meshes, "materials": materials, "images": images,
        "samplers": [{"magFilter": _LINEAR, "minFilter": _LINEAR_MIPMAP_LINEAR,
                      "wrapS": _CLAMP, "wrapT": _CLAMP}],
        "textures": [{"sampler": 0, "source": k} for k in range(len(images))],
        "accessors": buffer.accessors, "bufferViews": buffer.views,
        "buffers": [{"byteLength": len(buffer.data)}],
    }
    encoded = json.dumps(document, separators=(",", ":")).encode()
    encoded += b" " * (-len(encoded) % 4)
    binary = bytes(buffer.data) + b"\0" * (-len(buffer.data) % 4)
    total = 12 + 8 + len(encoded) + 8 + len(binary)
    return (struct.pack("<4sII", b"glTF", 2, total)
            + struct.pack("<I4s", len(encoded), b"JSON") + encoded
            + struct.pack("<I4s", len(binary), b"BIN\0") + binary)
