"""Finding a ColorChecker Classic in a capture: OpenCV's Macbeth Chart Checker detector.

The detector (``cv2.mcc``, contour and colour-cluster based) runs on a display-encoded 8-bit
preview of the linear image (exposure set on the 99th percentile, sRGB curve), since its
thresholds are tuned for ordinary photographs; the corners it returns are then used to sample
the *linear* data. Corners come in chart order (the dark-skin patch's corner first, clockwise),
whatever the chart's rotation in the frame. When detection fails (a chart too small in a large
frame, or next to a textured painting), ``--chart-corners`` remains the way in.

References
----------
OpenCV (2025). The ``mcc`` module (Macbeth Chart Checker detection), OpenCV 5.
"""

from __future__ import annotations

import numpy as np

from lightsim.display import srgb_encode

__all__ = ["ChartNotFound", "detect_chart", "preview"]


class ChartNotFound(ValueError):
    """No ColorChecker Classic was found (the message says what to do)."""


def preview(linear: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 BGR sRGB preview of a linear RGB image, white at its 99th percentile."""
    scale = float(np.percentile(linear, 99)) or 1.0
    v = np.clip(linear / scale, 0.0, 1.0)
    encoded = srgb_encode(v)
    return np.ascontiguousarray((encoded[..., ::-1] * 255 + 0.5).astype(np.uint8))


def detect_chart(linear: np.ndarray, name: str = "image") -> np.ndarray:
    """(4, 2) outer corners (TL, TR, BR, BL in chart order, pixels of ``linear``).

    Raises
    ------
    ChartNotFound
        The detector found no 24-patch chart.
    """
    import cv2

    detector = cv2.mcc.CCheckerDetector.create()
    if not detector.process(preview(linear), 1):
        raise ChartNotFound(f"{name}: no ColorChecker Classic found; give its corners with "
                            "--chart-corners x1,y1,...,x4,y4 (TL, TR, BR, BL, dark skin first)")
    return np.asarray(detector.getBestColorChecker().getBox(), dtype=np.float64).reshape(4, 2)
