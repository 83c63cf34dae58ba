"""Per-pixel photometric-stereo solves as single fused Dr.Jit (LLVM) kernels.

The numpy estimators move every observation through memory several times (grey image,
pseudo-inverse product, shading, albedo sums: ~0.8 kB per pixel and pass in float64). The same
arithmetic traced with Dr.Jit becomes one vectorised kernel per band that reads each
observation once, in float32, on every core: least squares (Woodham 1980) and the nearby-LED
solve on the painting plane (Queau et al. 2018, first iteration) give the numpy estimators'
normals to float32 rounding (checked in the tests); the GGX highlight of a fitted lobe
(:func:`capture_pipeline.ps.specular.ggx_basis`) is evaluated the same way for the tiled route.

Dr.Jit is reached through :mod:`lightsim.mitsuba.variant`, the one place that finds a usable
LLVM; without one (``scalar_spectral``), :func:`available` is False and callers use numpy.

References
----------
Woodham, R. J. (1980). Photometric method for determining surface orientation from multiple
images. Optical Engineering, 19(1), 139-144. doi:10.1117/12.7972479
Jakob, W., Speierer, S., Roussel, N. and Vicini, D. (2022). Dr.Jit: A Just-In-Time Compiler for
Differentiable Rendering. ACM TOG 41(4). doi:10.1145/3528223.3530099
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

__all__ = ["available", "woodham_fused", "nearby_plane_fused", "ggx_highlight_fused"]


@lru_cache(maxsize=1)
def _llvm():
    """drjit's LLVM Float type, or None without a usable LLVM."""
    from lightsim.mitsuba.variant import mitsuba

    _, choice = mitsuba()
    if not choice.variant.startswith("llvm"):
        return None
    import drjit.llvm

    return drjit.llvm.Float


def _uint32():
    """drjit's LLVM UInt32 type (gather indices)."""
    import drjit.llvm

    return drjit.llvm.UInt32


def available() -> bool:
    """Whether the fused kernels can run here (an LLVM variant was selected)."""
    return _llvm() is not None


def _unit(b):
    import drjit as dr

    length = dr.sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2])
    inverse = dr.select(length > 0, dr.rcp(length), 0.0)
    return [v * inverse for v in b], length


def _led_light(positions_mm, led: int, x, y, plane_z_mm: float, directions, anisotropy):
    """(unit direction to the LED (3 Floats), its irradiance factor 1 / r^2 times the
    cos^mu anisotropy about its axis) for pixels (x, y) on the plane z = plane_z_mm."""
    import drjit as dr

    d = [float(positions_mm[led, 0]) - x, float(positions_mm[led, 1]) - y,
         _llvm()(float(positions_mm[led, 2]) - plane_z_mm)]
    inverse_r = dr.rsqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    light = [component * inverse_r for component in d]
    factor = inverse_r * inverse_r
    if directions is not None and anisotropy is not None and anisotropy[led] != 0:
        axis = [float(v) for v in np.asarray(directions[led], float)
                / np.linalg.norm(directions[led])]
        cosine = dr.maximum(-(axis[0] * light[0] + axis[1] * light[1] + axis[2] * light[2]),
                            0.0)
        factor = factor * dr.power(cosine, float(anisotropy[led]))
    return light, factor


