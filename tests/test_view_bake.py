"""The viewer's light bake (:mod:`lightsim.view.bake`) and rod signal
(:mod:`lightsim.view.scotopic`) against closed forms and Mitsuba's own spectral upsampling.

Integrating sphere (radius R, Lambertian albedo rho), a point source of intensity I at its
centre: every wall point has luminance ``L = rho I / (pi R^2 (1 - rho))``, so the irradiance
the wall receives from the wall is ``pi L``. With a flame instead (a black sphere of radius r and
radiance L_e): a wall point sees it over the cosine-weighted fraction ``f = (r / R)^2`` of its
hemisphere, so ``L = rho L_e f / (1 - rho (1 - f))``; the bake leaves the flame to the viewer and
holds ``pi L (1 - f)``, and with the flame counted ``pi L (1 - f) + pi L_e f``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

POINTS = 400


def _mi():
    from lightsim.mitsuba.variant import mitsuba

    mi, _ = mitsuba()
    return mi


def _integrator():
    from lightsim.mitsuba.interior import interior_integrator
    from lightsim.render import RenderSettings

    defaults = RenderSettings()
    return interior_integrator(defaults.max_depth, defaults.rr_depth,
                               rr_threshold=defaults.rr_threshold)


def _wall_points(radius=1.0, seed=3):
    d = np.random.default_rng(seed).normal(size=(POINTS, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return d * radius * 0.9999, -d


def _photometric(values):
    """(Y lux, scotopic lux) per point from the bake's linear Rec.709 + scotopic channels."""
    from lightsim.exr import XYZ_TO_REC709

    xyz = values[:, :3] @ np.linalg.inv(XYZ_TO_REC709).T
    return xyz, values[:, 3]


def _flat_spectrum_factors():
    """What a flat spectrum of 1 W nm^-1 is in X, Y, Z (683 lm/W) and scotopic (1700 lm/W)."""
    from lightsim.mitsuba.film import vision_sensitivities
    from lightsim.mitsuba.spectra import WAVELENGTHS_NM

    curves, _ = vision_sensitivities()
    integrals = np.trapezoid(curves[:4], WAVELENGTHS_NM, axis=1)
    return integrals * np.array([683.0, 683.0, 683.0, 1700.0])


@pytest.mark.parametrize("rho", [0.5, 0.8])
def test_the_integrating_sphere_receives_the_closed_form(rho):
    from lightsim.view.bake import irradiance_at

    mi = _mi()
    intensity = 100.0
    scene = mi.load_dict({
        "type": "scene",
        "shell": {"type": "sphere", "radius": 1.0, "flip_normals": True,
                  "bsdf": {"type": "diffuse", "reflectance": {"type": "spectrum", "value": rho}}},
        "source": {"type": "point", "intensity": {"type": "spectrum", "value": intensity}}})
    points, normals = _wall_points()
    traced, sun, spectrum = irradiance_at(scene, _integrator(), points, normals, spp=128)
    exact = rho * intensity / (1 - rho)                     # W m^-2 nm^-1, at every point
    xyz, scotopic = _photometric(traced)
    factors = _flat_spectrum_factors() * exact
    # measured (rho 0.5): Y and scotopic within 0.08 % (0.3 % a point), X and Z within 0.7 %
    # (4 % a point: the blue and red ends get fewer wavelengths)
    for measured, expected, bound, spread in (
            (xyz[:, 0], factors[0], 0.015, 0.06), (xyz[:, 1], factors[1], 0.004, 0.01),
            (xyz[:, 2], factors[2], 0.015, 0.06), (scotopic, factors[3], 0.004, 0.01)):
        assert measured.mean() == pytest.approx(expected, rel=bound)
        assert measured.std() / expected < spread
    assert not sun.any()
    # the mean spectrum: flat, at the closed form, over the visible range
    assert np.median(spectrum[60:360]) == pytest.approx(exact, rel=0.02)


def _sphere_with_a_flame(rho, radiance, r):
    """A Lambertian sphere (R 1 m, ``rho``) with a flame at its centre (a sphere of radius
    ``r`` and ``radiance``): (scene, the flames the viewer draws itself)."""
    from lightsim.mitsuba.interior import scene_flames

    scene = _mi().load_dict({
        "type": "scene",
        "shell": {"type": "sphere", "radius": 1.0, "flip_normals": True,
                  "bsdf": {"type": "diffuse", "reflectance": {"type": "spectrum", "value": rho}}},
        "flame": {"type": "sphere", "center": [0, 0, 0], "radius": r,
                  "bsdf": {"type": "diffuse", "reflectance": 0.0},
                  "emitter": {"type": "area", "radiance": {"type": "spectrum",
                                                           "value": radiance}}}})
    return scene, [(np.asarray(f.centre), f.radius) for f in scene_flames(scene)]


