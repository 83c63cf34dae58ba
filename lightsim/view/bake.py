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
the path tracer's rays cannot hit (the sun of the interior integrator, which a scene has when
its sky is seen through a ``PortalLight``; without one the sun's disk stays in the sky and only
the rays that happen to hit it bring it, noisily). The hemisphere is sampled by the cosine (``E = pi mean(L)``),
each ray with four stratified wavelengths drawn over 360-830 nm with the density Mitsuba's
sensors use (a sech^2 around 538 nm that follows the colour-matching functions), and the spectrum
is reduced to the viewer's channels: linear Rec.709 (CIE 1931, 683 lm/W) and scotopic
(CIE 1951 V', 1700 lm/W), in lux.

Indirect irradiance varies slowly across a surface (Ward, Rubinstein and Clear 1988, on which
irradiance caching rests), so the ray-traced term is filtered over ``smooth_m`` (a Gaussian over
the vertices of the same surface: normals agreeing, coplanar within ``PLANE_M``, whichever mesh
they belong to) before the sun, which has sharp edges, is added; the triangles across a sunlit
patch's edge are then split ``SUN_LEVELS`` times, the sun computed exactly at the new vertices
and the rest interpolated. A vertex's rays start ``INSET_M`` inside its triangles, off the
seams between meshes. A surface is seen from the side its normal points to, or from both where
the mesh is open (a wall quad, a shutter panel): the bake then holds both sides.

References
----------
Ward, G. J., Rubinstein, F. M. and Clear, R. D. (1988). A ray tracing solution for diffuse
interreflection. SIGGRAPH 88, 85-92. doi:10.1145/54852.378490
"""

from __future__ import annotations

import numpy as np

__all__ = ["BAKE_SPP", "SMOOTH_M", "PLANE_M", "INSET_M", "SUN_LEVELS", "viewer_sensitivities",
           "irradiance_at", "linear_radiance",
           "sun_irradiance_at", "smooth_coplanar", "inset_points", "split_faces",
           "refine_sun_edges"]

BAKE_SPP = 128
"""Rays per vertex and side."""

SMOOTH_M = 0.2
"""Standard deviation of the filter over the ray-traced irradiance (m)."""

PLANE_M = 0.02
"""How far from a point's tangent plane a neighbour may lie and still be filtered with it (m)."""

INSET_M = 0.01
"""How far a vertex's rays start inside its triangles (m)."""

SUN_LEVELS = 3
"""Times the triangles on a sunlit patch's edge are split (0.2 m edges become 0.025 m)."""

_LAMBDA_MIN, _LAMBDA_SPAN = 360.0, 470.0
_VISIBLE_CENTRE_NM, _VISIBLE_RATE = 538.0, 0.0072     # the density sech^2(a (lambda - c))
_RAYS_PER_CALL = 1 << 20


def viewer_sensitivities() -> np.ndarray:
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
                  flames=(), moments: bool = False) -> tuple:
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
    moment : (N, 3, 4) float
        With ``moments``: the ray-traced light's first moment ``integral of L(x, w) w cos(theta)
        dw`` (world x, y, z; the four channels), which with ``E`` gives the light's linear
        model in direction (:func:`linear_radiance`).
    """
    import mitsuba as mi

    from lightsim.exr import xyz_to_rec709

    points = np.asarray(points, np.float64)
    normals = np.asarray(normals, np.float64)
    normals = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    weights = viewer_sensitivities()
    rng = np.random.default_rng(seed)
    origins = _offset(points, normals)
    sums = np.zeros((len(points), 4))
    first = np.zeros((len(points), 3, 4))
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
        if moments:
            first[rows] += np.einsum("mi,mc->mic", d, channels).reshape(-1, spp, 3, 4).sum(1)
        if progress:
            progress.end_pass(progress.done + rows.stop - rows.start)
    traced = np.pi * sums / spp
    spectrum = np.pi * bins / np.maximum(counts, 1.0)
    sun, sun_spectrum = sun_irradiance_at(scene, integrator, points, normals)
    spectrum = spectrum + sun_spectrum
    traced[:, :3] = xyz_to_rec709(traced[:, :3])
    if not moments:
        return traced, sun, spectrum
    first = np.pi * first / spp
    first[..., :3] = xyz_to_rec709(first[..., :3])
    return traced, sun, spectrum, first


def linear_radiance(irradiance: np.ndarray, moment: np.ndarray, normals: np.ndarray):
    """``(c0, c)``: the radiance ``L(w) = c0 + c . w`` over the hemisphere of ``normals``
    (N, 3) that has the irradiance ``E = integral L cos`` (N, C) and first moment
    ``M = integral L w cos`` (N, 3, C) given: along the normal ``E = pi c0 + 2 pi / 3 c_n``
    and ``M_n = 2 pi / 3 c0 + pi / 2 c_n``, across it ``M_t = pi / 4 c_t``, so

        c0 = (9 E - 12 M_n) / pi,   c_n = (18 M_n - 12 E) / pi,   c_t = 4 M_t / pi.

    An isotropic field (``M = 2 E n / 3``) gives ``c0 = E / pi``, ``c = 0``. Returns (N, C) and
    (N, 3, C). (The viewer's metals reflect ``c0 + g c . r`` in their mirror direction r.)"""
    n = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    m_n = np.einsum("nic,ni->nc", moment, n)
    c0 = (9.0 * irradiance - 12.0 * m_n) / np.pi
    c_n = (18.0 * m_n - 12.0 * irradiance) / np.pi
    tangential = moment - n[..., None] * m_n[:, None, :]
    return c0, 4.0 * tangential / np.pi + n[..., None] * c_n[:, None, :]


def _offset(points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Ray origins off the surface by a relative step (float32 rays), each point's own scale."""
    return points + normals * 1e-4 * np.maximum(1.0, np.abs(points).max(axis=1, keepdims=True))


def sun_irradiance_at(scene, integrator, points: np.ndarray, normals: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
    """((N, 4) the sun's irradiance at ``points`` facing ``normals``: linear Rec.709 lux and
    scotopic lux, zero in shadow; (471,) its mean spectral irradiance over the points): the
    portal sun of the interior integrator, by a shadow ray each; zeros without one."""
    import drjit as dr
    import mitsuba as mi

    from lightsim.exr import xyz_to_rec709

    points = np.asarray(points, np.float64)
    normals = np.asarray(normals, np.float64)
    sun = np.zeros((len(points), 4))
    spectrum = np.zeros(int(_LAMBDA_SPAN) + 1)
    if not (getattr(integrator, "n_portals", 0) and getattr(integrator, "sun", False)):
        return sun, spectrum
    weights = viewer_sensitivities()
    direction = np.array(integrator.sun_dir, np.float64)
    cos = normals @ direction
    lit = np.flatnonzero(cos > 0)
    if not len(lit):
        return sun, spectrum
    origins = _offset(points[lit], normals[lit])
    shadow = mi.Ray3f(mi.Point3f(*origins.T.astype(np.float32)),
                      mi.Vector3f(*np.tile(direction, (len(lit), 1)).T.astype(np.float32)))
    seen = ~np.array(scene.ray_test(shadow))
    grid = np.arange(_LAMBDA_MIN, _LAMBDA_MIN + _LAMBDA_SPAN + 1.0)
    si = dr.zeros(mi.SurfaceInteraction3f)
    values = []
    for group in np.array_split(grid, int(np.ceil(len(grid) / 4))):
        si.wavelengths = mi.Spectrum(*[float(x) for x in np.resize(group, 4)])
        values.extend(np.array(integrator.sun_e.eval(si)).ravel()[:len(group)])
    sun_spectrum = np.asarray(values)
    per_normal = np.trapezoid(sun_spectrum[:, None] * weights, grid, axis=0)
    sun[lit] = (seen * cos[lit])[:, None] * per_normal
    sun[:, :3] = xyz_to_rec709(sun[:, :3])
    return sun, sun_spectrum * float(np.sum(seen * cos[lit])) / len(points)


def split_faces(faces: np.ndarray, count: int, chosen: np.ndarray):
    """Split the ``chosen`` triangles in four and their neighbours in two or three, so that no
    vertex lies on another triangle's edge (a T-junction, which opens cracks when drawn).

    Returns
    -------
    faces : (F', 3) int
        The new triangles, in the same winding.
    edges : (E, 2) int
        The vertex pair whose midpoint each new vertex ``count + i`` is.
    """
    faces = np.asarray(faces, np.int64)
    sides = np.sort(np.stack([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]], 1), 2)
    unique, inverse = np.unique(sides.reshape(-1, 2), axis=0, return_inverse=True)
    inverse = inverse.reshape(-1, 3)
    marked = np.zeros(len(unique), bool)
    marked[inverse[chosen].ravel()] = True
    middle = np.full(len(unique), -1)
    middle[marked] = count + np.arange(int(marked.sum()))
    mid = middle[inverse]                                   # (F, 3): midpoint of edge k or -1
    marks = (mid >= 0).sum(axis=1)
    out = [faces[marks == 0]]
    rows = np.arange(len(faces))
    for k in range(3):
        # one split edge, rolled to (a, b): two triangles
        one = rows[(marks == 1) & (mid[:, k] >= 0)]
        f, m = np.roll(faces[one], -k, axis=1), mid[one, k]
        out += [np.column_stack([f[:, 0], m, f[:, 2]]), np.column_stack([m, f[:, 1], f[:, 2]])]
        # two split edges, the whole one rolled to (c, a): three triangles
        two = rows[(marks == 2) & (mid[:, k] < 0)]
        r = (k + 1) % 3
        f, m = np.roll(faces[two], -r, axis=1), np.roll(mid[two], -r, axis=1)
        out += [np.column_stack([m[:, 0], f[:, 1], m[:, 1]]),
                np.column_stack([f[:, 0], m[:, 0], m[:, 1]]),
                np.column_stack([f[:, 0], m[:, 1], f[:, 2]])]
    three = rows[marks == 3]
    f, m = faces[three], mid[three]
    out += [np.column_stack([f[:, 0], m[:, 0], m[:, 2]]),
            np.column_stack([m[:, 0], f[:, 1], m[:, 1]]),
            np.column_stack([m[:, 2], m[:, 1], f[:, 2]]), m]
    return np.concatenate(out), unique[marked]


def refine_sun_edges(mesh, uvs: np.ndarray, values: dict, sun_at, levels: int = SUN_LEVELS,
                     contrast: float = 0.05):
    """Split the triangles across which the sun's irradiance changes (a sunlit patch's edge)
    ``levels`` times (:func:`split_faces`, without T-junctions), so that the patch is as sharp
    as its vertices allow.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        With vertex normals.
    uvs : (N, 2) float
    values : dict of (N, C) arrays
        Per-vertex values carried to the new vertices by linear interpolation (the traced
        irradiance, which varies slowly); ``values["sun"]`` is recomputed there instead.
    sun_at : callable
        ``sun_at(points, normals) -> (M, 4)``: the sun's irradiance.
    contrast : float
        A triangle is split when its vertices' sun differ by more than this fraction of the
        mesh's brightest.

    Returns
    -------
    (mesh, uvs, values)
    """
    import trimesh

    for _ in range(levels):
        sun = values["sun"][:, 1]
        top = float(sun.max()) if len(sun) else 0.0
        if top <= 0:
            break
        corners = sun[mesh.faces]
        chosen = np.flatnonzero(corners.max(axis=1) - corners.min(axis=1) > contrast * top)
        if not len(chosen):
            break
        count = len(mesh.vertices)
        faces, edges = split_faces(mesh.faces, count, chosen)

        def extended(a):
            a = np.asarray(a, np.float64)
            return np.concatenate([a, 0.5 * (a[edges[:, 0]] + a[edges[:, 1]])])

        vertices = extended(mesh.vertices)
        normals = extended(mesh.vertex_normals)
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
        uvs = extended(uvs)
        values = {name: extended(v) for name, v in values.items()}
        mesh = trimesh.Trimesh(vertices, faces, process=False, vertex_normals=normals)
        fresh = np.arange(count, len(vertices))
        values["sun"][fresh] = sun_at(inset_points(vertices, faces)[fresh], normals[fresh])
    return mesh, uvs, values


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
    pairs = cKDTree(points).query_pairs(2.5 * sigma_m, output_type="ndarray")
    count = len(points)
    # every directed pair (i, j), i's own point included: the plane test is i's tangent plane
    i = np.concatenate([pairs[:, 0], pairs[:, 1], np.arange(count)])
    j = np.concatenate([pairs[:, 1], pairs[:, 0], np.arange(count)])
    offset = points[j] - points[i]
    same = (np.einsum("ij,ij->i", normals[j], normals[i]) > 0.9) & (
        np.abs(np.einsum("ij,ij->i", offset, normals[i])) < plane_m)
    i, j, offset = i[same], j[same], offset[same]
    w = np.exp(-0.5 * np.einsum("ij,ij->i", offset, offset) / sigma_m**2)
    total = np.bincount(i, weights=w, minlength=count)
    values = np.asarray(values)
    out = np.stack([np.bincount(i, weights=w * values[j, c], minlength=count)
                    for c in range(values.shape[1])], axis=1)
    return (out / total[:, None]).astype(values.dtype, copy=False)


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
