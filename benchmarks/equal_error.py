"""Equal error against Radiance: CPU time to 1 % pixel RMS, and the bias of the mean, on closed
forms.

Cases (``CASES``):

* an integrating sphere of radius 1 m, Lambertian albedo 0.5 and 0.8, lit by a 100 cd point
  source at its centre, whose wall luminance is ``rho I / (pi R^2 (1 - rho))`` (127.32 cd/m^2
  at 0.8) everywhere; each renderer sees the same 64 x 64 patch of wall from inside (a 40 deg
  view looking away from the source), and the pixel RMS is taken against the closed form;
* a closed cubic room (4 m, albedo 0.5 and 0.8, the same source at its centre) seen from the
  centre through one face (90 deg): the luminance varies over the face, so the pixel error is
  the spread of two independent estimates of each pixel (``(a - b) / sqrt(2)``), and the bias
  is the image mean against the closed-form area mean ``rho 4 pi I / (pi A (1 - rho))``, A the
  room's surface (a pinhole's image of a facing plane is linear in its coordinates, so the
  box-filtered image mean is the area mean of the face; all faces are alike).

For each, the CPU time (user + system, this process or Radiance's) and ``time to 1 %`` = time x
(RMS / 1 %)^2 (Monte Carlo error falls as 1/sqrt(time)) are reported for:

* lightsim (``render_channels``, XYZ only, unbounded paths: the interior integrator) with its
  threshold roulette (a path plays only once its throughput is below 0.05, the default, or
  0.01), and with Mitsuba's rule (survival = throughput) from depths 5 and 64;
* Radiance's ``rtrace`` (from the ``pyradiance`` wheel) in Monte Carlo mode: no ambient cache
  (``-aa 0``), ``-lr 0`` (no recursion cap), ``-lw 1e-5``, ``-ab`` 12 (rho 0.5) or 40 (0.8),
  over a sweep of ambient divisions ``-ad``, of which the fastest to 1 % is kept.

The bias of the mean is the image mean against the closed form (its own standard error is
RMS / 64). The camerino views, against a converged render of their own and a Radiance
model of the room, are not here yet.

Run: ``.venv/bin/python benchmarks/equal_error.py`` (needs ``pip install pyradiance``).
"""

from __future__ import annotations

import math
import resource
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

RADIUS_M, INTENSITY_CD = 1.0, 100.0
PIXELS = 64
FOV_DEG = 40.0
CAMERA = (0.0, 0.0, -0.3)
ROOM_M = 4.0
CASES = {"sphere rho 0.5": ("sphere", 0.5), "sphere rho 0.8": ("sphere", 0.8),
         "cube room rho 0.5": ("room", 0.5), "cube room rho 0.8": ("room", 0.8)}
RADIANCE_AB = {0.5: 12, 0.8: 40}


def closed_form(kind: str, rho: float) -> float:
    """The sphere's wall luminance, or the room's area-mean luminance (cd/m^2)."""
    if kind == "sphere":
        return rho * INTENSITY_CD / (math.pi * RADIUS_M**2 * (1 - rho))
    area = 6 * ROOM_M**2
    return rho * 4 * math.pi * INTENSITY_CD / (math.pi * area * (1 - rho))


def _fov(kind: str) -> float:
    return FOV_DEG if kind == "sphere" else 90.0


def _camera(kind: str):
    return CAMERA if kind == "sphere" else (0.0, 0.0, 0.0)


def _cpu_seconds(who) -> float:
    usage = resource.getrusage(who)
    return usage.ru_utime + usage.ru_stime


