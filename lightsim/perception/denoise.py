"""Display denoising with Intel Open Image Denoise, guided by the render's albedo and normal.

Only what is *shown* is denoised: the visitor PNGs and the comparison page. The EXR stays the
unbiased Monte Carlo estimate, and every figure lightsim reports (luminance, lux, CIEDE2000)
is computed from it, not from a denoised image.

The denoiser (OIDN's ``RT`` filter, HDR mode, CPU) is given the luminous image in linear
ACES2065-1 primaries (AP0, whose gamut holds the spectrum locus, so every colour a spectrum can
have is non-negative there, as OIDN's HDR input must be) and, separately, the scotopic channel
as a grey image; both are guided by the ``albedo.*`` and ``normal.*`` channels
(:mod:`lightsim.mitsuba.guides`, taken to AP0 too). A render without those channels is
denoised without guides. (Rec.709 does not hold candlelight: at CIE x 0.55, y 0.41 its blue
primary is negative, and cutting it had tinted a candle-lit room mauve.)

References
----------
Áfra, A. T. Intel Open Image Denoise, a library of denoising filters for ray-traced
images (Intel Corporation, 2019-2025; the ``pyoidn`` binding).
"""

from __future__ import annotations

import numpy as np

__all__ = ["DENOISER", "CHROMA_SIGMA_PX", "guides_of", "denoise_view"]

DENOISER = "Intel Open Image Denoise (RT filter, HDR, CPU)"
"""What the display images are denoised with (written into their parameters)."""


def guides_of(channels: dict) -> tuple[np.ndarray | None, np.ndarray | None]:
    """((H, W, 3) albedo, (H, W, 3) normal) of a render's channels; None where absent."""
    albedo = normal = None
    if all(f"albedo.{c}" in channels for c in "RGB"):
        albedo = np.stack([channels[f"albedo.{c}"] for c in "RGB"], axis=2)
    if all(f"normal.{c}" in channels for c in "XYZ"):
        normal = np.stack([channels[f"normal.{c}"] for c in "XYZ"], axis=2)
    return albedo, normal


def _xyz_to_ap0() -> np.ndarray:
    import colour

    return np.asarray(colour.RGB_COLOURSPACES["ACES2065-1"].matrix_XYZ_to_RGB)


def _oidn(image: np.ndarray, albedo, normal) -> np.ndarray:
    import pyoidn

    def prepared(a):
        return None if a is None else np.ascontiguousarray(a, dtype=np.float32)

    # OIDN takes the normal only together with the albedo.
    normal = normal if albedo is not None else None
    return np.asarray(pyoidn.denoise(prepared(image), prepared(albedo), prepared(normal),
                                     hdr=True, quality="high"), dtype=np.float64)


def _smooth_background_chroma(xyz: np.ndarray, background: np.ndarray,
                              sigma_px: float = 1.5) -> np.ndarray:
    """Where no surface is seen (the sky through a window: the guides are zero there, so the
    denoiser trusts the colour as it is), keep each pixel's luminance and smooth its
    chromaticity over the neighbouring background pixels: the sky's luminance converges long
    before the colour noise of wavelength sampling does (x/y varying by 8 % at 32 spp)."""
    from scipy.ndimage import gaussian_filter

    if not background.any():
        return xyz
    weight = background.astype(np.float64)
    total = np.maximum(xyz.sum(axis=2), 1e-30)
    chroma = np.stack([gaussian_filter(xyz[..., c] / total * weight, sigma_px)
                       for c in range(3)], axis=2)
    chroma /= np.maximum(gaussian_filter(weight, sigma_px), 1e-12)[..., None]
    smoothed = chroma / np.maximum(chroma[..., 1:2], 1e-30) * xyz[..., 1:2]
    return np.where(background[..., None], smoothed, xyz)


CHROMA_SIGMA_PX = 8.0
"""Width (pixels, Gaussian sigma) over which the denoised image is given back the render's own
chromaticity (:func:`_restore_chromaticity`)."""