@pytest.mark.parametrize("flames_left_to_the_viewer", [True, False])
def test_a_flame_is_left_to_the_viewer(flames_left_to_the_viewer):
    from lightsim.view.bake import irradiance_at

    rho, radiance, r = 0.5, 100.0, 0.2
    scene, flames = _sphere_with_a_flame(rho, radiance, r)
    assert len(flames) == 1
    points, normals = _wall_points()
    traced, _, _ = irradiance_at(scene, _integrator(), points, normals, spp=256,
                                 flames=flames if flames_left_to_the_viewer else ())
    f = r * r
    wall = rho * radiance * f / (1 - rho * (1 - f))
    exact = math.pi * wall * (1 - f) + (0.0 if flames_left_to_the_viewer else
                                        math.pi * radiance * f)
    xyz, _ = _photometric(traced)
    # measured: within 0.3 % (flame left out) and 1 % (counted, the flame found by chance)
    assert xyz[:, 1].mean() == pytest.approx(_flat_spectrum_factors()[1] * exact, rel=0.02)


@pytest.mark.parametrize("flames_left_to_the_viewer", [True, False])
def test_the_first_moment_of_a_flame_seen_from_the_wall_is_the_closed_form(
        flames_left_to_the_viewer):
    """The same sphere: from the wall the flame fills a cap of half-angle a about the normal
    (sin a = r / R) and the lit wall the rest, so the light's first moment lies along the
    normal, ``M_n = 2 pi / 3 (W cos^3 a + L_f (1 - cos^3 a))`` (the flame's ``L_f`` 0 when it
    is left to the viewer), and across it is zero."""
    from lightsim.exr import XYZ_TO_REC709
    from lightsim.view.bake import irradiance_at, linear_radiance

    rho, radiance, r = 0.5, 100.0, 0.2
    scene, flames = _sphere_with_a_flame(rho, radiance, r)
    points, normals = _wall_points()
    traced, _, _, moment = irradiance_at(
        scene, _integrator(), points, normals, spp=256, moments=True,
        flames=flames if flames_left_to_the_viewer else ())
    f = r * r
    wall = rho * radiance * f / (1 - rho * (1 - f))
    flame = 0.0 if flames_left_to_the_viewer else radiance
    cos3 = (1 - f) ** 1.5
    exact = 2 * math.pi / 3 * (wall * cos3 + flame * (1 - cos3))
    y = _flat_spectrum_factors()[1]
    m = moment[..., :3] @ np.linalg.inv(XYZ_TO_REC709)[1]                      # (N, 3): the Y channel's moment
    along = np.sum(m * normals, axis=1)
    across = np.linalg.norm(m - along[:, None] * normals, axis=1)
    # measured: within 0.3 % (flame left out) and 1 % (counted)
    assert along.mean() == pytest.approx(y * exact, rel=0.02), (along.mean(), y * exact)
    assert across.mean() < 0.1 * abs(along.mean())
    c0, c = linear_radiance(traced, moment, normals)
    # the linear model of the field: brighter along the normal where the flame is counted
    c_n = np.sum(c[..., 1] * normals, axis=1)
    assert (c_n.mean() > 0) == (not flames_left_to_the_viewer)


def test_the_linear_model_of_a_linear_field_is_itself():
    """A radiance ``L(w) = c0 + c . w`` over the hemisphere, integrated by quadrature (E and M),
    is given back by :func:`linear_radiance` to 1e-4."""
    from lightsim.view.bake import linear_radiance

    theta, phi = np.meshgrid((np.arange(400) + 0.5) * (np.pi / 2) / 400,
                             (np.arange(800) + 0.5) * 2 * np.pi / 800, indexing="ij")
    w = np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], -1)
    dw = np.sin(theta) * (np.pi / 2 / 400) * (2 * np.pi / 800)
    c0, c = 2.0, np.array([0.3, -0.5, 0.8])
    field = c0 + w @ c
    irradiance = np.sum(field * w[..., 2] * dw)
    moment = np.einsum("ab,abi->i", field * w[..., 2] * dw, w)
    got0, got = linear_radiance(np.array([[irradiance]]), moment[None, :, None],
                                np.array([[0.0, 0.0, 1.0]]))
    assert got0[0, 0] == pytest.approx(c0, rel=1e-4)
    np.testing.assert_allclose(got[0, :, 0], c, atol=1e-4)


