"""A capture session rendered with Mitsuba: a synthetic painted panel under the reference rig.

The panel is a ground with brush strokes, each stroke a pigment colour and a ridge of impasto
(heights in mm), under a varnish (Mitsuba's ``roughplastic``: GGX of roughness ``alpha``, index
``ior``, over the textured diffuse base). It is photographed as the reference workflow does:
an orthographic camera looking down at the panel and 32 LEDs at 15 and 45 degrees elevation,
300 mm from its centre, one frame per LED, with photon and read noise, written as 16-bit linear
PNGs. Everything the capture pipeline should recover is written beside the frames as maps of
the contract (:mod:`capture_pipeline.maps`): ``truth/albedo``, ``normal``, ``depth``,
``roughness``, ``mask``.

A panel larger than a frame is shot in overlapping tiles (:func:`render_tiled_session`), as a
stand moves the rig over a painting. Written into ``out``: ``frames/000.png ...``, ``rig.json``
(LED positions, the camera's pixel size, and LED intensities in the frames' units chosen so
that photometric stereo's albedo is the reflectance, as a white reference target would
calibrate them), ``session.yaml`` (for ``lightsim capture run``) and ``truth/``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

__all__ = ["CAMERA_CROSSTALK", "PIGMENTS", "chart_image", "distant_directions", "framed_painting",
           "paint_texture", "painted_panel", "render_capture_session", "render_sphere_session",
           "render_tiled_session", "rig_leds", "vignetting_field"]

PIGMENTS = {
    "lead white": (0.80, 0.78, 0.72), "vermilion": (0.55, 0.08, 0.05),
    "yellow ochre": (0.55, 0.40, 0.12), "azurite": (0.10, 0.20, 0.45),
    "green earth": (0.22, 0.30, 0.18), "bone black": (0.04, 0.04, 0.04),
}
"""Linear-RGB reflectances of the strokes' pigments (rounded, for a test panel: not measured)."""

GROUND = (0.30, 0.20, 0.12)
"""A warm brown imprimitura (linear RGB)."""


def rig_leds(distance_mm: float = 300.0) -> np.ndarray:
    """(32, 3) LED positions (mm): 16 azimuths at 15 and 16 at 45 degrees elevation."""
    return np.array([[distance_mm * math.cos(math.radians(e)) * math.cos(2 * math.pi * k / 16),
                      distance_mm * math.cos(math.radians(e)) * math.sin(2 * math.pi * k / 16),
                      distance_mm * math.sin(math.radians(e))]
                     for e in (15, 45) for k in range(16)])


def painted_panel(height: int, width: int, pitch_mm: float, strokes: int = 60, seed: int = 0):
    """((H, W, 3) linear albedo, (H, W) relief in mm) of a ground with brush strokes.

    Each stroke is an elongated Gaussian ridge (0.05 ... 0.25 mm high, 4 ... 14 mm long) that
    lays its pigment where it is thicker than a tenth of its height."""
    rng = np.random.default_rng(seed)
    y, x = (np.mgrid[0:height, 0:width] * pitch_mm).astype(float)
    albedo = np.broadcast_to(np.array(GROUND), (height, width, 3)).copy()
    relief = np.zeros((height, width))
    colours = list(PIGMENTS.values())
    for _ in range(strokes):
        cx, cy = rng.uniform(0, width * pitch_mm), rng.uniform(0, height * pitch_mm)
        angle, length = rng.uniform(0, np.pi), rng.uniform(4.0, 14.0)
        breadth, peak = rng.uniform(1.5, 3.0), rng.uniform(0.05, 0.2)
        # evaluated in a box around the centre, outside which the ridge is below exp(-16) of
        # its peak
        reach = max(length, 4.0 * breadth)
        box = (slice(max(int((cy - reach) / pitch_mm), 0), int((cy + reach) / pitch_mm) + 2),
               slice(max(int((cx - reach) / pitch_mm), 0), int((cx + reach) / pitch_mm) + 2))
        u = (x[box] - cx) * np.cos(angle) + (y[box] - cy) * np.sin(angle)
        v = -(x[box] - cx) * np.sin(angle) + (y[box] - cy) * np.cos(angle)
        ridge = peak * np.exp(-(u / (length / 2)) ** 4 - (v / breadth) ** 2)
        covered = ridge > 0.1 * peak
        albedo[box][covered] = colours[rng.integers(len(colours))]
        relief[box] += ridge
    return albedo, relief


