"""The light the viewer's point lights do not give: irradiance baked at mesh vertices by the
path tracer.

The viewer shades its point lights itself (direct light, every frame, flickering); what reaches
a surface after a bounce (the walls lit by the candles, the room lit by its sunlit floor) and
what comes from the sky and the sun (which the viewer has no shadows for) is precomputed here,
per vertex, by the same interior path tracer and scene as ``lightsim render``, and interpolated
across triangles by the GPU.

At a vertex ``x`` with normal ``n`` the baked irradiance is

    E(x, n) = integral over the hemisphere of n of L(x, w) cos(theta) dw  +  E_sun cos(theta_s) V

where ``L(x, w)`` is the radiance the path tracer returns along the ray from ``x`` in
direction ``w`` *unless that ray's first hit is an emitter's own shape* (a flame: the viewer
draws its light), so that what is left is the light reflected by the room and the sky seen
through the window; the second term is the sun seen from ``x`` (``V`` its visibility), which
the path tracer's rays cannot hit. The hemisphere is sampled by the cosine (``E = pi mean(L)``),
each ray with four stratified wavelengths drawn over 360-830 nm with the density Mitsuba's
sensors use (a sech^2 around 538 nm that follows the colour-matching functions), and the spectrum
is reduced to the viewer's channels: linear Rec.709 (CIE 1931, 683 lm/W) and scotopic
(CIE 1951 V', 1700 lm/W), in lux.

Indirect irradiance varies slowly across a surface (Ward, Rubinstein and Clear 1988, on which
irradiance caching rests), so the ray-traced term is filtered over ``smooth_m`` (a Gaussian over
the vertices of the same surface: normals agreeing, coplanar within ``PLANE_M``, whichever mesh
they belong to) before the sun, which has sharp edges, is added. A vertex's rays start
``INSET_M`` inside its triangles, off the seams between meshes. A surface is seen from the side
its normal points to, or from both where the mesh is open (a wall quad, a shutter panel): the
bake then holds both sides.

References
----------
Ward, G. J., Rubinstein, F. M. and Clear, R. D. (1988). A ray tracing solution for diffuse
interreflection. SIGGRAPH 88, 85-92. doi:10.1145/54852.378490
"""

from __future__ import annotations

import numpy as np

__all__ = ["BAKE_SPP", "SMOOTH_M", "PLANE_M", "INSET_M", "irradiance_at", "smooth_coplanar",
           "inset_points"]

BAKE_SPP = 128
"""Rays per vertex and side."""

SMOOTH_M = 0.2
"""Standard deviation of the filter over the ray-traced irradiance (m)."""

PLANE_M = 0.02
"""How far from a point's tangent plane a neighbour may lie and still be filtered with it (m)."""

INSET_M = 0.01
"""How far a vertex's rays start inside its triangles (m)."""

_LAMBDA_MIN, _LAMBDA_SPAN = 360.0, 470.0
_VISIBLE_CENTRE_NM, _VISIBLE_RATE = 538.0, 0.0072     # the density sech^2(a (lambda - c))
_RAYS_PER_CALL = 1 << 20


def _sensitivities() -> np.ndarray:
    """(471, 4) CIE 1931 x, y, z bar and CIE 1951 V' on 360-830 nm, each times its efficacy."""
    from abacus.photometry import K_M, K_M_SCOTOPIC
    from lightsim.mitsuba.film import vision_sensitivities

    curves, _ = vision_sensitivities()
    return (curves[:4] * np.array([K_M, K_M, K_M, K_M_SCOTOPIC])[:, None]).T


