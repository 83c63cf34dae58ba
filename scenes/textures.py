"""Procedural placeholder textures of the camerino (deterministic: fixed seeds, plain PNG).

They stand in for measured materials until the capture pipeline delivers painting assets, and
the paintings say so: "PLACEHOLDER" across the top. Values are sRGB-encoded 8-bit albedo; the
darkest and brightest stay within 0.03-0.85 linear albedo, the range of real paints and
building materials. ``corami_normal.png`` is not a colour: it is the tangent-space normal map
of the embossed leather (:func:`_corami_normal`), 8-bit ``(n + 1) / 2``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["TEXTURES", "NORMAL_MAPS", "CORAMI_PANEL_M", "CORAMI_RELIEF_MM", "write_textures",
           "write_sky_texture"]


def _ellipse(h, w, cy, cx, ry, rx):
    y, x = np.mgrid[0:h, 0:w]
    return ((y - cy) / ry) ** 2 + ((x - cx) / rx) ** 2 <= 1.0


def _noise(rng, h, w, scale, amplitude):
    coarse = rng.standard_normal((h // scale + 2, w // scale + 2))
    ys = np.linspace(0, coarse.shape[0] - 1.001, h)
    xs = np.linspace(0, coarse.shape[1] - 1.001, w)
    y0, x0 = ys.astype(int), xs.astype(int)
    fy, fx = (ys - y0)[:, None], (xs - x0)[None, :]
    c = coarse
    smooth = ((1 - fy) * (1 - fx) * c[y0][:, x0] + fy * (1 - fx) * c[y0 + 1][:, x0]
              + (1 - fy) * fx * c[y0][:, x0 + 1] + fy * fx * c[y0 + 1][:, x0 + 1])
    return smooth[..., None] * amplitude


_GLYPHS = {
    "P": ("11110", "10001", "10001", "11110", "10000", "10000", "10000"),
    "L": ("10000", "10000", "10000", "10000", "10000", "10000", "11111"),
    "A": ("01110", "10001", "10001", "11111", "10001", "10001", "10001"),
    "C": ("01110", "10001", "10000", "10000", "10000", "10001", "01110"),
    "E": ("11111", "10000", "10000", "11110", "10000", "10000", "11111"),
    "H": ("10001", "10001", "10001", "11111", "10001", "10001", "10001"),
    "O": ("01110", "10001", "10001", "10001", "10001", "10001", "01110"),
    "D": ("11110", "10001", "10001", "10001", "10001", "10001", "11110"),
    "R": ("11110", "10001", "10001", "11110", "10100", "10010", "10001"),
}
"""A 5 x 7 pixel font for the one word the placeholders carry (no font file: byte-stable)."""


def _label(img, word="PLACEHOLDER", scale=3, row=8):
    """Write ``word`` in light paint on a dark band across the top of ``img``, centred: a
    stand-in says what it is."""
    h, w = img.shape[:2]
    width = len(word) * 6 * scale - scale
    x0 = (w - width) // 2
    img[row - scale:row + 8 * scale] = (0.04, 0.04, 0.04)
    for k, letter in enumerate(word):
        bitmap = np.array([[c == "1" for c in line] for line in _GLYPHS[letter]])
        mask = np.kron(bitmap, np.ones((scale, scale), bool))
        x = x0 + k * 6 * scale
        img[row:row + 7 * scale, x:x + 5 * scale][mask] = (0.80, 0.78, 0.70)
    return img


def _alfonso(rng):
    """Portrait placeholder, 4:5: dark ground, armoured figure, face, a cannon's barrel."""
    h, w = 320, 256
    img = np.empty((h, w, 3))
    img[:] = (0.16, 0.15, 0.11)
    img += _noise(rng, h, w, 16, 0.02)
    img[_ellipse(h, w, 300, 128, 170, 110)] = (0.05, 0.05, 0.055)          # armour
    img[_ellipse(h, w, 200, 150, 40, 30)] = (0.20, 0.19, 0.18)             # armour highlight
    img[_ellipse(h, w, 105, 128, 38, 29)] = (0.62, 0.43, 0.33)             # face
    img[_ellipse(h, w, 128, 128, 22, 26)] = (0.10, 0.07, 0.05)             # beard
    img[_ellipse(h, w, 255, 60, 16, 20)] = (0.58, 0.40, 0.31)              # hand
    barrel = np.zeros((h, w), bool)
    barrel[262:282, 20:130] = True
    img[barrel] = (0.08, 0.09, 0.08)                                       # cannon
    return _label(img)


