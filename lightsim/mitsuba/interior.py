"""A path tracer for interiors lit through openings: portals for the sky, the sun through them.

A room lit by daylight is seen through its windows. Mitsuba's ``path`` integrator samples the
whole sky and the whole sun at every vertex: from inside, nearly all those samples are blocked
by the walls, and the sun's light reaches most of the room only after it has struck the floor
through the window, a small patch found by chance. This integrator is ``path`` (unidirectional,
next-event estimation with multiple importance sampling, Russian roulette) plus two estimators
for daylight entering through rectangular *portals* (``UsdLux.PortalLight``):

* **sky through a portal**: at every vertex a point is drawn uniformly on a portal and the sky
  is evaluated in that direction, combined by the power heuristic with BSDF sampling of the
  rays that escape (the portal's solid-angle density is computed for each escaping ray);
* **sun through a portal**: a point ``w`` is drawn uniformly on a portal and the sun ray through
  it is followed into the room to the surface point ``y`` it lights. Parallel rays make
  ``y``'s density ``cos(theta_y) / (A cos(theta_w))``, so the light ``y`` reflects to a vertex
  ``x`` is estimated as ``f_x f_y G(x, y) E_sun A cos(theta_w)``: every vertex is connected to
  the sunlit patch (the sun's flux through the window), not to the sun. The sun is also
  sampled directly at every vertex. Where both estimators make the same path (x, then a
  sunlit y inside the room reached from x by BSDF sampling), they are combined by the power
  heuristic on the two densities of y seen from x: the patch's ``p_A(y) |x - y|^2 /
  cos(theta_y)`` and the BSDF's. Near the patch, where the connection's ``1 / |x - y|^2``
  makes fireflies (a wall beside the sunlit floor, the window's reveal), BSDF sampling takes
  over; far from it the connection does. At the camera's first hit, after a specular bounce and
  outside the room only the direct estimate exists, and counts whole.

Flames (spherical area lights: candles, lamps, torches) light a room mostly through the few
surfaces right next to them: the wax top under the flame, the wall behind a sconce, a floor under
a lamp. Those bright patches are small, and from across the room only BSDF sampling finds them,
by chance: the candlelit room's fireflies. The **flame patch** is the sunlit patch's
construction for flames (the s = 2 connection of bidirectional path tracing): a flame is picked
(with probability proportional to its flux), a point ``l`` uniformly on its sphere and an
emission direction by the cosine, the ray is followed to the first surface ``y``, and every
vertex ``x`` is connected to ``y``, with weight ``f_x f_y G(x, y) L_e pi A / p``. It is combined
with next-event estimation and BSDF sampling at ``y`` (the two ways path tracing makes the same
path ``x - y - l``) by the power heuristic on the three densities of the path, in the solid
angle at ``y`` where path tracing's own two live: the patch's is
``p cos(theta_y,l) |x - y|^2 / (pi A p_x cos(theta_y,x))``, with ``p_x`` the BSDF's density at
``x`` of the direction to ``y``. It reaches one bounce; light that bounces twice before it
leaves the flames' surroundings is still path tracing's.

The sun is the sky model's sun integrated over its disk (``E_sun``, W m^-2 nm^-1 normal to its
direction), treated as a directional source: its 0.53 deg penumbra is not resolved.
Perfectly specular (delta) surfaces do not relay the sunlit patch (nothing in a painted room
is a mirror); rooms are assumed closed but for their portals, and a point beyond any portal's
plane counts as outside.

Without portals and flames the integrator is Mitsuba's ``path`` with the same estimators and
roulette.

References
----------
Veach, E. and Guibas, L. J. (1995). Optimally combining sampling techniques for Monte Carlo
rendering. SIGGRAPH 95, 419-428. doi:10.1145/218380.218498
Pharr, M., Jakob, W. and Humphreys, G. (2023). Physically Based Rendering, 4th edition, section
12.5 (portal-guided environment lights). MIT Press. ISBN 9780262048026
Veach, E. and Guibas, L. J. (1994). Bidirectional estimators for light transport. Proceedings
of the Fifth Eurographics Workshop on Rendering, 145-167. doi:10.1007/978-3-642-87825-1_11
Bitterli, B., Novak, J. and Jarosz, W. (2015). Portal-masked environment map sampling. Computer
Graphics Forum, 34(4), 13-19. doi:10.1111/cgf.12674
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lightsim.mitsuba.variant import mitsuba as _mitsuba

# Imported after the variant (and libLLVM) is chosen; dr.syntax needs module-level names.
mi, _ = _mitsuba()
import drjit as dr  # noqa: E402

__all__ = ["Portal", "Daylight", "Flame", "scene_flames", "SUN_SAMPLING_WAVELENGTHS_NM", "ENVIRONMENT_TYPES", "sun_irradiance",
           "daylight_from_emitter", "assemble",
           "interior_integrator"]


@dataclass(frozen=True)
class Portal:
    """A rectangular opening: ``centre`` (3,) m, half-edge vectors ``half_u``, ``half_v`` (3,) m
    spanning it, ``outward`` (3,) unit normal pointing out of the room."""

    centre: tuple
    half_u: tuple
    half_v: tuple
    outward: tuple

    @property
    def area_m2(self) -> float:
        return float(4.0 * np.linalg.norm(np.cross(self.half_u, self.half_v)))


@dataclass
class Daylight:
    """What the integrator needs of the daylight: ``sky`` (a Mitsuba emitter object without the
    sun), ``sun_direction`` (3,) unit vector towards the sun (or None) and ``sun_irradiance``
    (a Mitsuba spectrum texture: W m^-2 nm^-1 on a plane normal to the sun)."""

    sky: object
    sun_direction: tuple | None = None
    sun_irradiance: object = None


SUN_SAMPLING_WAVELENGTHS_NM = np.arange(360.0, 831.0, 5.0)
"""Wavelengths at which the sun's disk is integrated (the sky model ends at 720 nm)."""