def woodham_fused(images: np.ndarray, lights: np.ndarray, mask=None,
                  statistics: bool = False):
    """((H, W, 3) normals, (H, W, C) albedo), float32, as
    :func:`.woodham.estimate_Woodham1980`, fused. With ``statistics``, also the (H, W) RMS
    re-rendering residual over images and channels, the (H, W) count of shadowed
    observations (n . l <= 0) and the (H, W) reflection (observed minus Lambertian, mean over
    images and channels), from the same kernel."""
    import drjit as dr

    from capture_pipeline.ps.woodham import checked_inputs

    Float = _llvm()
    images = np.asarray(images)
    _, lights = checked_inputs(images[:, :1, :1], lights, minimum_lights=3)
    k, h, w, c = images.shape
    # Each frame goes in as it is laid out (pixels x channels, float32); the kernel gathers
    # the channels, so no transposed copy is made on the host.
    pixel = dr.arange(_uint32(), h * w) * c
    observed = []
    for j in range(k):
        frame = Float(np.ascontiguousarray(images[j], np.float32).ravel())
        observed.append([dr.gather(Float, frame, pixel + ch) for ch in range(c)])
    pinv = np.linalg.pinv(lights)
    grey = [sum(channels[1:], channels[0]) * (1.0 / c) for channels in observed]
    b = [sum((float(pinv[i, j]) * grey[j] for j in range(1, k)), float(pinv[i, 0]) * grey[0])
         for i in range(3)]
    normal, length = _unit(b)
    numerator, denominator = [Float(0.0)] * c, Float(0.0)
    for j in range(k):
        shading = dr.maximum(float(lights[j, 0]) * normal[0] + float(lights[j, 1]) * normal[1]
                             + float(lights[j, 2]) * normal[2], 0.0)
        denominator = denominator + shading * shading
        numerator = [numerator[ch] + observed[j][ch] * shading for ch in range(c)]
    scale = dr.select(denominator > 0, dr.rcp(denominator), 0.0)
    albedo = [value * scale for value in numerator]
    outputs = [*normal, *albedo, length]
    if statistics:
        squares, shadowed, errors = Float(0.0), Float(0.0), Float(0.0)
        for j in range(k):
            cosine = (float(lights[j, 0]) * normal[0] + float(lights[j, 1]) * normal[1]
                      + float(lights[j, 2]) * normal[2])
            shading = dr.maximum(cosine, 0.0)
            shadowed = shadowed + dr.select(cosine <= 0, 1.0, 0.0)
            for ch in range(c):
                error = albedo[ch] * shading - observed[j][ch]
                squares = squares + error * error
                errors = errors + error
        outputs += [dr.sqrt(squares * (1.0 / (k * c))), shadowed, -errors * (1.0 / (k * c))]
    dr.eval(outputs)
    arrays = [np.asarray(v).reshape(h, w) for v in outputs]
    normals, albedo = np.stack(arrays[:3], axis=2), np.stack(arrays[3:3 + c], axis=2)
    valid = arrays[3 + c] > 0
    if mask is not None:
        valid &= np.asarray(mask, bool)
    result = (np.where(valid[..., None], normals, np.float32(np.nan)),
              np.where(valid[..., None], albedo, np.float32(np.nan)))
    return result + (arrays[4 + c], arrays[5 + c], arrays[6 + c]) if statistics else result