def _madonna(rng):
    h, w = 320, 256
    img = np.empty((h, w, 3))
    img[:] = (0.45, 0.36, 0.18)
    img += _noise(rng, h, w, 20, 0.04)
    img[_ellipse(h, w, 230, 128, 110, 80)] = (0.06, 0.12, 0.40)
    img[_ellipse(h, w, 210, 128, 70, 40)] = (0.55, 0.08, 0.07)
    img[_ellipse(h, w, 95, 128, 30, 24)] = (0.66, 0.48, 0.38)
    return _label(img)


def _half_length(ground, dress, sleeve, hair):
    """A half-length sitter on a plain ground, 4:5 (Palma's women, a court portrait)."""
    def paint(rng):
        h, w = 320, 256
        img = np.empty((h, w, 3))
        img[:] = ground
        img += _noise(rng, h, w, 18, 0.03)
        img[_ellipse(h, w, 320, 128, 150, 120)] = dress
        img[_ellipse(h, w, 250, 50, 60, 30)] = sleeve
        img[_ellipse(h, w, 90, 128, 52, 42)] = hair
        img[_ellipse(h, w, 110, 128, 38, 29)] = (0.66, 0.47, 0.37)
        img[_ellipse(h, w, 185, 128, 28, 44)] = (0.70, 0.55, 0.45)
        return _label(img)
    return paint


def _figures(ground, architecture, colours):
    """A crowd of small figures before an architecture (a history panel), 33:40."""
    def paint(rng):
        h, w = 320, 264
        img = np.empty((h, w, 3))
        img[:] = ground
        img[:140] = architecture
        img += _noise(rng, h, w, 10, 0.04)
        for k in range(18):
            cy, cx = rng.uniform(150, 300), rng.uniform(20, w - 20)
            img[_ellipse(h, w, cy, cx, 30, 10)] = colours[k % len(colours)]
            img[_ellipse(h, w, cy - 34, cx, 7, 6)] = (0.62, 0.44, 0.34)
        return _label(img)
    return paint


CORAMI_PANEL_M = 0.6
"""Side of one leather panel of the corami (the normal map's repeat), metres."""

CORAMI_RELIEF_MM = 0.8
"""Depth of the embossing (hypothetical: punched and moulded leather of the period)."""


def _corami_normal(rng, n=512):
    """Tangent-space normals of one embossed leather panel, (n, n, 3) in [0, 1]: a lozenge
    lattice of raised bands with a six-petalled rosette in each lozenge, and the sewn seam
    along the panel's edges as a groove. Heights in mm over a ``CORAMI_PANEL_M`` square."""
    pitch_mm = CORAMI_PANEL_M * 1000.0 / n
    y, x = (np.mgrid[0:n, 0:n] + 0.5) / n                       # panel coordinates in [0, 1)
    a, b = 3.0 * (x + y), 3.0 * (x - y)                          # the lozenge lattice
    distance = np.minimum(np.minimum(a % 1, 1 - a % 1), np.minimum(b % 1, 1 - b % 1))
    band = np.exp(-(distance / 0.03) ** 2)
    u, v = (a % 1) - 0.5, (b % 1) - 0.5                          # within a lozenge
    r, theta = np.hypot(u, v), np.arctan2(v, u)
    petals = np.clip(np.cos(3 * theta), 0, None) ** 0.5 + np.clip(-np.cos(3 * theta), 0, None) ** 0.5
    rosette = np.exp(-(r / (0.16 + 0.12 * petals)) ** 6) + 0.5 * np.exp(-(r / 0.05) ** 2)
    edge = np.minimum(np.minimum(x, 1 - x), np.minimum(y, 1 - y)) * n
    seam = -1.0 * np.exp(-(edge / 2.5) ** 2)
    height = CORAMI_RELIEF_MM * (0.8 * band + rosette + seam)
    height += 0.02 * _noise(rng, n, n, 8, 1.0)[..., 0]           # the leather's grain
    gy, gx = np.gradient(height, pitch_mm)
    normal = np.stack([-gx, gy, np.ones_like(gx)], -1)           # rows run down, v up
    normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
    return (normal + 1.0) / 2.0