def sun_irradiance(sun_emitter, direction, half_width_rad: float = 0.006, n: int = 160):
    """(len(SUN_SAMPLING_WAVELENGTHS_NM),) W m^-2 nm^-1: a sun-only emitter's radiance
    integrated over a square of directions (gnomonic grid, ``n`` x ``n``) around ``direction``,
    on a plane normal to it. The half-width (0.34 deg) covers the 0.27 deg solar disk."""
    s = np.asarray(direction, float) / np.linalg.norm(direction)
    t1 = np.cross(s, [0.0, 0.0, 1.0] if abs(s[2]) < 0.9 else [1.0, 0.0, 0.0])
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(s, t1)
    step = 2 * half_width_rad / n
    a, b = np.meshgrid((np.arange(n) + 0.5) * step - half_width_rad,
                       (np.arange(n) + 0.5) * step - half_width_rad)
    dirs = s[None] + a.reshape(-1, 1) * t1 + b.reshape(-1, 1) * t2
    norm = np.linalg.norm(dirs, axis=1)
    dirs /= norm[:, None]
    # d(omega) = da db / (1 + a^2 + b^2)^(3/2); the plane normal to s sees cos = 1 / norm.
    weight = step * step / norm**3 / norm
    si = dr.zeros(mi.SurfaceInteraction3f, len(dirs))
    si.wi = mi.Vector3f(*(-dirs.T))
    values = []
    for group in np.array_split(SUN_SAMPLING_WAVELENGTHS_NM,
                                int(np.ceil(len(SUN_SAMPLING_WAVELENGTHS_NM) / 4))):
        lam = np.resize(group, 4)
        si.wavelengths = mi.Spectrum(*[float(x) for x in lam])
        radiance = np.array(sun_emitter.eval(si)).T  # (N, 4)
        values.extend((radiance * weight[:, None]).sum(axis=0)[:len(group)])
    return np.asarray(values)


def daylight_from_emitter(emitter: dict) -> Daylight:
    """Split an environment emitter dict for portal rendering: a ``sunsky`` becomes its sky
    (``sun_scale`` 0) and its sun (direction, integrated disk irradiance); any other environment
    (``envmap``, ``constant``) is the sky alone."""
    if emitter.get("type") != "sunsky":
        return Daylight(sky=mi.load_dict(emitter))
    sky = mi.load_dict({**emitter, "sun_scale": 0.0})
    sun = mi.load_dict({**emitter, "sky_scale": 0.0})
    direction = np.asarray(emitter["sun_direction"], float)
    direction /= np.linalg.norm(direction)
    values = sun_irradiance(sun, direction)
    texture = mi.load_dict({"type": "irregular",
                            "wavelengths": ", ".join(f"{w:g}" for w in SUN_SAMPLING_WAVELENGTHS_NM),
                            "values": ", ".join(f"{v:.8g}" for v in values)})
    return Daylight(sky=sky, sun_direction=tuple(direction), sun_irradiance=texture)