def nearby_plane_fused(images: np.ndarray, positions_mm: np.ndarray, pixel_x_mm: np.ndarray,
                       pixel_y_mm: np.ndarray, plane_z_mm: float, directions=None,
                       anisotropy=None, intensities=None, owner=None, mask=None,
                       channel_intensities=None):
    """((H, W, 3) normals, (H, W) albedo-like scale), float32, of (k, H, W) grey images under
    nearby LEDs, every pixel on the plane ``z = plane_z_mm``: the first iteration of
    :func:`.nearby.estimate_nearby`, fused (3 x 3 normal equations solved by cofactors, with
    the same tiny ridge).

    With (k, H, W, C) colour images and ``channel_intensities`` (n, C), the normals come from
    the channels' mean (the nearby solver's grey images), and the same kernel returns
    ``(normals, albedo (H, W, C), residual (H, W), shadowed (H, W), reflection (H, W))``: the
    least-squares albedo per channel under each channel's irradiance vectors, the RMS
    re-rendering residual over images and channels, the count of observations with
    ``n . v <= 0`` (channel 0), and the mean over images and channels of observed minus
    Lambertian prediction (the reflection map).
    """
    import drjit as dr

    Float = _llvm()
    images = np.asarray(images)
    colour = images.ndim == 4
    if colour and channel_intensities is None:
        raise ValueError("colour images need channel_intensities (one RGB per LED)")
    k, h, w = images.shape[:3]
    c = images.shape[3] if colour else 1
    owner = np.arange(k) if owner is None else np.asarray(owner, dtype=int)
    n_led = len(positions_mm)
    intensities = np.ones(n_led) if intensities is None else np.asarray(intensities, float)
    # Irradiance factors are ~I / r^2 (1e-6 at a metre): rescaled to ~1 so that the 3 x 3
    # determinant (their sixth power) stays far from float32's underflow. The scale depends on
    # the rig only (distances to the plane's origin), so every band of a frame traces the same
    # kernel and Dr.Jit compiles it once.
    origin = np.array([0.0, 0.0, plane_z_mm])
    typical = np.mean(intensities / np.sum((positions_mm - origin) ** 2, axis=1))
    sets = [intensities / typical]   # grey, then one set per channel
    if colour:
        sets += list(np.asarray(channel_intensities, float).T / typical)
    x = Float(np.ascontiguousarray(np.broadcast_to(pixel_x_mm, (h, w)), np.float32).ravel())
    y = Float(np.ascontiguousarray(np.broadcast_to(pixel_y_mm, (h, w)), np.float32).ravel())
    vectors = [[[Float(0.0)] * 3 for _ in range(k)] for _ in sets]
    for led in range(n_led):
        light, factor = _led_light(positions_mm, led, x, y, plane_z_mm, directions, anisotropy)
        direction = [factor * component for component in light]
        image = int(owner[led])
        for index, weights in enumerate(sets):
            vectors[index][image] = [vectors[index][image][i] + float(weights[led]) * direction[i]
                                     for i in range(3)]
    if colour:
        pixel = dr.arange(_uint32(), h * w) * c
        observed = []
        for j in range(k):
            frame = Float(np.ascontiguousarray(images[j], np.float32).ravel())
            observed.append([dr.gather(Float, frame, pixel + ch) for ch in range(c)])
        grey = [sum(channels[1:], channels[0]) * (1.0 / c) for channels in observed]
    else:
        flat = np.ascontiguousarray(images.reshape(k, h * w), np.float32)
        grey = [Float(flat[j]) for j in range(k)]
    A = [[Float(0.0)] * 3 for _ in range(3)]
    rhs = [Float(0.0)] * 3
    for j in range(k):
        for i in range(3):
            rhs[i] = rhs[i] + vectors[0][j][i] * grey[j]
            for m in range(i, 3):
                A[i][m] = A[i][m] + vectors[0][j][i] * vectors[0][j][m]
    ridge = 1e-12 * (A[0][0] + A[1][1] + A[2][2]) + 1e-30
    a, b_, c_ = A[0][0] + ridge, A[0][1], A[0][2]
    d_, e, f = A[1][1] + ridge, A[1][2], A[2][2] + ridge
    # Inverse of the symmetric [[a, b, c], [b, d, e], [c, e, f]] by cofactors.
    c00, c01, c02 = d_ * f - e * e, c_ * e - b_ * f, b_ * e - c_ * d_
    c11, c12, c22 = a * f - c_ * c_, b_ * c_ - a * e, a * d_ - b_ * b_
    determinant = a * c00 + b_ * c01 + c_ * c02
    inverse = dr.select(dr.abs(determinant) > 0, dr.rcp(determinant), 0.0)
    solution = [(c00 * rhs[0] + c01 * rhs[1] + c02 * rhs[2]) * inverse,
                (c01 * rhs[0] + c11 * rhs[1] + c12 * rhs[2]) * inverse,
                (c02 * rhs[0] + c12 * rhs[1] + c22 * rhs[2]) * inverse]
    normal, length = _unit(solution)
    outputs = [*normal, length]
    if colour:
        shading = [[dr.maximum(sum(vectors[1 + ch][j][i] * normal[i] for i in range(3)), 0.0)
                    for ch in range(c)] for j in range(k)]
        albedo = []
        for ch in range(c):
            numerator = sum(observed[j][ch] * shading[j][ch] for j in range(k))
            denominator = sum(shading[j][ch] * shading[j][ch] for j in range(k))
            albedo.append(dr.select(denominator > 0, numerator / denominator, 0.0))
        errors = [observed[j][ch] - albedo[ch] * shading[j][ch]
                  for j in range(k) for ch in range(c)]
        squares = sum(error * error for error in errors)
        shadowed = sum(dr.select(shading[j][0] <= 0, 1.0, 0.0) for j in range(k))
        outputs += [albedo[ch] * (1.0 / typical) for ch in range(c)]
        outputs += [dr.sqrt(squares * (1.0 / (k * c))), shadowed,
                    sum(errors) * (1.0 / (k * c))]
    dr.eval(outputs)
    arrays = [np.asarray(v).reshape(h, w) for v in outputs]
    normals = np.stack(arrays[:3], axis=2)
    mask = np.ones((h, w), bool) if mask is None else np.asarray(mask, bool)
    normals = np.where(mask[..., None], normals, np.float32(np.nan))
    if not colour:
        return normals, np.where(mask, arrays[3] / np.float32(typical), np.float32(np.nan))
    albedo = np.where(mask[..., None], np.stack(arrays[4:4 + c], axis=2), np.float32(np.nan))
    return normals, albedo, arrays[4 + c], arrays[5 + c], arrays[6 + c]