def _terracotta(rng):
    """Four by four square tiles with grout, per-tile colour variation."""
    n, tiles = 512, 4
    size = n // tiles
    img = np.empty((n, n, 3))
    for i in range(tiles):
        for j in range(tiles):
            base = np.array([0.55, 0.27, 0.16]) * (1 + 0.12 * rng.standard_normal())
            img[i * size:(i + 1) * size, j * size:(j + 1) * size] = base
    img += _noise(rng, n, n, 24, 0.03)
    grout = np.zeros((n, n), bool)
    for k in range(tiles):
        grout[k * size:k * size + 4, :] = True
        grout[:, k * size:k * size + 4] = True
    img[grout] = (0.50, 0.46, 0.40)
    return img


def _wood(rng):
    n = 256
    y, x = np.mgrid[0:n, 0:n]
    rings = 0.5 + 0.5 * np.sin((x + 8 * np.sin(y / 23.0)) / 3.1)
    img = np.array([0.30, 0.17, 0.08]) * (0.75 + 0.35 * rings[..., None])
    img += _noise(rng, n, n, 16, 0.02)
    return img


TEXTURES = {
    "alfonso_placeholder.png": (_alfonso, 1),
    "madonna_placeholder.png": (_madonna, 3),
    "bella_placeholder.png": (_half_length((0.10, 0.09, 0.08), (0.45, 0.06, 0.05),
                                           (0.08, 0.12, 0.45), (0.55, 0.40, 0.18)), 6),
    "schiava_placeholder.png": (_half_length((0.12, 0.14, 0.10), (0.30, 0.22, 0.10),
                                             (0.70, 0.66, 0.58), (0.40, 0.28, 0.12)), 7),
    "henry_placeholder.png": (_half_length((0.10, 0.22, 0.12), (0.04, 0.04, 0.04),
                                           (0.60, 0.58, 0.55), (0.12, 0.08, 0.05)), 8),
    "history_placeholder.png": (_figures((0.35, 0.30, 0.22), (0.55, 0.50, 0.42),
                                         [(0.50, 0.08, 0.06), (0.10, 0.15, 0.45),
                                          (0.55, 0.45, 0.15), (0.20, 0.30, 0.15)]), 9),
    "temple_placeholder.png": (_figures((0.30, 0.24, 0.16), (0.40, 0.33, 0.22),
                                        [(0.10, 0.12, 0.40), (0.60, 0.50, 0.20),
                                         (0.45, 0.07, 0.06)]), 10),
    "terracotta.png": (_terracotta, 4),
    "wood.png": (_wood, 5),
}
"""File name -> (generator of linear albedo (H, W, 3), seed)."""

NORMAL_MAPS = {"corami_normal.png": (_corami_normal, 11)}
"""File name -> (generator of tangent-space normals encoded in [0, 1], (H, W, 3), seed)."""


def _encode(linear):
    linear = np.clip(linear, 0.03, 0.85)
    srgb = np.where(linear <= 0.0031308, 12.92 * linear, 1.055 * linear ** (1 / 2.4) - 0.055)
    return np.round(srgb * 255).astype(np.uint8)


def write_textures(folder: Path) -> dict[str, Path]:
    """Write every texture into ``folder`` (byte-identical on every run); returns the paths."""
    from PIL import Image

    from lightsim.atomic import atomic_path

    folder.mkdir(parents=True, exist_ok=True)
    paths = {}
    maps = {name: (generator, seed, _encode) for name, (generator, seed) in TEXTURES.items()}
    maps.update({name: (generator, seed, lambda v: np.round(v * 255).astype(np.uint8))
                 for name, (generator, seed) in NORMAL_MAPS.items()})
    for name, (generator, seed, encode) in maps.items():
        pixels = encode(generator(np.random.default_rng(seed)))
        path = folder / name
        with atomic_path(path) as tmp:
            Image.fromarray(pixels, "RGB").save(tmp, format="PNG", optimize=False)
        paths[name] = path
    return paths


def write_sky_texture(path: Path, luminance: np.ndarray) -> Path:
    """A latitude-longitude sky (:func:`abacus.clear_sky.clear_sky_map`, (H, 2H) cd/m^2) as
    a float32 RGB EXR (grey: R = G = B = luminance, so that a UsdLux intensity of 1 gives it
    in nits), written atomically."""
    import OpenEXR

    from lightsim.atomic import atomic_path
    from lightsim.exr import REC709_CHROMATICITIES, write_exr_file

    plane = np.ascontiguousarray(luminance, dtype=np.float32)
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage,
              "chromaticities": REC709_CHROMATICITIES, "envmap": OpenEXR.ENVMAP_LATLONG}
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        write_exr_file(OpenEXR.File(header, {"R": plane, "G": plane, "B": plane}), tmp)
    return path