def _mis(a, b, c=0.0):
    """Power heuristic weight of the technique of density ``a`` among those of ``b`` (and ``c``)."""
    # As ratios: a flame patch density can reach 1e20, whose square is not a float32.
    b_a, c_a = b / a, c / a
    return dr.select(a > 0, dr.rcp(1.0 + b_a * b_a + c_a * c_a), 0.0)


@dataclass(frozen=True)
class Flame:
    """A spherical area light (a flame): ``index`` in ``scene.emitters()``, ``centre`` (3,) m,
    ``radius`` m, ``probability`` of being picked by the flame-patch technique."""

    index: int
    centre: tuple
    radius: float
    probability: float

    @property
    def area_m2(self) -> float:
        return 4.0 * np.pi * self.radius**2


def scene_flames(scene) -> list:
    """The :class:`Flame` s of a loaded Mitsuba scene: its area emitters on spheres, each picked
    with a probability proportional to its flux (radiance averaged over 400-700 nm, times area)."""
    found = []
    for index, emitter in enumerate(scene.emitters()):
        shape = emitter.get_shape()
        if shape is None or int(shape.shape_type()) != int(mi.ShapeType.Sphere):
            continue
        box = shape.bbox()
        centre = tuple(float(c) for c in box.center())
        radius = 0.5 * float(box.max.x - box.min.x)
        si = dr.zeros(mi.SurfaceInteraction3f, 1)
        si.n = mi.Vector3f(0, 0, 1)
        si.sh_frame = mi.Frame3f(si.n)
        si.wi = mi.Vector3f(0, 0, 1)
        power = 0.0
        for lam in (400.0, 475.0, 550.0, 625.0):
            si.wavelengths = mi.Spectrum(lam, lam + 25.0, lam + 50.0, lam + 75.0)
            power += float(np.mean(np.array(emitter.eval(si))))
        found.append((index, centre, radius, power * radius**2))
    total = sum(f[3] for f in found)
    if total <= 0:
        return []
    return [Flame(index, centre, radius, power / total)
            for index, centre, radius, power in found if power > 0]