def paint_texture(height: int, width: int, seed: int = 0, strength: float = 0.2) -> np.ndarray:
    """(H, W) multiplicative paint texture: Gaussian noise blurred at 1.5, 3 and 6 px, summed,
    ``strength`` in log (standard deviation). Flat-coloured strokes alone give SIFT too few
    keypoints to register tiles (12-23 inliers a pair, 0.9 px corner errors, measured)."""
    import cv2

    rng = np.random.default_rng(seed)
    texture = np.zeros((height, width))
    for sigma in (1.5, 3.0, 6.0):
        noise = cv2.GaussianBlur(rng.standard_normal((height, width)), (0, 0), sigma)
        texture += noise / noise.std()
    return np.exp(strength * texture / texture.std())


def framed_painting(width_mm: float = 200.0, height_mm: float = 150.0, pitch_mm: float = 0.5,
                    frame_mm: float = 40.0, lip_mm: float = 5.0, warp_mm: float = 3.0,
                    scan_pitch_mm: float = 0.7, noise_mm: float = 0.02, seed: int = 0) -> dict:
    """A painted panel and a photogrammetry scan of it in its frame, in one (truth) frame, mm.

    The panel's surface is brush-stroke relief (:func:`painted_panel`) on a warp (a random cubic
    in x and y, ``warp_mm`` peak to valley, as a panel bows across its grain and twists); the
    frame is a moulding ``frame_mm`` wide whose rebate lip hides ``lip_mm`` of the panel's edge
    and rises 10 mm above it. The scan samples the visible surface on another grid
    (``scan_pitch_mm``, bilinear between the panel's samples at half its pitch) with Gaussian
    noise of ``noise_mm`` along z.

    Returns
    -------
    dict : ``painting`` and ``scan`` (:class:`capture_pipeline.mesh.GridMesh`, x right, y up,
    z out of the panel, the panel's lower-left corner at the origin), ``depth`` (the painting's
    (H, W) surface in mm at ``pitch_mm``, image rows down: the painting mesh's heights) and
    ``visible`` (the fraction of the painting's vertices the scan sees).
    """
    from scipy.ndimage import map_coordinates

    from capture_pipeline.mesh import grid_mesh

    fine = pitch_mm / 2
    rows, cols = 2 * round(height_mm / pitch_mm) + 1, 2 * round(width_mm / pitch_mm) + 1
    height_mm, width_mm = (rows - 1) * fine, (cols - 1) * fine     # whole samples
    _, relief = painted_panel(rows, cols, fine, strokes=int(width_mm * height_mm / 25), seed=seed)
    rng = np.random.default_rng(seed + 1)
    v, u = np.mgrid[1:-1:rows * 1j, -1:1:cols * 1j]           # rows run down: v from +1 to -1
    terms = np.stack([u * u, v * v, u * v, u ** 3, v ** 3, u * u * v, u * v * v])
    warp = np.tensordot(rng.uniform(-1, 1, len(terms)), terms, axes=1)
    surface = relief + warp_mm * (warp - warp.min()) / np.ptp(warp)
    painting = grid_mesh(surface[::2, ::2], None, pitch_mm)
    x, y = np.meshgrid(np.arange(-frame_mm, width_mm + frame_mm + 1e-9, scan_pitch_mm),
                       np.arange(height_mm + frame_mm, -frame_mm - 1e-9, -scan_pitch_mm))
    on_panel = map_coordinates(surface, [(height_mm - y) / fine, x / fine], order=1,
                               mode="nearest")
    outside = np.maximum.reduce([lip_mm - x, x - (width_mm - lip_mm), lip_mm - y,
                                 y - (height_mm - lip_mm)])
    rim = np.clip(outside / 1.5, 0, 1) * 10.0 + 12.0 * np.sin(
        np.pi * np.clip(outside, 0, frame_mm + lip_mm) / (frame_mm + lip_mm))
    height = np.where(outside > 0, surface.max() + rim, on_panel)
    height += rng.normal(0.0, noise_mm, height.shape)
    scan = grid_mesh(height, None, scan_pitch_mm)
    scan.vertices[:, :2] += [x[0, 0], y[-1, 0]]
    px, py = painting.vertices[:, 0], painting.vertices[:, 1]
    visible = float(np.mean((px > lip_mm) & (px < width_mm - lip_mm) & (py > lip_mm)
                            & (py < height_mm - lip_mm)))
    return {"painting": painting, "scan": scan, "visible": visible, "depth": surface[::2, ::2]}