def test_the_filter_keeps_a_ramp_and_does_not_cross_a_corner():
    """Irradiance rising linearly along a floor is kept inside it (a symmetric filter keeps a
    linear function); the wall beside it, another normal, is not mixed in, nor a shelf 5 cm
    above the floor; the floor's two halves, as two meshes, are filtered together."""
    from lightsim.view.bake import smooth_coplanar

    grid = np.stack(np.meshgrid(np.linspace(0, 2, 41), np.linspace(0, 2, 41)), -1).reshape(-1, 2)
    floor = np.column_stack([grid[:, 0], np.zeros(len(grid)), grid[:, 1]])
    wall = np.column_stack([np.zeros(len(grid)), grid[:, 0], grid[:, 1]])
    points = np.vstack([floor, wall])
    normals = np.vstack([np.tile([0, 1.0, 0], (len(grid), 1)), np.tile([1.0, 0, 0],
                                                                      (len(grid), 1))])
    shelf = floor[floor[:, 0] > 1.0] + [0.0, 0.05, 0.0]
    points = np.vstack([points, shelf])
    normals = np.vstack([normals, np.tile([0, 1.0, 0], (len(shelf), 1))])
    values = np.zeros((len(points), 4))
    values[: len(grid), 1] = 1.0 + floor[:, 0]              # the floor: a ramp
    values[len(grid): 2 * len(grid), 1] = 50.0              # the wall: far brighter
    values[2 * len(grid):, 1] = 20.0                        # the shelf
    smoothed = smooth_coplanar(points, normals, values, 0.1)
    inside = (floor[:, 0] > 0.3) & (floor[:, 0] < 1.7) & (floor[:, 2] > 0.3) & \
        (floor[:, 2] < 1.7)
    np.testing.assert_allclose(smoothed[: len(grid)][inside, 1], values[: len(grid)][inside, 1],
                               rtol=2e-3)   # points tied at the kernel's radius
    assert smoothed[: len(grid), 1].max() < 3.01
    np.testing.assert_allclose(smoothed[len(grid): 2 * len(grid), 1], 50.0)
    np.testing.assert_allclose(smoothed[2 * len(grid):, 1], 20.0)


def test_a_vertex_on_a_seam_starts_its_rays_inside_its_triangles():
    from lightsim.view.bake import inset_points

    vertices = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1.0]])
    faces = np.array([[0, 1, 2], [0, 2, 3]])
    inset = inset_points(vertices, faces, 0.01)
    np.testing.assert_allclose(np.linalg.norm(inset - vertices, axis=1), 0.01)
    assert np.all((inset[:, [0, 2]] > 0) & (inset[:, [0, 2]] < 1))     # off every edge
    np.testing.assert_allclose(inset[:, 1], 0.0)                        # in the plane


@pytest.mark.parametrize("source", ["candle/beeswax", "led/museum-spot-3000k"])
def test_the_rod_weights_give_the_scotopic_albedo(source):
    """``w . rgb`` against the scotopic albedo integrated over the reflectance Mitsuba itself
    gives the albedo (``srgb_model_eval``) under the light's spectrum: within 2 % of it (or
    0.005) for albedos the fit did not see."""
    import abacus

    from lightsim.mitsuba.film import vision_sensitivities
    from lightsim.mitsuba.spectra import WAVELENGTHS_NM, sd_to_array
    from lightsim.view.scotopic import rod_weights

    mi = _mi()
    spectrum = sd_to_array(abacus.get(source).spd)
    weights = rod_weights(spectrum)
    v_prime = vision_sensitivities()[0][3]
    rng = np.random.default_rng(11)
    for rgb in rng.random((12, 3)) * 0.9 + 0.05:
        coefficients = mi.srgb_model_fetch(mi.ScalarColor3f(*[float(c) for c in rgb]))
        reflectance = np.concatenate([
            np.array(mi.srgb_model_eval(mi.Array3f(*coefficients),
                                        mi.Spectrum(*[float(x) for x in group]))).ravel()
            for group in np.resize(WAVELENGTHS_NM, 472).reshape(-1, 4)])[:len(WAVELENGTHS_NM)]
        exact = np.trapezoid(reflectance * spectrum * v_prime, WAVELENGTHS_NM) / np.trapezoid(
            spectrum * v_prime, WAVELENGTHS_NM)
        assert weights @ rgb == pytest.approx(exact, rel=0.02, abs=0.005), rgb


def test_split_triangles_leave_no_t_junction_and_keep_the_area_and_winding():
    """A grid of triangles, one split in four: its neighbours are split too, so every edge of
    the result is shared by two triangles or lies on the border (a T-junction would leave an
    edge used once inside), the area is kept and every normal still points up."""
    import trimesh

    from lightsim.view.bake import split_faces

    u, v = np.meshgrid(np.arange(4.0), np.arange(4.0))
    grid = np.column_stack([u.ravel(), np.zeros(16), v.ravel()])
    faces = []
    for i in range(3):
        for j in range(3):
            a, b, c, d = 4 * i + j, 4 * i + j + 1, 4 * (i + 1) + j, 4 * (i + 1) + j + 1
            faces += [[a, c, b], [b, c, d]]
    faces = np.array(faces)
    new_faces, edges = split_faces(faces, len(grid), np.array([8]))
    vertices = np.vstack([grid, 0.5 * (grid[edges[:, 0]] + grid[edges[:, 1]])])
    before, after = trimesh.Trimesh(grid, faces), trimesh.Trimesh(vertices, new_faces,
                                                                 process=False)
    assert len(new_faces) > len(faces) + 3
    assert after.area == pytest.approx(before.area)
    assert np.all(after.face_normals[:, 1] > 0.99)
    once = trimesh.grouping.group_rows(np.sort(after.edges, axis=1), require_count=1)
    border = np.sort(after.edges, axis=1)[once]
    on_border = np.isin(vertices[border][..., 0], [0, 3]).all(axis=1) | \
        np.isin(vertices[border][..., 2], [0, 3]).all(axis=1)
    assert on_border.all()