def interior_integrator(max_depth: int = -1, rr_depth: int = 5, portals=(),
                        daylight: Daylight | None = None, sun_mis: bool = True,
                        flame_patch: bool = True, rr_threshold: float | None = None):
    """A Mitsuba integrator object (current variant, JIT variants only).

    Parameters
    ----------
    max_depth : int
        Longest path (-1: unbounded, ended by Russian roulette).
    rr_depth : int
        Depth from which Russian roulette may end paths.
    rr_threshold : float, optional
        None: Mitsuba's roulette (survival = throughput, at most 0.95, from ``rr_depth`` on).
        A value t: a path survives with probability throughput / t once its throughput has
        fallen below t, so that survivors carry t and no path is boosted past it.
    portals : sequence of Portal
        The room's openings; with none the daylight (if any) must be in the scene itself.
    daylight : Daylight, optional
        Sky and sun seen through the portals (kept out of the Mitsuba scene).
    sun_mis : bool
        Combine the sunlit-patch connection with direct sun at BSDF-sampled vertices (False:
        the connection alone inside the room, as before; for benchmarks).
    flame_patch : bool
        Connect every vertex to the surface first struck by light from a flame (a spherical
        area light), combined with next-event estimation and BSDF sampling (False: path
        tracing's two techniques only; for benchmarks).
    """
    portals = list(portals)
    if portals and daylight is None:
        raise ValueError("portals need the daylight they let in")

    class Interior(mi.SamplingIntegrator):
        def __init__(self, props):
            super().__init__(props)
            self.max_depth = max_depth if max_depth >= 0 else 2**31 - 1
            self.rr_depth = rr_depth
            # survival = min(throughput * rr_scale, rr_cap)
            self.rr_scale, self.rr_cap = (1.0, 0.95) if rr_threshold is None else (
                1.0 / rr_threshold, 1.0)
            self.sun_mis = sun_mis
            self.flame_patch = flame_patch
            self.flames, self.flames_of = [], None
            self.n_portals = len(portals)
            if portals:
                self.p_centre = [mi.ScalarPoint3f(*p.centre) for p in portals]
                self.p_u = [mi.ScalarVector3f(*p.half_u) for p in portals]
                self.p_v = [mi.ScalarVector3f(*p.half_v) for p in portals]
                self.p_n = [mi.ScalarVector3f(*p.outward) for p in portals]
                self.p_area = [p.area_m2 for p in portals]
                self.sky = daylight.sky
                self.sun = daylight.sun_direction is not None
                if self.sun:
                    self.sun_dir = mi.ScalarVector3f(*daylight.sun_direction)
                    self.sun_e = daylight.sun_irradiance

        # -- portal geometry ------------------------------------------------------------
        def _outside(self, p):
            """Bool: p lies beyond some portal's plane (outside the room)."""
            out = mi.Bool(False)
            for k in range(self.n_portals):
                out |= dr.dot(p - self.p_centre[k], self.p_n[k]) > 1e-4
            return out

        def _pick(self, u):
            """Portal index k (uniform) and a point on it from u (2D)."""
            k = mi.UInt32(dr.minimum(u.x * self.n_portals, self.n_portals - 1))
            ux = u.x * self.n_portals - mi.Float(k)
            centre = dr.zeros(mi.Point3f)
            eu, ev, n = dr.zeros(mi.Vector3f), dr.zeros(mi.Vector3f), dr.zeros(mi.Vector3f)
            area = mi.Float(0.0)
            for j in range(self.n_portals):
                sel = k == j
                centre = dr.select(sel, self.p_centre[j], centre)
                eu = dr.select(sel, self.p_u[j], eu)
                ev = dr.select(sel, self.p_v[j], ev)
                n = dr.select(sel, self.p_n[j], n)
                area = dr.select(sel, self.p_area[j], area)
            w = centre + (2.0 * ux - 1.0) * eu + (2.0 * u.y - 1.0) * ev
            return w, n, area

        def _crossing(self, k, o, d, active):
            """(hit, distance, cos): the ray o + t d crosses portal k at t > 0, outward."""
            n = self.p_n[k]
            cos_w = dr.dot(d, n)
            t = dr.dot(self.p_centre[k] - o, n) / dr.select(cos_w > 1e-6, cos_w, 1.0)
            q = o + t * d - self.p_centre[k]
            a = dr.dot(q, self.p_u[k]) / dr.squared_norm(self.p_u[k])
            b = dr.dot(q, self.p_v[k]) / dr.squared_norm(self.p_v[k])
            hit = active & (cos_w > 1e-6) & (t > 0) & (dr.abs(a) <= 1) & (dr.abs(b) <= 1)
            return hit, t, dr.maximum(cos_w, 1e-6)

        def _portal_pdf(self, o, d, inside):
            """Solid-angle density of portal sampling from o towards d (averaged over portals)."""
            pdf = mi.Float(0.0)
            for k in range(self.n_portals):
                hit, t, cos_w = self._crossing(k, o, d, inside)
                pdf += dr.select(hit, t * t / (self.p_area[k] * cos_w), 0.0)
            return pdf / self.n_portals

        def _patch_density(self, y, n_y, active):
            """Area density at y of the sunlit-patch technique (0 where no portal lets the sun
            in): cos(theta_y) / (A cos(theta_w)), averaged over the portal pick."""
            density = mi.Float(0.0)
            for k in range(self.n_portals):
                hit, _, cos_w = self._crossing(k, y, self.sun_dir, active)
                density += dr.select(hit, 1.0 / (self.p_area[k] * cos_w), 0.0)
            return density * dr.abs(dr.dot(n_y, self.sun_dir)) / self.n_portals

        def _sky_eval(self, d, wavelengths, active):
            si = dr.zeros(mi.SurfaceInteraction3f)
            si.wi = -d
            si.wavelengths = wavelengths
            return dr.select(active, self.sky.eval(si, active), 0.0)

        # -- flames ---------------------------------------------------------------------
        def _take_flames(self, scene):
            """The scene's flames, found once per scene (every pass traces ``sample`` again);
            True if there are any."""
            if self.flames_of is not scene:
                self.flames = scene_flames(scene) if self.flame_patch else []
                if self.flames:
                    self.flame_ptrs = dr.gather(mi.EmitterPtr, scene.emitters_dr(),
                                                mi.UInt32([f.index for f in self.flames]))
                self.flames_of = scene
            return len(self.flames) > 0

        def _pick_flame(self, u):
            """(emitter, centre, radius, probability) of the flame that u (1D) picks."""
            k = mi.UInt32(0)
            cumulative = 0.0
            for flame in self.flames[:-1]:
                cumulative += flame.probability
                k += dr.select(u >= cumulative, 1, 0)
            centre, radius, probability = dr.zeros(mi.Point3f), mi.Float(0.0), mi.Float(0.0)
            for j, flame in enumerate(self.flames):
                sel = k == j
                centre = dr.select(sel, mi.ScalarPoint3f(*flame.centre), centre)
                radius = dr.select(sel, flame.radius, radius)
                probability = dr.select(sel, flame.probability, probability)
            return dr.gather(mi.EmitterPtr, self.flame_ptrs, k), centre, radius, probability

        def _flame_coefficient(self, l):
            """p / (pi A) of the flame whose surface holds l (0 off every flame): the flame
            patch's density of (l, y) is this times cos(theta_l) cos(theta_y,l) / |y - l|^2."""
            value = mi.Float(0.0)
            for flame in self.flames:
                gap = dr.norm(l - mi.ScalarPoint3f(*flame.centre)) - flame.radius
                value = dr.select(dr.abs(gap) < 1e-3 * flame.radius + 1e-6,
                                  flame.probability / (np.pi * flame.area_m2), value)
            return value

        def _flame_density(self, l, y, n_y, to_l, x, pdf_x, live):
            """The flame patch's density of the path x -> y -> l, in the solid angle at y that
            next-event estimation and BSDF sampling at y use (their common factor, y's area
            density from x, divided out); 0 where ``live`` is false."""
            back = x - y
            dist2 = dr.squared_norm(back)
            cos_y_x = dr.abs(dr.dot(n_y, back)) * dr.rsqrt(dr.maximum(dist2, 1e-20))
            cos_y_l = dr.abs(dr.dot(n_y, to_l))
            q = self._flame_coefficient(l) * cos_y_l * dist2 / dr.maximum(pdf_x * cos_y_x, 1e-20)
            return dr.select(live, q, 0.0)

        def _flame_patch(self, scene, sampler, si, bsdf, ctx, beta, smooth, depth, wavelengths):
            """Light from a flame's first surface y, connected to this vertex x (three segments,
            x - y - l), weighted against next-event estimation and BSDF sampling at y."""
            emitter, centre, radius, probability = self._pick_flame(sampler.next_1d())
            n_l = mi.warp.square_to_uniform_sphere(sampler.next_2d())
            frame = mi.Frame3f(n_l)
            omega = frame.to_world(mi.warp.square_to_cosine_hemisphere(sampler.next_2d()))
            l = centre + radius * n_l
            ok = smooth & (depth + 2 < self.max_depth)
            si_y = scene.ray_intersect(mi.Ray3f(l + 1e-4 * radius * n_l, omega, 0.0,
                                                wavelengths), ok)
            ok &= si_y.is_valid()
            bsdf_y = si_y.bsdf()
            ok &= mi.has_flag(bsdf_y.flags(), mi.BSDFFlags.Smooth)
            to_y = si_y.p - si.p
            dist2 = dr.squared_norm(to_y)
            d = to_y * dr.rsqrt(dr.maximum(dist2, 1e-20))
            cos_y_x = dr.abs(dr.dot(si_y.n, d))
            cos_y_l = dr.abs(dr.dot(si_y.n, omega))
            ok &= (dist2 > 1e-8) & (cos_y_l > 1e-6) & (cos_y_x > 1e-6)
            ok &= ~scene.ray_test(si.spawn_ray_to(si_y.p), ok)
            f_x, pdf_x = bsdf.eval_pdf(ctx, si, si.to_local(d), ok)
            si_y.wi = si_y.to_local(-d)
            f_y, pdf_y = bsdf_y.eval_pdf(ctx, si_y, si_y.to_local(-omega), ok)
            e_si = dr.zeros(mi.SurfaceInteraction3f)
            e_si.p, e_si.n, e_si.sh_frame = l, n_l, frame
            e_si.wi = frame.to_local(omega)
            e_si.wavelengths = wavelengths
            emitted = emitter.eval(e_si, ok)
            # Mitsuba's densities of the same path: BSDF sampling at y, next-event estimation.
            ds = dr.zeros(mi.DirectionSample3f)
            ds.p, ds.n, ds.d, ds.dist, ds.emitter = l, n_l, -omega, si_y.t, emitter
            pdf_nee = scene.pdf_emitter_direction(si_y, ds, ok)
            q = self._flame_density(l, si_y.p, si_y.n, -omega, si.p, pdf_x, ok)
            # Le cos(theta_l) / (p (1 / A) cos(theta_l) / pi), y's cos(theta_y,l) / |y - l|^2
            # cancelled against its density, f_y's cosine included.
            flux = emitted * (np.pi * 4.0 * np.pi) * radius * radius / probability
            value = f_x * f_y * flux * cos_y_x / (dist2 * cos_y_l)
            return dr.select(ok, beta * _mis(q, pdf_y, pdf_nee) * value, 0.0)

        # -- the estimator --------------------------------------------------------------
        @dr.syntax
        def sample(self, scene, sampler, ray, medium=None, active=True):
            ctx = mi.BSDFContext()
            ray = mi.Ray3f(ray)
            depth = mi.UInt32(0)
            L = mi.Spectrum(0.0)
            beta = mi.Spectrum(1.0)
            eta = mi.Float(1.0)
            active = mi.Bool(active)
            prev_si = dr.zeros(mi.SurfaceInteraction3f)
            prev_pdf = mi.Float(1.0)
            prev_delta = mi.Bool(True)
            prev_inside = mi.Bool(False)
            has_emitters = len(scene.emitters()) > 0
            n_portals = self.n_portals
            has_flames = self._take_flames(scene)
            # The vertex before the previous one (x of a flame-patch path x - y - l).
            prev2_p = dr.zeros(mi.Point3f)
            prev2_pdf = mi.Float(1.0)
            prev2_delta = mi.Bool(True)
            while dr.hint(active, max_iterations=-1, label="lightsim interior"):
                si = scene.ray_intersect(ray, ray_flags=mi.RayFlags.All, coherent=depth == 0)
                # Emission hit by the ray (area lights; the environment without portals).
                if dr.hint(has_emitters, mode="scalar"):
                    ds = mi.DirectionSample3f(scene, si=si, ref=prev_si)
                    em_pdf = scene.pdf_emitter_direction(prev_si, ds, ~prev_delta)
                    flame_pdf = mi.Float(0.0)
                    if dr.hint(has_flames, mode="scalar"):
                        flame_pdf = self._flame_density(si.p, prev_si.p, prev_si.n, ray.d,
                                                        prev2_p, prev2_pdf,
                                                        (depth >= 2) & ~prev_delta & ~prev2_delta)
                    weight = dr.select(prev_delta, 1.0, _mis(prev_pdf, em_pdf, flame_pdf))
                    L += beta * weight * ds.emitter.eval(si, active)
                if dr.hint(n_portals > 0, mode="scalar"):
                    escaped = active & ~si.is_valid()
                    sky_pdf = self._portal_pdf(prev_si.p, ray.d, prev_inside & ~prev_delta)
                    weight = dr.select(prev_delta, 1.0, _mis(prev_pdf, sky_pdf))
                    L += beta * weight * self._sky_eval(ray.d, ray.wavelengths, escaped)
                # Mitsuba's convention: max_depth 1 sees emitters, 2 adds direct light, ...
                active &= si.is_valid() & (depth + 1 < self.max_depth)
                bsdf = si.bsdf(ray)
                smooth = active & mi.has_flag(bsdf.flags(), mi.BSDFFlags.Smooth)
                # Next-event estimation of the scene's emitters.
                if dr.hint(has_emitters, mode="scalar"):
                    ds, em_weight = scene.sample_emitter_direction(si, sampler.next_2d(), True,
                                                                   smooth)
                    use = smooth & (ds.pdf != 0.0)
                    value, pdf = bsdf.eval_pdf(ctx, si, si.to_local(ds.d), use)
                    flame_pdf = mi.Float(0.0)
                    if dr.hint(has_flames, mode="scalar"):
                        flame_pdf = self._flame_density(ds.p, si.p, si.n, ds.d, prev_si.p,
                                                        prev_pdf, use & (depth > 0) & ~prev_delta)
                        L += self._flame_patch(scene, sampler, si, bsdf, ctx, beta, smooth,
                                               depth, ray.wavelengths)
                    weight = dr.select(ds.delta, 1.0, _mis(ds.pdf, pdf, flame_pdf))
                    L += dr.select(use, beta * weight * value * em_weight, 0.0)
                if dr.hint(n_portals > 0, mode="scalar"):
                    inside = ~self._outside(si.p)
                    # Sky through a portal.
                    w, n, area = self._pick(sampler.next_2d())
                    to_w = w - si.p
                    dist2 = dr.squared_norm(to_w)
                    d = to_w * dr.rsqrt(dr.maximum(dist2, 1e-12))
                    cos_w = dr.dot(d, n)
                    use = smooth & inside & (cos_w > 1e-6)
                    shadow = si.spawn_ray(d)
                    use &= ~scene.ray_test(shadow, use)
                    value, pdf = bsdf.eval_pdf(ctx, si, si.to_local(d), use)
                    sky = self._sky_eval(d, ray.wavelengths, use)
                    # pdf of this direction under portal sampling, every portal counted.
                    pdf_all = self._portal_pdf(si.p, d, use)
                    L += dr.select(use, beta * _mis(pdf_all, pdf) * value * sky
                                   / dr.maximum(pdf_all, 1e-20), 0.0)
                    if dr.hint(self.sun, mode="scalar"):
                        L += self._sun(scene, sampler, si, bsdf, ctx, beta, smooth, inside,
                                       depth, ray.wavelengths, prev_si, prev_pdf, prev_delta)
                    prev_inside = inside
                # Continue the path.
                sample, bsdf_weight = bsdf.sample(ctx, si, sampler.next_1d(), sampler.next_2d(),
                                                  active)
                prev2_p = prev_si.p
                prev2_pdf = prev_pdf
                prev2_delta = prev_delta
                prev_si = dr.detach(si, True)
                prev_pdf = sample.pdf
                prev_delta = mi.has_flag(sample.sampled_type, mi.BSDFFlags.Delta)
                ray = si.spawn_ray(si.to_world(sample.wo))
                eta *= sample.eta
                beta *= bsdf_weight
                beta_max = dr.max(mi.unpolarized_spectrum(beta))
                active &= beta_max != 0
                rr_prob = dr.minimum(beta_max * eta * eta * self.rr_scale, self.rr_cap)
                roulette = (depth >= self.rr_depth) & (rr_prob < 1.0)
                beta[roulette] *= dr.rcp(rr_prob)
                active &= ~roulette | (sampler.next_1d() < rr_prob)
                depth += 1
            return L, mi.Bool(True), []

        def _sun(self, scene, sampler, si, bsdf, ctx, beta, smooth, inside, depth, wavelengths,
                 prev_si, prev_pdf, prev_delta):
            """Direct sun, and the sunlit patch, combined where both reach the same path."""
            sun = self.sun_dir
            e_si = dr.zeros(mi.SurfaceInteraction3f)
            e_si.wavelengths = wavelengths
            e_sun = dr.select(smooth, self.sun_e.eval(e_si, smooth), 0.0)
            # (a) direct sun at this vertex y; the patch could have made it from the previous
            # vertex x when x is not specular and y is inside.
            direct = smooth & ~scene.ray_test(si.spawn_ray(sun), smooth)
            value = bsdf.eval(ctx, si, si.to_local(sun), direct)
            both = direct & (depth > 0) & inside & ~prev_delta
            if dr.hint(self.sun_mis, mode="scalar"):
                back = prev_si.p - si.p
                cos_y = dr.abs(dr.dot(si.n, dr.normalize(back)))
                p_patch = self._patch_density(si.p, si.n, both) * dr.squared_norm(back) \
                    / dr.maximum(cos_y, 1e-6)
                weight = dr.select(both, _mis(prev_pdf, p_patch), 1.0)
            else:
                direct &= ~both
                weight = mi.Float(1.0)
            contribution = dr.select(direct, beta * weight * value * e_sun, 0.0)
            # (b) the sunlit point y behind a portal point w, connected to x (two segments).
            w, n, area = self._pick(sampler.next_2d())
            cos_w = dr.dot(sun, n)
            ok = smooth & (cos_w > 1e-6) & (depth + 2 < self.max_depth)
            ok &= ~scene.ray_test(mi.Ray3f(w + 1e-4 * n, sun), ok)
            si_y = scene.ray_intersect(mi.Ray3f(w, -sun, 0.0, wavelengths), ok)
            ok &= si_y.is_valid() & ~self._outside(si_y.p)
            to_y = si_y.p - si.p
            dist2 = dr.squared_norm(to_y)
            d = to_y * dr.rsqrt(dr.maximum(dist2, 1e-12))
            cos_y_out = dr.abs(dr.dot(si_y.n, d))
            cos_y_sun = dr.abs(dr.dot(si_y.n, sun))
            ok &= (dist2 > 1e-8) & (cos_y_sun > 1e-6)
            ok &= ~scene.ray_test(si.spawn_ray_to(si_y.p), ok)
            f_x, p_bsdf = bsdf.eval_pdf(ctx, si, si.to_local(d), ok)
            bsdf_y = si_y.bsdf()
            si_y.wi = si_y.to_local(-d)
            f_y = bsdf_y.eval(ctx, si_y, si_y.to_local(sun), ok)
            geometry = cos_y_out / dr.maximum(dist2, 1e-12) * area * cos_w * self.n_portals
            weight = mi.Float(1.0)
            if dr.hint(self.sun_mis, mode="scalar"):
                p_patch = self._patch_density(si_y.p, si_y.n, ok) * dist2 \
                    / dr.maximum(cos_y_out, 1e-6)
                weight = _mis(p_patch, p_bsdf)
            contribution += dr.select(
                ok, beta * weight * f_x * f_y * e_sun * geometry / dr.maximum(cos_y_sun, 1e-6),
                0.0)
            return contribution

        def aov_names(self):
            return []

        def to_string(self):
            patch = ", flame patch" if self.flame_patch else ""
            roulette = ("Mitsuba roulette" if rr_threshold is None
                        else f"roulette below throughput {rr_threshold:g}")
            return f"lightsim interior ({self.n_portals} portals{patch}, {roulette})"

    return Interior(mi.Properties())