def ggx_highlight_fused(normals: np.ndarray, positions_mm: np.ndarray, pixel_x_mm, pixel_y_mm,
                        plane_z_mm: float, view, alpha: np.ndarray, specular: np.ndarray,
                        ior: float, directions=None, anisotropy=None, intensities=None,
                        owner=None, images: int | None = None) -> np.ndarray:
    """(k, H, W) float32 highlights ``s E F(h.v) D(n.h) G / (4 n.v)`` of per-pixel GGX lobes
    (roughness ``alpha`` and specular albedo ``specular``, (H, W)) under nearby LEDs, every
    pixel on the plane ``z = plane_z_mm``: the specular part of
    :func:`capture_pipeline.ps.specular.ggx_basis` times s, summed over each image's LEDs.

    ``view`` is (3,) (orthographic) or (H, W, 3); ``normals`` (H, W, 3), NaN allowed (0 out)."""
    import drjit as dr

    from capture_pipeline.ps.specular import fresnel_dielectric, smith_g1

    Float = _llvm()
    h, w = normals.shape[:2]
    n_led = len(positions_mm)
    owner = np.arange(n_led) if owner is None else np.asarray(owner, dtype=int)
    k = int(owner.max()) + 1 if images is None else images
    intensities = np.ones(n_led) if intensities is None else np.asarray(intensities, float)

    def field(values):
        return Float(np.ascontiguousarray(np.broadcast_to(values, (h, w)), np.float32).ravel())

    filled = np.nan_to_num(normals)
    n = [field(filled[..., i]) for i in range(3)]
    v = [field(np.asarray(view)[..., i]) for i in range(3)]
    x, y = field(pixel_x_mm), field(pixel_y_mm)
    a, s = field(np.nan_to_num(alpha)), field(np.nan_to_num(specular))
    n_v = dr.maximum(n[0] * v[0] + n[1] * v[1] + n[2] * v[2], 1e-6)
    g_view = smith_g1(n_v, a, dr)
    highlights = [Float(0.0)] * k
    for led in range(n_led):
        light, factor = _led_light(positions_mm, led, x, y, plane_z_mm, directions, anisotropy)
        factor = float(intensities[led]) * factor
        n_l = n[0] * light[0] + n[1] * light[1] + n[2] * light[2]
        half, _ = _unit([light[i] + v[i] for i in range(3)])
        n_h = dr.clip(n[0] * half[0] + n[1] * half[1] + n[2] * half[2], 0.0, 1.0)
        h_v = dr.clip(half[0] * v[0] + half[1] * v[1] + half[2] * v[2], 0.0, 1.0)
        denominator = n_h * n_h * (a * a - 1.0) + 1.0
        distribution = a * a / (np.pi * denominator * denominator)
        lobe = fresnel_dielectric(h_v, ior, dr) * distribution * smith_g1(n_l, a, dr) * g_view \
            / (4.0 * n_v)
        image = int(owner[led])
        highlights[image] = highlights[image] + dr.select(n_l > 0, factor * lobe, 0.0)
    highlights = [value * s for value in highlights]
    dr.eval(highlights)
    return np.stack([np.asarray(value).reshape(h, w) for value in highlights])