def _visible_wavelengths(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(wavelengths nm, 1 / density) from ``u`` (M, K): the density ``a sech^2(a (lambda -
    c)) / Z`` on 360-830 nm, which follows the colour-matching functions (the shape Mitsuba's
    sensors sample; c = 538 nm, a = 0.0072 / nm), by its inverse distribution function."""
    a, c = _VISIBLE_RATE, _VISIBLE_CENTRE_NM
    low, high = np.tanh(a * (_LAMBDA_MIN - c)), np.tanh(a * (_LAMBDA_MIN + _LAMBDA_SPAN - c))
    lam = c + np.arctanh(low + u * (high - low)) / a
    density = a / np.cosh(a * (lam - c)) ** 2 / (high - low)
    return lam, 1.0 / density


def _cosine_directions(normals: np.ndarray, u: np.ndarray) -> np.ndarray:
    """(N, 3) unit directions cosine-distributed about ``normals`` (N, 3), from ``u`` (N, 2)."""
    n = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    helper = np.where(np.abs(n[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    t = np.cross(n, helper)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    b = np.cross(n, t)
    r, phi = np.sqrt(u[:, 0]), 2.0 * np.pi * u[:, 1]
    z = np.sqrt(np.clip(1.0 - u[:, 0], 0.0, 1.0))
    return (r * np.cos(phi))[:, None] * t + (r * np.sin(phi))[:, None] * b + z[:, None] * n


def irradiance_at(scene, integrator, points: np.ndarray, normals: np.ndarray,
                  spp: int = BAKE_SPP, seed: int = 0, progress=None,
                  flames=()) -> tuple[np.ndarray, np.ndarray]:
    """The ray-traced and the sun's irradiance at ``points`` facing ``normals``.

    Parameters
    ----------
    scene : mitsuba.Scene
        The translated scene (a JIT variant).
    integrator : mitsuba.SamplingIntegrator
        Its integrator (:func:`lightsim.mitsuba.interior.assemble`'s, which holds the sun and
        sky of a scene with portals).
    points, normals : (N, 3) float, metres and unit vectors
    spp : int
        Cosine-distributed rays per point.
    progress : lightsim.progress.PassProgress, optional
        Advanced by the points done (one pass a batch of rays).
    flames : sequence of ((3,) centre m, radius m)
        The spherical lights the viewer draws itself: a ray whose first hit is on one of them
        brings nothing (the other emitters' light, seen directly, is in the bake).

    Returns
    -------
    traced, sun : (N, 4) float
        Linear Rec.709 irradiance (lux) and scotopic irradiance (scotopic lux); ``sun`` is zero
        where the scene has no sun.
    spectrum : (471,) float
        The mean over the points of the spectral irradiance (W m^-2 nm^-1 on 360-830 nm), the
        colour of the baked light (:func:`lightsim.view.scotopic.rod_weights`).
    """
    import drjit as dr
    import mitsuba as mi

    from lightsim.exr import xyz_to_rec709

    points = np.asarray(points, np.float64)
    normals = np.asarray(normals, np.float64)
    normals = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    weights = _sensitivities()
    rng = np.random.default_rng(seed)
    # off the surface by a relative step (float32 rays), a point's own scale
    origins = points + normals * 1e-4 * np.maximum(1.0, np.abs(points).max(axis=1,
                                                                         keepdims=True))
    sums = np.zeros((len(points), 4))
    bins, counts = np.zeros(len(weights)), np.zeros(len(weights))
    per_call = max(1, _RAYS_PER_CALL // spp)
    sampler = mi.load_dict({"type": "independent"})
    for start in range(0, len(points), per_call):
        rows = slice(start, min(start + per_call, len(points)))
        if progress:
            progress.start_pass(rows.stop - rows.start)
        o = np.repeat(origins[rows], spp, axis=0)
        d = _cosine_directions(np.repeat(normals[rows], spp, axis=0), rng.random((len(o), 2)))
        lam, inverse_density = _visible_wavelengths((rng.random((len(o), 1))
                                                     + np.arange(4) / 4) % 1.0)
        ray = mi.Ray3f(mi.Point3f(*o.T.astype(np.float32)), mi.Vector3f(*d.T.astype(np.float32)))
        ray.wavelengths = mi.Spectrum(*[mi.Float(c.astype(np.float32)) for c in lam.T])
        flame = np.zeros(len(o), bool)
        if len(flames):
            si = scene.ray_intersect(ray)
            hit = np.array(si.p).T
            for centre, radius in flames:
                flame |= np.linalg.norm(hit - centre, axis=1) <= 1.01 * radius + 1e-5
            flame &= np.array(si.is_valid() & si.shape.is_emitter())
        sampler.seed(seed + start, len(o))
        radiance, _, _ = integrator.sample(scene, sampler, mi.RayDifferential3f(ray))
        values = np.nan_to_num(np.array(radiance).T.astype(np.float64))     # (M, 4)
        values[flame] = 0.0
        index = np.clip(np.rint(lam - _LAMBDA_MIN).astype(int), 0, len(weights) - 1)
        channels = np.einsum("mk,mkc->mc", values * inverse_density / 4, weights[index])
        np.add.at(bins, index.ravel(), values.ravel())
        np.add.at(counts, index.ravel(), 1.0)
        sums[rows] += channels.reshape(-1, spp, 4).sum(axis=1)
        if progress:
            progress.end_pass(rows.stop)
    traced = np.pi * sums / spp
    spectrum = np.pi * bins / np.maximum(counts, 1.0)
    sun = np.zeros_like(traced)
    if getattr(integrator, "n_portals", 0) and getattr(integrator, "sun", False):
        direction = np.array(integrator.sun_dir, np.float64)
        cos = normals @ direction
        lit = np.flatnonzero(cos > 0)
        if len(lit):
            shadow = mi.Ray3f(mi.Point3f(*origins[lit].T.astype(np.float32)),
                              mi.Vector3f(*np.tile(direction, (len(lit), 1)).T
                                          .astype(np.float32)))
            seen = ~np.array(scene.ray_test(shadow))
            grid = np.arange(_LAMBDA_MIN, _LAMBDA_MIN + _LAMBDA_SPAN + 1.0)
            si = dr.zeros(mi.SurfaceInteraction3f)
            spectrum_sun = []
            for group in np.array_split(grid, int(np.ceil(len(grid) / 4))):
                si.wavelengths = mi.Spectrum(*[float(x) for x in np.resize(group, 4)])
                spectrum_sun.extend(np.array(integrator.sun_e.eval(si)).ravel()[:len(group)])
            sun_spectrum = np.asarray(spectrum_sun)
            per_normal = np.trapezoid(sun_spectrum[:, None] * weights, grid, axis=0)
            sun[lit] = (seen * cos[lit])[:, None] * per_normal
            spectrum = spectrum + sun_spectrum * float(np.sum(seen * cos[lit])) / len(points)
    for values in (traced, sun):
        values[:, :3] = xyz_to_rec709(values[:, :3])
    return traced, sun, spectrum


def smooth_coplanar(points: np.ndarray, normals: np.ndarray, values: np.ndarray,
                    sigma_m: float = SMOOTH_M, plane_m: float = PLANE_M) -> np.ndarray:
    """``values`` (N, C) at ``points`` (N, 3) facing ``normals`` (N, 3), filtered by a Gaussian
    of ``sigma_m`` over the points within 2.5 sigma that lie on the same surface: normals
    agreeing (cosine above 0.9) and within ``plane_m`` of the point's tangent plane (so that
    the pieces of one wall are filtered together, and a floor is not mixed with a wall, nor a
    wall with the back of its neighbour)."""
    from scipy.spatial import cKDTree

    if sigma_m <= 0 or len(points) < 2:
        return values
    tree = cKDTree(points)
    out = np.empty_like(values)
    for i, neighbours in enumerate(tree.query_ball_point(points, 2.5 * sigma_m)):
        neighbours = np.asarray(neighbours)
        offset = points[neighbours] - points[i]
        same = (normals[neighbours] @ normals[i] > 0.9) & (np.abs(offset @ normals[i])
                                                           < plane_m)
        chosen = neighbours[same]
        w = np.exp(-0.5 * np.sum(offset[same] ** 2, axis=1) / sigma_m**2)
        out[i] = w @ values[chosen] / w.sum()
    return out


def inset_points(vertices: np.ndarray, faces: np.ndarray, step_m: float = INSET_M
                 ) -> np.ndarray:
    """(N, 3) the vertices of a mesh moved ``step_m`` (at most half the way) towards the mean
    centroid of their triangles: a ray from a vertex on a room's edge would otherwise start on
    the seam between two meshes and could leave through it."""
    vertices = np.asarray(vertices, np.float64)
    centroids = vertices[faces].mean(axis=1)
    sums = np.zeros_like(vertices)
    counts = np.zeros(len(vertices))
    for corner in range(3):
        np.add.at(sums, faces[:, corner], centroids)
        np.add.at(counts, faces[:, corner], 1.0)
    towards = np.where(counts[:, None] > 0, sums / np.maximum(counts, 1)[:, None] - vertices, 0)
    length = np.linalg.norm(towards, axis=1, keepdims=True)
    step = np.minimum(step_m, 0.5 * length)
    return vertices + np.where(length > 0, towards / np.maximum(length, 1e-12), 0) * step