CAMERA_CROSSTALK = np.array([[0.80, 0.15, 0.05], [0.10, 0.78, 0.12], [0.04, 0.18, 0.78]])
"""A camera's raw RGB from linear sRGB (rows: raw R, G, B): the spectral overlap of a real
sensor's filters, to be undone by the colour stage (an assumption, not a measured camera)."""

CHART_PATCH_PX = 24


def chart_image(crosstalk: np.ndarray, exposure: float = 0.9) -> tuple[np.ndarray, list]:
    """((H, W, 3) raw linear RGB of a ColorChecker Classic under D50-balanced light, its four
    outer corners TL, TR, BR, BL in pixels): the BabelColor Average patches (the reference
    ``capture colour calibrate`` uses) in linear sRGB, seen through ``crosstalk``, white near
    ``exposure`` of full scale."""
    import colour

    from capture_pipeline.colour.simulation import reference_xyz

    srgb = colour.RGB_COLOURSPACES["sRGB"]
    patches = colour.XYZ_to_RGB(reference_xyz(), srgb, illuminant=np.array([0.3457, 0.3585]),
                                chromatic_adaptation_transform="Bradford",
                                apply_cctf_encoding=False)
    raw = np.clip(patches, 0, None) @ crosstalk.T
    raw *= exposure / raw[18].max()
    p, gap, border = CHART_PATCH_PX, CHART_PATCH_PX // 4, CHART_PATCH_PX
    width, height = 6 * p + 7 * gap, 4 * p + 5 * gap
    image = np.full((height + 2 * border, width + 2 * border, 3), 0.02)
    image[border:border + height, border:border + width] = 0.01      # the chart's black card
    for index, value in enumerate(raw):
        row, column = divmod(index, 6)
        top, left = border + gap + row * (p + gap), border + gap + column * (p + gap)
        image[top:top + p, left:left + p] = value
    corners = [[border, border], [border + width, border], [border + width, border + height],
               [border, border + height]]
    return image, corners


def _normals_of(relief: np.ndarray, pitch_mm: float) -> np.ndarray:
    """(H, W, 3) unit normals of a height field (rows run down: +y is up the panel)."""
    dzdx = np.gradient(relief, axis=1) / pitch_mm
    dzdy = -np.gradient(relief, axis=0) / pitch_mm
    normals = np.stack([-dzdx, -dzdy, np.ones_like(relief)], axis=2)
    return normals / np.linalg.norm(normals, axis=2, keepdims=True)


def _looking_down(mi, width_px: int, height_px: int, half_width: float, height: float,
                  spp: int = 16, seed: int = 0) -> dict:
    """An orthographic RGB camera at ``height`` above the origin looking down -z, its view
    ``2 half_width`` wide (Mitsuba's orthographic view is 2 wide and 2 / aspect high)."""
    return {"type": "orthographic",
            "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, height], target=[0, 0, 0],
                                                       up=[0, 1, 0])
            @ mi.ScalarTransform4f().scale([half_width, half_width, 1]),
            "film": {"type": "hdrfilm", "width": int(width_px), "height": int(height_px),
                     "pixel_format": "rgb", "rfilter": {"type": "box"}},
            "sampler": {"type": "independent", "sample_count": spp, "seed": seed}}


