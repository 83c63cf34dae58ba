"""Light directions from images of a mirror (chrome) sphere.

The highlight's centroid p on a sphere of centre c and radius r (pixels) gives the surface
normal ``n = ((p_x - c_x) / r, (c_y - p_y) / r, sqrt(1 - ...))`` (image rows run down, y up);
for an orthographic view v = (0, 0, 1) the light direction is the mirror reflection
``l = 2 (n . v) n - v``.

Checked against PSBox's own calibration of its real sample probes (``tests/test_ps.py``):
0.49 and 0.66 degrees mean, 1.1 and 2.0 degrees at worst, for its two spheres; their average
0.55 degrees mean, 1.1 at worst.

References
----------
Woodham, R. J. (1980). Photometric method for determining surface orientation from multiple
images. Optical Engineering, 19(1), 139-144 (calibration with a specular sphere).
"""

from __future__ import annotations

import numpy as np

__all__ = ["HIGHLIGHT_FRACTION", "highlight_centroid", "light_from_highlight",
           "calibrate_lights", "read_psbox_circle", "read_sphere_images"]

HIGHLIGHT_FRACTION = 0.9
"""Pixels at or above this fraction of the image maximum (inside the sphere) are highlight
candidates; the highlight is the connected blob of them with the most light."""


def highlight_centroid(image: np.ndarray, centre, radius: float) -> tuple[float, float]:
    """(column, row) centroid of the brightest blob inside the sphere's disk.

    A real probe also mirrors other bright things (a second lamp, a window, a lit object): of
    the connected blobs above ``HIGHLIGHT_FRACTION`` of the peak, the one holding the most
    light is the highlight, so small reflections elsewhere on the ball do not pull it."""
    from scipy import ndimage

    grey = image.mean(axis=2) if image.ndim == 3 else image
    h, w = grey.shape
    rows, cols = np.mgrid[0:h, 0:w]
    inside = (cols - centre[0]) ** 2 + (rows - centre[1]) ** 2 < (0.98 * radius) ** 2
    values = np.where(inside, grey, -np.inf)
    peak = values.max()
    if not np.isfinite(peak) or peak <= 0:
        raise ValueError("no highlight inside the sphere")
    labels, count = ndimage.label(values >= HIGHLIGHT_FRACTION * peak)
    light = ndimage.sum(np.where(labels > 0, values, 0.0), labels, np.arange(1, count + 1))
    weights = np.where(labels == 1 + int(np.argmax(light)), values, 0.0)
    return float((cols * weights).sum() / weights.sum()), float((rows * weights).sum() /
                                                               weights.sum())


def light_from_highlight(point, centre, radius: float) -> np.ndarray:
    """Unit light direction (camera frame: x right, y up, z to the camera)."""
    x = (point[0] - centre[0]) / radius
    y = (centre[1] - point[1]) / radius
    z2 = 1.0 - x * x - y * y
    if z2 < 0:
        raise ValueError("the highlight lies outside the sphere's outline")
    normal = np.array([x, y, np.sqrt(z2)])
    view = np.array([0.0, 0.0, 1.0])
    light = 2.0 * normal.dot(view) * normal - view
    return light / np.linalg.norm(light)


def calibrate_lights(images, centre, radius: float) -> np.ndarray:
    """(k, 3) light directions from k images of one chrome sphere (centre in (col, row))."""
    return np.stack([light_from_highlight(highlight_centroid(image, centre, radius), centre,
                                          radius) for image in images])


def read_psbox_circle(path, image_height: int) -> tuple[float, float, float]:
    """(column, row, radius) in pixels, origin top-left, of a PSBox ``circle_data.txt``.

    PSBox (MATLAB) stores the centre 1-based with rows counted from the bottom (it flips
    images on reading): column ``x - 1``, row ``height - y``."""
    values = np.loadtxt(path).ravel()
    if values.size < 3:
        raise ValueError(f"{path}: expected the centre x, y and radius of the sphere")
    x, y, radius = (float(v) for v in values[:3])
    return x - 1.0, image_height - y, radius


def read_sphere_images(paths) -> list:
    """The chrome sphere's images as float arrays (RGB or grey), in the given order.

    Raises
    ------
    ValueError
        A file that is not a readable image (named).
    """
    from capture_pipeline.imageio import imread

    images = []
    for name in paths:
        image = imread(name)
        images.append(image[..., ::-1].astype(np.float64) if image.ndim == 3 else
                      image.astype(np.float64))
    return images