def _stage(folder: Path, kind: str, rho: float) -> Path:
    from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdShade

    path = folder / f"{kind}_{rho}.usda"
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    UsdGeom.SetStageUpAxis(stage, "Y")
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/World").GetPrim())
    material = UsdShade.Material.Define(stage, "/World/Looks/Matte")
    shader = UsdShade.Shader.Define(stage, "/World/Looks/Matte/Surface")
    shader.CreateIdAttr("UsdPreviewSurface")
    shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set((rho,) * 3)
    shader.CreateInput("ior", Sdf.ValueTypeNames.Float).Set(1.0)
    material.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
    if kind == "sphere":
        shell = UsdGeom.Sphere.Define(stage, "/World/Shell")
        shell.CreateRadiusAttr(RADIUS_M)
    else:
        shell = UsdGeom.Mesh.Define(stage, "/World/Shell")
        h = ROOM_M / 2
        shell.CreatePointsAttr([(x, y, z) for x in (-h, h) for y in (-h, h) for z in (-h, h)])
        faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4),
                 (1, 5, 7, 3)]
        shell.CreateFaceVertexCountsAttr([4] * 6)
        shell.CreateFaceVertexIndicesAttr([i for face in faces for i in face])
        shell.CreateSubdivisionSchemeAttr("none")
    UsdShade.MaterialBindingAPI.Apply(shell.GetPrim()).Bind(material)
    light = UsdLux.SphereLight.Define(stage, "/World/Point")
    light.CreateRadiusAttr(0.01)
    light.CreateIntensityAttr(INTENSITY_CD / (math.pi * 0.01**2))
    light.CreateTreatAsPointAttr(True)
    camera = UsdGeom.Camera.Define(stage, "/World/Camera")
    aperture = 36.0
    camera.CreateHorizontalApertureAttr(aperture)
    camera.CreateVerticalApertureAttr(aperture)
    camera.CreateFocalLengthAttr(aperture / 2 / math.tan(math.radians(_fov(kind) / 2)))
    camera.CreateClippingRangeAttr(Gf.Vec2f(0.001, 100.0))
    UsdGeom.XformCommonAPI(camera).SetTranslate(_camera(kind))  # looks down -Z
    stage.Save()
    return path


LIGHTSIM_ROULETTES = {"threshold 0.05 (default)": (5, 0.05),
                      "threshold 0.01": (5, 0.01),
                      "Mitsuba's, from depth 5": (5, None),
                      "Mitsuba's, from depth 64": (64, None)}
"""Label: (rr_depth, rr_threshold) of the lightsim rows."""


def lightsim_case(folder: Path, kind: str, rho: float, roulette: str, spp: int) -> dict:
    from lightsim.render import RenderSettings, render_channels

    rr_depth, rr_threshold = LIGHTSIM_ROULETTES[roulette]
    path = _stage(folder, kind, rho)
    render_channels(path, settings=RenderSettings(spp=1, pass_spp=1, resolution=(8, 8),
                                                  rr_depth=rr_depth, rr_threshold=rr_threshold,
                                                  rfilter="box"),
                    vision=False)  # kernels compiled, not timed
    images, cpu, wall = [], 0.0, 0.0
    for seed in (0, 1):
        settings = RenderSettings(spp=spp, pass_spp=spp, resolution=(PIXELS, PIXELS),
                                  rr_depth=rr_depth, rr_threshold=rr_threshold, rfilter="box",
                                  seed=seed)
        t0, w0 = _cpu_seconds(resource.RUSAGE_SELF), time.perf_counter()
        images.append(render_channels(path, settings=settings, vision=False)[0][..., 1])
        cpu += _cpu_seconds(resource.RUSAGE_SELF) - t0
        wall += time.perf_counter() - w0
    return _scored(kind, images, rho, cpu / 2, wall / 2,
                   f"lightsim, roulette {roulette}, {spp} spp")


def _view_rays(kind: str) -> np.ndarray:
    """(PIXELS^2, 6) origin and direction of a pinhole looking down -Z, one ray per pixel
    centre, rows from the top. In the room the rays start 2 cm out, clear of the source's
    1 cm sphere (the same lines as the pinhole's)."""
    half = math.tan(math.radians(_fov(kind) / 2))
    centres = (np.arange(PIXELS) + 0.5) / PIXELS * 2 - 1
    x, y = np.meshgrid(centres * half, -centres * half)
    d = np.stack([x, y, -np.ones_like(x)], axis=-1).reshape(-1, 3)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    o = np.array(_camera(kind)) + (0.0 if kind == "sphere" else 0.02) * d
    return np.hstack([o, d]).astype(np.float64)


def _radiance_scene(kind: str, rho: float, source: float, r: float) -> str:
    wall = f"void plastic wall\n0\n0\n5 {rho} {rho} {rho} 0 0\n\n"
    light = (f"void light bulb\n0\n0\n3 {source} {source} {source}\n\n"
             f"bulb sphere source\n0\n0\n4 0 0 0 {r}\n")
    if kind == "sphere":
        return wall + f"wall sphere shell\n0\n0\n4 0 0 0 {RADIUS_M}\n\n" + light
    h = ROOM_M / 2
    faces = []
    for axis in range(3):
        for sign in (-1, 1):
            corners = []
            for u, v in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                point = [0.0, 0.0, 0.0]
                point[axis] = sign * h
                point[(axis + 1) % 3], point[(axis + 2) % 3] = u * h, v * h
                corners.append(point)
            faces.append(f"wall polygon face{axis}{sign}\n0\n0\n12 " + " ".join(
                f"{c:g}" for corner in corners for c in corner) + "\n\n")
    return wall + "".join(faces) + light