def _write_truth(folder: Path, albedo, relief, pitch_mm: float, alpha: float | None = None):
    """The maps a session was rendered from, through the map contract."""
    from capture_pipeline.maps import write_map

    write_map(folder, "albedo", albedo, pitch_mm=pitch_mm)
    write_map(folder, "normal", _normals_of(relief, pitch_mm), pitch_mm=pitch_mm)
    write_map(folder, "depth", relief, units="mm", pitch_mm=pitch_mm)
    write_map(folder, "mask", np.ones(relief.shape, bool), pitch_mm=pitch_mm)
    if alpha is not None:
        write_map(folder, "roughness", np.full(relief.shape, alpha), pitch_mm=pitch_mm)


def _panel_mesh(mi, relief, pitch_mm, albedo, alpha, ior):
    h, w = relief.shape
    jj, ii = np.meshgrid(np.arange(w), np.arange(h))
    x = (jj - (w - 1) / 2) * pitch_mm
    y = ((h - 1) / 2 - ii) * pitch_mm
    vertices = np.stack([x, y, relief], axis=2).reshape(-1, 3) / 1000.0
    index = np.arange(h * w).reshape(h, w)
    a, b, c, d = index[:-1, :-1], index[:-1, 1:], index[1:, :-1], index[1:, 1:]
    faces = np.concatenate([np.stack([c, d, b], 2).reshape(-1, 3),
                            np.stack([c, b, a], 2).reshape(-1, 3)])
    # each vertex at its texel's centre (Mitsuba: v down): with j / (w - 1) the texture would
    # be stretched by w / (w - 1) over the relief, half a pixel off at the borders
    uv = np.stack([(jj + 0.5) / w, (ii + 0.5) / h], axis=2).reshape(-1, 2)
    texture = {"type": "bitmap", "bitmap": mi.Bitmap(albedo.astype(np.float32)),
               "filter_type": "nearest", "wrap_mode": "clamp"}
    props = mi.Properties()
    props["bsdf"] = mi.load_dict(
        {"type": "roughplastic", "distribution": "ggx", "alpha": float(alpha),
         "int_ior": float(ior), "nonlinear": False, "diffuse_reflectance": texture}
        if alpha > 0 else {"type": "diffuse", "reflectance": texture})
    mesh = mi.Mesh("panel", len(vertices), len(faces), props=props, has_vertex_normals=True,
                   has_vertex_texcoords=True)
    params = mi.traverse(mesh)
    params["vertex_positions"] = mi.Float(vertices.astype(np.float32).ravel())
    params["faces"] = mi.UInt(faces.astype(np.uint32).ravel())
    params["vertex_normals"] = mi.Float(_normals_of(relief, pitch_mm).astype(
        np.float32).reshape(-1))
    params["vertex_texcoords"] = mi.Float(uv.astype(np.float32).ravel())
    params.update()
    return mesh


def _rig_frames(mi, albedo, relief, pitch_mm: float, alpha: float, ior: float, spp: int,
                seed: int, progress=None, view_px=None) -> np.ndarray:
    """(32, H, W, 3) the rig's frames of a surface, in Mitsuba's units (1 W/sr LEDs, metres),
    its middle (H, W) = ``view_px`` (all of it by default) in view."""
    h, w = view_px or relief.shape
    mesh = _panel_mesh(mi, relief, pitch_mm, albedo, alpha, ior)
    sensor = _looking_down(mi, w, h, w * pitch_mm / 2000.0, 1.0, spp, seed)
    frames = []
    for k, led in enumerate(rig_leds()):
        scene = mi.load_dict({"type": "scene", "integrator": {"type": "direct"}, "panel": mesh,
                              "led": {"type": "point", "position": [float(v) for v in led / 1000],
                                      "intensity": {"type": "rgb", "value": [1.0, 1.0, 1.0]}},
                              "sensor": sensor})
        frames.append(np.array(mi.render(scene, seed=k), dtype=np.float64))
        if progress is not None:
            progress(k)
    return np.array(frames)


