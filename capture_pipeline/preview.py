"""The preview sheet of a capture session: what a conservator looks at before hanging it.

Four panels (matplotlib), five with pyvista installed (``pip install lightsim[preview]``): the
albedo (sRGB; divided by its 99th percentile when that is above 1,
i.e. when the rig's intensities were not calibrated to reflectance), the normals (encoded (n + 1) / 2 as RGB), the relief shaded by a
light from the upper left (``matplotlib.colors.LightSource``, heights in mm at the maps' pitch,
with the relief range in the title), the asset's thumbnail as the renderer will texture it, and
a 3-D view of the relief (the depth map as a surface, heights exaggerated so the relief spans a
twentieth of the width, the albedo on it, lit from the upper left; VTK off-screen through EGL).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

__all__ = ["preview_sheet", "relief_view"]


def relief_view(albedo, depth_mm, pitch_mm: float, size=(480, 360)):
    """((H, W, 3) uint8 off-screen render, exaggeration) of the relief with pyvista, or
    (None, why) when pyvista is not installed."""
    import os

    os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")   # no X server
    try:
        import pyvista
    except ImportError:
        return None, "pyvista not installed (pip install lightsim[preview])"
    from lightsim.display import srgb_encode

    h, w = depth_mm.shape
    heights = np.nan_to_num(depth_mm - np.nanmedian(depth_mm))
    span = float(np.ptp(heights)) or 1.0
    exaggeration = 0.05 * w * pitch_mm / span
    x, y = np.meshgrid(np.arange(w) * pitch_mm, (h - 1 - np.arange(h)) * pitch_mm)
    grid = pyvista.StructuredGrid(x, y, heights * exaggeration)
    colours = np.round(srgb_encode(np.clip(albedo / max(float(np.percentile(albedo, 99)), 1.0),
                                           0, 1)) * 255).astype(np.uint8)
    grid["albedo"] = colours.reshape(-1, 3, order="F")
    plotter = pyvista.Plotter(off_screen=True, window_size=list(size))
    plotter.add_mesh(grid, scalars="albedo", rgb=True, smooth_shading=True)
    plotter.remove_all_lights()
    plotter.add_light(pyvista.Light(position=(-1.0, 1.0, 0.6), light_type="camera light"))
    plotter.camera_position = [(w * pitch_mm * 0.5, -h * pitch_mm * 0.9, w * pitch_mm * 0.9),
                               (w * pitch_mm * 0.5, h * pitch_mm * 0.5, 0.0), (0, 0, 1)]
    image = plotter.screenshot(return_img=True)
    plotter.close()
    return image, exaggeration


def preview_sheet(ps_dir, integration_dir, asset_dir, out_png, title: str) -> dict:
    """Write the sheet (and ``report.json`` beside it); returns the report."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LightSource
    from PIL import Image

    from capture_pipeline.maps import read_map
    from lightsim.atomic import atomic_path, write_text_atomic
    from lightsim.display import srgb_encode

    albedo, _ = read_map(ps_dir, "albedo")
    normals, _ = read_map(ps_dir, "normal")
    mask, _ = read_map(ps_dir, "mask")
    depth, meta = read_map(integration_dir, "depth")
    pitch = meta.get("pixel_pitch_mm") or 1.0
    # a reflectance, unless the rig's intensities were not calibrated (albedo above 1)
    white = max(float(np.percentile(albedo[mask], 99)), 1.0)
    relief = np.where(mask, depth - np.nanmedian(depth[mask]), np.nan)
    low, high = np.nanpercentile(relief, [0.1, 99.9])
    shaded = LightSource(azdeg=315, altdeg=35).hillshade(
        np.nan_to_num(relief, nan=float(np.nanmedian(relief))), dx=pitch, dy=pitch,
        vert_exag=1.0)
    panels = [("albedo (sRGB)" if white == 1.0 else
               f"albedo / {white:.3g} (sRGB; above 1: uncalibrated)", srgb_encode(albedo / white)),
              ("normals ((n + 1) / 2)", np.clip((np.nan_to_num(normals) + 1) / 2, 0, 1)),
              (f"relief, shaded: {high - low:.3g} {meta['units']} (0.1-99.9 %)",
               np.where(mask, shaded, 1.0)),
              ("asset thumbnail", np.asarray(Image.open(Path(asset_dir) / "thumbnail.png")))]
    view, exaggeration = relief_view(albedo, np.where(mask, depth, np.nan), pitch)
    if view is not None:
        panels.append((f"relief in 3-D, heights x {exaggeration:.3g}", view))
    figure, axes = plt.subplots(1, len(panels), figsize=(4 * len(panels), 4.6),
                                constrained_layout=True)
    for axis, (label, image) in zip(axes, panels):
        axis.imshow(image, cmap="gray" if image.ndim == 2 else None, vmin=0, vmax=1
                    if image.dtype != np.uint8 else None, interpolation="antialiased")
        axis.set_title(label, fontsize=10)
        axis.set_axis_off()
    h, w = mask.shape
    figure.suptitle(f"{title}: {w} x {h} px at {pitch:.4g} mm per pixel", fontsize=12)
    out_png = Path(out_png)
    with atomic_path(out_png, suffix=".png") as tmp:
        figure.savefig(tmp, dpi=80)
    plt.close(figure)
    report = {"sheet": str(out_png), "panels": [label for label, _ in panels],
              "relief_3d": "pyvista" if view is not None else exaggeration,
              "relief_range": [float(low), float(high)], "depth_units": meta["units"]}
    write_text_atomic(out_png.parent / "report.json", json.dumps(report, indent=2) + "\n")
    return report