def radiance_case(folder: Path, kind: str, rho: float, ad: int) -> dict:
    import pyradiance

    bin_dir = Path(pyradiance.__file__).parent / "bin"
    r = 0.01
    source = INTENSITY_CD / (179.0 * math.pi * r * r)  # Radiance radiance of the source
    scene = folder / f"{kind}_{rho}.rad"
    scene.write_text(_radiance_scene(kind, rho, source, r))
    octree = folder / f"{kind}_{rho}.oct"
    with open(octree, "wb") as handle:
        subprocess.run([str(bin_dir / "oconv"), str(scene)], stdout=handle, check=True)
    rays = np.vstack([_view_rays(kind)] * 2)  # two independent estimates of every pixel
    command = [str(bin_dir / "rtrace"), "-h", "-ff", "-ab", str(RADIANCE_AB[rho]), "-aa", "0",
               "-ad", str(ad), "-as", "0", "-lr", "0", "-lw", "1e-5", str(octree)]
    t0, w0 = _cpu_seconds(resource.RUSAGE_CHILDREN), time.perf_counter()
    result = subprocess.run(command, input=rays.astype(np.float32).tobytes(),
                            capture_output=True, check=True)
    seconds = _cpu_seconds(resource.RUSAGE_CHILDREN) - t0
    rgb = np.frombuffer(result.stdout, dtype=np.float32).reshape(2, PIXELS, PIXELS, 3)
    luminance = 179.0 * (0.265 * rgb[..., 0] + 0.670 * rgb[..., 1] + 0.065 * rgb[..., 2])
    return _scored(kind, list(luminance), rho, seconds / 2, (time.perf_counter() - w0) / 2,
                   f"Radiance rtrace -ab {RADIANCE_AB[rho]} -ad {ad}")


def _scored(kind, images, rho, cpu_s, wall_s, label) -> dict:
    """Error of one estimate (of the two in ``images``) and bias of their mean."""
    exact = closed_form(kind, rho)
    a, b = (np.asarray(image, np.float64) for image in images)
    if kind == "sphere":
        rms = float(np.sqrt(np.mean((a - exact) ** 2)) / exact)
    else:
        rms = float(np.sqrt(np.mean((a - b) ** 2) / 2) / np.mean(a))
    mean = 0.5 * (a.mean() + b.mean())
    return {"label": label, "cpu_s": cpu_s, "wall_s": wall_s, "rms": rms,
            "bias": float(mean / exact - 1), "to_1pct_s": cpu_s * (rms / 0.01) ** 2}


def main():
    print("case | renderer | CPU s | wall s | pixel RMS | bias of the mean | CPU s to 1 % RMS")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for name, (kind, rho) in CASES.items():
            rows = [lightsim_case(folder, kind, rho, roulette, 256)
                    for roulette in LIGHTSIM_ROULETTES]
            radiance = [radiance_case(folder, kind, rho, ad) for ad in (64, 256, 1024)]
            rows.append(min(radiance, key=lambda row: row["to_1pct_s"]))
            for row in rows:
                print(f"{name} | {row['label']} | {row['cpu_s']:.2f} | {row['wall_s']:.2f} | "
                      f"{100 * row['rms']:.2f} % | {100 * row['bias']:+.3f} % | "
                      f"{row['to_1pct_s']:.2f}")
            radiance_s = rows[-1]["to_1pct_s"]
            print(f"{name}: lightsim / Radiance CPU time to 1 %: " + ", ".join(
                f"{roulette} {row['to_1pct_s'] / radiance_s:.2f}x"
                for roulette, row in zip(LIGHTSIM_ROULETTES, rows))
                + " (Radiance sweep: " + ", ".join(
                    f"-ad {r['label'].split()[-1]} {r['to_1pct_s']:.2f} s" for r in radiance)
                + ")")
    print(f"peak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")


if __name__ == "__main__":
    main()