def vignetting_field(shape, strength) -> np.ndarray:
    """(H, W, C) a lens's light falloff, ``1 - strength (r / r_corner)^2`` about the centre;
    ``strength`` a number or one per camera channel (a lens's colour shading)."""
    h, w = shape
    y, x = np.mgrid[0:h, 0:w]
    r2 = ((x - (w - 1) / 2) ** 2 + (y - (h - 1) / 2) ** 2) / (((w - 1) / 2) ** 2
                                                              + ((h - 1) / 2) ** 2)
    return 1.0 - np.atleast_1d(np.asarray(strength, float)) * r2[..., None]


def _write_frames(folder: Path, frames: np.ndarray, brightest: float, noise: float, seed: int,
                  prefix: str = "") -> list:
    """The frames over ``brightest`` with photon and read noise, as 16-bit PNGs
    ``folder/{prefix}000.png ...``; returns their names relative to ``folder``."""
    import cv2

    from lightsim.atomic import atomic_path

    rng = np.random.default_rng(seed + 1)
    electrons = 20000.0                        # full well: photon noise 0.7 % at the top
    noisy = rng.poisson(np.clip(frames / brightest, 0, None) * electrons) / electrons
    noisy = noisy + rng.normal(0.0, noise, noisy.shape)
    (folder / prefix).mkdir(parents=True, exist_ok=True)
    names = []
    for k, frame in enumerate(np.clip(noisy, 0, 1)):
        name = f"{prefix}{k:03d}.png"
        with atomic_path(folder / name, suffix=".png") as tmp:
            cv2.imwrite(str(tmp), np.round(frame[..., ::-1] * 65535).astype(np.uint16))
        names.append(name)
    return names


def _render_rig(out: Path, albedo, relief, pitch_mm: float, alpha: float, ior: float,
                noise: float, spp: int, seed: int, progress=None, crosstalk=None,
                vignetting: float = 0.0, flat: bool = False) -> list:
    """The rig's 32 frames of a panel (``frames/000.png ...``, noisy 16-bit linear) and its
    manifest ``rig.json`` (LED intensities calibrated so that the albedo is the reflectance
    at the frame's centre); with ``flat``, the same rig's frames of a flat matte target of
    reflectance 0.8 (``flat/``, with ``filenames.txt``, exposed on their own). ``vignetting``:
    both through the lens's falloff (:func:`vignetting_field`). Returns the frames' names."""
    from lightsim.atomic import write_text_atomic
    from lightsim.mitsuba.variant import mitsuba

    mi, _ = mitsuba()
    falloff = vignetting_field(relief.shape, vignetting)[None]

    def through_the_camera(frames):
        return (frames if crosstalk is None else frames @ np.asarray(crosstalk, float).T)

    frames = through_the_camera(_rig_frames(mi, albedo, relief, pitch_mm, alpha, ior, spp,
                                            seed, progress))
    brightest = float(frames.max())
    names = _write_frames(out, frames * falloff, brightest, noise, seed, "frames/")
    if flat:
        larger = (relief.shape[0] + 8, relief.shape[1] + 8)   # a target wider than the view
        target = through_the_camera(_rig_frames(mi, np.full(larger + (3,), 0.8),
                                                np.zeros(larger), pitch_mm, 0.0, ior, spp,
                                                seed + 7, view_px=relief.shape)) * falloff
        flats = _write_frames(out / "flat", target, float(target.max()), noise, seed + 7)
        write_text_atomic(out / "flat" / "filenames.txt", "\n".join(flats) + "\n")
    # Mitsuba's pixel is (rho / pi) I cos / d^2 (W/sr, m); over the brightest pixel and in mm:
    intensity = float(1e6 / (math.pi * brightest))
    manifest = {"camera": {"pixel_size_mm": pitch_mm}, "plane_z_mm": 0.0,
                "images": [{"file": name, "leds": [{"position_mm": [float(v) for v in led],
                                                    "intensity": [intensity] * 3}]}
                           for name, led in zip(names, rig_leds())]}
    write_text_atomic(out / "rig.json", json.dumps(manifest, indent=1) + "\n")
    return names