ENVIRONMENT_TYPES = ("sunsky", "envmap", "constant")
"""Mitsuba emitter types that are environments (what a portal lets in)."""


def assemble(scene: dict, portals=(), max_depth: int = -1, rr_depth: int = 5,
             rr_threshold: float | None = 0.05):
    """(Mitsuba scene dict, integrator object or None) for a translated scene.

    On a JIT variant every scene gets :func:`interior_integrator` with the roulette of
    ``rr_threshold``; a scene with portals and an environment has the environment taken out
    of the scene and handed to it. On the scalar variants the scene gets Mitsuba's ``path``
    integrator with the same depth and Mitsuba's roulette, and the integrator returned is
    None.
    """
    from lightsim.mitsuba.variant import mitsuba as choose

    _, choice = choose()
    scene = dict(scene)
    environments = [k for k, v in scene.items()
                    if isinstance(v, dict) and v.get("type") in ENVIRONMENT_TYPES]
    if choice.variant.startswith(("llvm_", "cuda_")):
        if portals and environments:
            if len(environments) > 1:
                raise ValueError("portals with more than one environment light are not "
                                 "supported")
            daylight = daylight_from_emitter(scene.pop(environments[0]))
            return scene, interior_integrator(max_depth, rr_depth, portals, daylight,
                                              rr_threshold=rr_threshold)
        return scene, interior_integrator(max_depth, rr_depth, rr_threshold=rr_threshold)
    scene["integrator"] = {"type": "path", "max_depth": int(max_depth),
                           "rr_depth": int(rr_depth)}
    return scene, None