def _restore_chromaticity(rendered: np.ndarray, denoised: np.ndarray, weight: np.ndarray,
                          sigma_px: float = CHROMA_SIGMA_PX) -> np.ndarray:
    """``denoised`` with its X and Z scaled so that its local mean chromaticity (X/Y and Z/Y
    over a Gaussian of ``sigma_px``, counting only ``weight``-ed pixels) is the render's.

    Guided by the albedo, the denoiser leans a noisy pixel's colour towards the albedo's: at
    8 spp a grey wall under a candle came out 0.003 nearer neutral in CIE x than it had been
    rendered, and the render's mean is the unbiased one. Only the ratios are restored, over a
    width in which the X, Y and Z of the same paths average out; the denoised luminance and
    its detail are kept."""
    from scipy.ndimage import gaussian_filter

    def local(image, c):
        return gaussian_filter(image[..., c] * weight, sigma_px)

    y_rendered, y_denoised = local(rendered, 1), local(denoised, 1)
    restored = denoised.copy()
    for c in (0, 2):
        ratio = (local(rendered, c) * y_denoised) / np.maximum(local(denoised, c) * y_rendered,
                                                               1e-30)
        restored[..., c] *= np.where(y_rendered > 0, ratio, 1.0)
    return restored


def denoise_view(xyz: np.ndarray, scotopic: np.ndarray, albedo: np.ndarray | None = None,
                 normal: np.ndarray | None = None,
                 keep: np.ndarray | None = None,
                 segments: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, dict]:
    """Denoised copies of a render's luminous and scotopic images, for display.

    Parameters
    ----------
    xyz : (H, W, 3) float, cd/m^2
    scotopic : (H, W) float, scotopic cd/m^2
    albedo, normal : (H, W, 3) float, optional
        The render's guides.
    keep : (H, W) bool, optional
        Pixels kept as rendered: those the display shows at its peak anyway (flames, the
        sun). The denoiser sees them dimmed to the brightest other pixel, so that it neither
        spreads them nor recolours them (given a candle flame at 3000 cd/m^2 it raised the
        flame's pixel by 44 % and turned its neighbour green).
    segments : (H, W) int, optional
        Regions (the render's ``painting.id``, 0 for none) whose mean luminance and mean
        scotopic luminance the denoised image is scaled back to: the denoiser alone moved a
        small dark red painting's mean by 1.7 %, a blue one's by 2.6 %.

    Returns
    -------
    (xyz, scotopic, parameters): the denoised images (same shapes and units) and what was done.
    """
    from lightsim.exr import XYZ_TO_REC709

    xyz = np.asarray(xyz, np.float64)
    scotopic = np.clip(np.asarray(scotopic, np.float64), 0.0, None)
    keep = np.zeros(scotopic.shape, bool) if keep is None else np.asarray(keep, bool)
    dim = np.ones(scotopic.shape)
    if keep.any() and (~keep).any():
        ceiling = max(float(xyz[..., 1][~keep].max()), 1e-12)
        dim = np.where(keep, ceiling / np.maximum(xyz[..., 1], ceiling), 1.0)
    to_ap0 = _xyz_to_ap0()
    if albedo is not None:
        albedo = np.clip(np.asarray(albedo) @ (to_ap0 @ np.linalg.inv(XYZ_TO_REC709)).T,
                         0.0, 1.0)
    ap0 = np.clip(xyz @ to_ap0.T, 0.0, None) * dim[..., None]
    shown = np.clip(_oidn(ap0, albedo, normal), 0.0, None) @ np.linalg.inv(to_ap0).T
    shown = _restore_chromaticity(xyz, shown, (~keep).astype(np.float64))
    grey = np.repeat((scotopic * dim)[..., None], 3, axis=2)
    rods = np.clip(_oidn(grey, albedo, normal), 0.0, None).mean(axis=2)
    shown[keep], rods[keep] = xyz[keep], scotopic[keep]
    if normal is not None:
        shown = _smooth_background_chroma(shown, ~np.any(np.asarray(normal) != 0, axis=2) & ~keep)
    if segments is not None:
        from scipy.ndimage import binary_erosion

        for number in np.unique(segments[segments > 0]):
            region = segments == number
            # Measured inside the edge pixels, which mix the region with what surrounds it.
            inside = binary_erosion(region) if binary_erosion(region).any() else region
            shown[region] *= xyz[..., 1][inside].sum() / max(shown[..., 1][inside].sum(), 1e-30)
            rods[region] *= scotopic[inside].sum() / max(rods[inside].sum(), 1e-30)
    guides = [] if albedo is None else ["albedo"] + (["normal"] if normal is not None else [])
    return shown, rods, {"method": DENOISER, "guides": guides,
                       "pixels_kept": int(keep.sum())}