def render_capture_session(out, size_px=(96, 128), pitch_mm: float = 0.5, alpha: float = 0.25,
                           ior: float = 1.55, noise: float = 0.002, spp: int = 16,
                           seed: int = 0, support: str = "wood", progress=None,
                           crosstalk: np.ndarray | None = None, vignetting=0.0,
                           flat: bool = False, force: bool = False) -> dict:
    """Render the panel's frames, rig manifest, session file and truth maps into ``out``, as
    one output set (:class:`lightsim.output.OutputSet`; existing ones replaced with ``force``).

    Parameters
    ----------
    size_px : (H, W)
        Frame size; the panel fills it at ``pitch_mm`` per pixel.
    alpha, ior : float
        The varnish's GGX roughness and refractive index.
    noise : float
        Read noise, as a fraction of the brightest pixel (photon noise follows the signal).
    progress : callable, optional
        ``progress(frame_index)`` after each frame.
    crosstalk : (3, 3) array, optional
        A camera's raw RGB from linear sRGB (e.g. :data:`CAMERA_CROSSTALK`): the frames are
        written in it, with ``chart.png``, a ColorChecker shot by the same camera, and the
        session gets a colour stage that calibrates it.
    vignetting : float or (3,) floats
        The lens's light falloff at the frame's corners, one for all or one per camera channel
        (:func:`vignetting_field`).
    flat : bool
        Also the rig's frames of a flat matte target (``flat/``, the session's ``flat``).

    Returns
    -------
    dict : the files written and the panel's figures.
    """
    from lightsim.output import OutputSet

    output = OutputSet(out, ["session.yaml", "rig.json", "frames", "truth", "chart.png",
                             "flat"], force)
    h, w = size_px
    albedo, relief = painted_panel(h, w, pitch_mm, strokes=max(8, h * w // 200), seed=seed)
    with output as out:
        _write_session(out, albedo, relief, pitch_mm, alpha, ior, noise, spp, seed, support,
                       progress, crosstalk, vignetting, flat)
    out = output.folder
    return {"frames": len(rig_leds()), "size_px": [w, h], "size_mm": [(w - 1) * pitch_mm,
                                                                      (h - 1) * pitch_mm],
            "pitch_mm": pitch_mm, "relief_mm": float(np.ptp(relief)), "alpha": alpha,
            "ior": ior, "session": str(out / "session.yaml"), "truth": str(out / "truth")}


def _write_session(out: Path, albedo, relief, pitch_mm, alpha, ior, noise, spp, seed, support,
                   progress, crosstalk, vignetting=0.0, flat=False) -> None:
    import cv2

    from lightsim.atomic import atomic_path, write_text_atomic

    h, w = albedo.shape[:2]
    _render_rig(out, albedo, relief, pitch_mm, alpha, ior, noise, spp, seed, progress,
                crosstalk, vignetting, flat)
    size_mm = [(w - 1) * pitch_mm, (h - 1) * pitch_mm]
    colour_stage = ""
    if crosstalk is not None:
        chart, corners = chart_image(np.asarray(crosstalk, float))
        with atomic_path(out / "chart.png", suffix=".png") as tmp:
            cv2.imwrite(str(tmp), np.round(np.clip(chart, 0, 1)[..., ::-1] * 65535
                                           ).astype(np.uint16))
        colour_stage = (f"colour: {{chart: chart.png, corners: {json.dumps(corners)}, "
                        "transfer: linear}\n")
    write_text_atomic(out / "session.yaml", (
        "# A synthetic painted panel rendered by capture_pipeline.synthetic\n"
        f"painting: {{title: Synthetic panel (seed {seed}), size_mm: [{size_mm[0]:g}, "
        f"{size_mm[1]:g}], support: {support}, ior: {ior}, "
        f"varnish: {'true' if alpha > 0 else 'false'}}}\n"
        "rig: rig.json\n" + colour_stage + ("flat: flat\n" if flat else "") +
        "photometric_stereo: {method: near}\n"
        "integration: {method: lsq}\n"))
    _write_truth(out / "truth", albedo, relief, pitch_mm, alpha)


def render_tiled_session(out, grid=(1, 2), tile_px=(96, 128), overlap: float = 0.5,
                         pitch_mm: float = 0.5, alpha: float = 0.25, ior: float = 1.55,
                         noise: float = 0.002, spp: int = 16, seed: int = 0,
                         support: str = "wood", progress=None) -> dict:
    """A panel too large for one frame, shot by the rig in ``grid`` (rows, columns) tiles of
    ``tile_px`` (H, W) overlapping by ``overlap``: each tile's frames and manifest in
    ``tile_RC/``, one ``session.yaml`` listing them with the stand's offsets, ``truth/`` for the
    whole panel. The panel's albedo carries a paint texture (:func:`paint_texture`) for the
    tiles' registration. ``progress(done, total)`` after each frame."""
    from lightsim.atomic import write_text_atomic

    out = Path(out)
    rows, cols = grid
    th, tw = tile_px
    step_h, step_w = round(th * (1 - overlap)), round(tw * (1 - overlap))
    h, w = th + (rows - 1) * step_h, tw + (cols - 1) * step_w
    albedo, relief = painted_panel(h, w, pitch_mm, strokes=max(8, h * w // 200), seed=seed)
    albedo = np.clip(albedo * paint_texture(h, w, seed)[..., None], 0.0, 0.95)
    lines, total = [], rows * cols * len(rig_leds())
    for r in range(rows):
        for c in range(cols):
            window = (slice(r * step_h, r * step_h + th), slice(c * step_w, c * step_w + tw))
            done = (r * cols + c) * len(rig_leds())
            _render_rig(out / f"tile_{r}{c}", albedo[window], relief[window], pitch_mm, alpha,
                        ior, noise, spp, seed + 10 * (r * cols + c),
                        None if progress is None else (lambda k, d=done: progress(d + k + 1,
                                                                                  total)))
            lines.append(f"  - {{rig: tile_{r}{c}/rig.json, offset_px: [{c * step_w}, "
                         f"{r * step_h}]}}")
    size_mm = [(w - 1) * pitch_mm, (h - 1) * pitch_mm]
    write_text_atomic(out / "session.yaml", (
        "# A synthetic painted panel in tiles, rendered by capture_pipeline.synthetic\n"
        f"painting: {{title: Synthetic tiled panel (seed {seed}), size_mm: [{size_mm[0]:g}, "
        f"{size_mm[1]:g}], support: {support}, ior: {ior}, "
        f"varnish: {'true' if alpha > 0 else 'false'}}}\n"
        "tiles:\n" + "\n".join(lines) + "\n"
        "photometric_stereo: {method: near}\n"
        "mosaic: {model: similarity, blend: feather}\n"
        "integration: {method: lsq}\n"))
    _write_truth(out / "truth", albedo, relief, pitch_mm, alpha)
    return {"tiles": rows * cols, "size_px": [w, h], "size_mm": size_mm,
            "session": str(out / "session.yaml"), "truth": str(out / "truth")}


def distant_directions(count: int = 12) -> np.ndarray:
    """(count, 3) unit directions towards distant lights: two rings, at 35 and 60 degrees
    elevation, a dome rig's layout."""
    rings = [(35, count - count // 3), (60, count // 3)]
    return np.array([[math.cos(math.radians(e)) * math.cos(2 * math.pi * (k + 0.5 * r) / n),
                      math.cos(math.radians(e)) * math.sin(2 * math.pi * (k + 0.5 * r) / n),
                      math.sin(math.radians(e))]
                     for r, (e, n) in enumerate(rings) for k in range(n)])


def render_sphere_session(out, size_px=(72, 96), pitch_mm: float = 0.5, lights: int = 12,
                          seed: int = 0, support: str = "wood", sphere_px: int = 160) -> dict:
    """A matte panel under distant lights (a dome), with a chrome sphere photographed under each
    light instead of known directions: ``frames/`` (16-bit PNGs and ``filenames.txt``),
    ``sphere/`` (the mirror ball, orthographic, the ball spanning 2 / 2.2 of the frame),
    ``session.yaml`` (``dataset: frames``, ``lights: {chrome_sphere: ..., circle: ...}``) and
    ``truth/`` with the directions in ``truth/light_directions.txt``."""
    import cv2

    from lightsim.atomic import atomic_path, write_text_atomic
    from lightsim.mitsuba.variant import mitsuba

    mi, _ = mitsuba()
    out = Path(out)
    h, w = size_px
    albedo, relief = painted_panel(h, w, pitch_mm, strokes=max(8, h * w // 200), seed=seed)
    mesh = _panel_mesh(mi, relief, pitch_mm, albedo, 0.0, 1.5)
    directions = distant_directions(lights)
    panel_sensor = _looking_down(mi, w, h, w * pitch_mm / 2000.0, 1.0, seed=seed)
    sphere_sensor = _looking_down(mi, sphere_px, sphere_px, 1.1, 5.0)   # the ball: 2 / 2.2
    frames, spheres = [], []
    for k, direction in enumerate(directions):
        frames.append(np.array(mi.render(mi.load_dict({
            "type": "scene", "integrator": {"type": "direct"}, "panel": mesh,
            "sun": {"type": "directional", "direction": [float(-v) for v in direction],
                    "irradiance": {"type": "rgb", "value": [1.0, 1.0, 1.0]}},
            "sensor": panel_sensor}), seed=k), dtype=np.float64))
        spheres.append(np.array(mi.render(mi.load_dict({
            "type": "scene", "integrator": {"type": "path", "max_depth": 3},
            "ball": {"type": "sphere", "radius": 1.0, "bsdf": {"type": "conductor"}},
            "lamp": {"type": "sphere", "center": [float(c) for c in 60 * direction],
                     "radius": 1.5, "emitter": {"type": "area", "radiance": 1.0}},
            "sensor": sphere_sensor})), dtype=np.float64))
    brightest = float(np.max(frames))
    for folder, images, scale in (("frames", frames, brightest),
                                  ("sphere", spheres, float(np.max(spheres)))):
        (out / folder).mkdir(parents=True, exist_ok=True)
        for k, image in enumerate(images):
            with atomic_path(out / folder / f"{k:03d}.png", suffix=".png") as tmp:
                cv2.imwrite(str(tmp), np.round(np.clip(image / scale, 0, 1)[..., ::-1]
                                               * 65535).astype(np.uint16))
    write_text_atomic(out / "frames" / "filenames.txt",
                      "".join(f"{k:03d}.png\n" for k in range(len(frames))))
    (out / "truth").mkdir(parents=True, exist_ok=True)
    np.savetxt(out / "truth" / "light_directions.txt", directions)
    centre, radius = (sphere_px - 1) / 2.0, sphere_px / 2.2
    size_mm = [(w - 1) * pitch_mm, (h - 1) * pitch_mm]
    names = ", ".join(f"sphere/{k:03d}.png" for k in range(len(spheres)))
    write_text_atomic(out / "session.yaml", (
        "# A matte synthetic panel under a dome of distant lights, calibrated by a chrome sphere\n"
        f"painting: {{title: Synthetic panel (seed {seed}), size_mm: [{size_mm[0]:g}, "
        f"{size_mm[1]:g}], support: {support}, varnish: false}}\n"
        "dataset: frames\n"
        f"lights: {{chrome_sphere: [{names}], circle: [{centre:g}, {centre:g}, {radius:g}], "
        # a directional light's pixel is (rho / pi) E cos: the intensity that makes albedo rho
        f"intensity: {1.0 / (math.pi * brightest):.9g}}}\n"
        "photometric_stereo: {method: robust}\n"
        "integration: {method: lsq}\n"))
    truth = out / "truth"
    _write_truth(truth, albedo, relief, pitch_mm)
    return {"frames": len(frames), "size_mm": size_mm, "session": str(out / "session.yaml"),
            "truth": str(truth), "directions": directions}
