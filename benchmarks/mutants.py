"""Mutation testing of the physics: small deliberate errors the test suite must catch.

Each mutant of ``MUTANTS`` replaces one exact piece of source (a constant, a sign, an exponent,
an off-by-one in a frequency grid, a dropped weight) in a copy of the working tree, runs the
tests of that area there (``python -m pytest -x``, the copy first on ``sys.path``) and counts
the mutant *caught* if they fail. The survivors are printed: each is a physics error the suite
would let through.

Run: ``.venv/bin/python benchmarks/mutants.py [--only NAME ...]`` (not in CI: it runs the
area's tests once per mutant, 10-20 minutes in all on 2 cores).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

MUTANTS = [
    ("luminous efficacy 683 -> 673", "abacus/photometry.py",
     "K_M = 683.0", "K_M = 673.0", ["tests/test_spectra.py"]),
    ("Mitsuba's ybar integral -> the 1 nm table's", "lightsim/mitsuba/spectra.py",
     "MI_CIE_Y_INTEGRAL = 106.7502593", "MI_CIE_Y_INTEGRAL = 106.857",
     ["tests/test_spectra.py"]),
    ("DCT Poisson eigenvalues pi k / (h - 1)", "capture_pipeline/integration/dct_poisson.py",
     "np.arange(h) / h)", "np.arange(h) / (h - 1))", ["tests/test_integration_exact.py"]),
    ("orthographic gradient sign", "capture_pipeline/integration/gradients.py",
     "[-nx / safe, ny / safe]", "[nx / safe, ny / safe]",
     ["tests/test_integration_exact.py", "tests/test_integration.py"]),
    ("bilateral sharpness 2 -> 1.5", "capture_pipeline/integration/bilateral.py",
     "SHARPNESS_K = 2.0", "SHARPNESS_K = 1.5", ["tests/test_integration.py"]),
    ("V'(555) inverted in CIE 191", "abacus/photometry.py",
     "V_PRIME_555 = 683.0 / 1699.0", "V_PRIME_555 = 1699.0 / 683.0",
     ["tests/test_perception.py"]),
    ("CIE 191 slope b 0.3334 -> 0.3", "lightsim/perception/mesopic.py",
     "A_MES2, B_MES2 = 0.7670, 0.3334", "A_MES2, B_MES2 = 0.7670, 0.3",
     ["tests/test_perception.py"]),
    ("CAT16 degree of adaptation 3.6 -> 3.0", "lightsim/perception/cat16.py",
     "(1 / 3.6)", "(1 / 3.0)", ["tests/test_perception.py"]),
    ("CIEDE2000 25^7 -> 24^7 in G", "capture_pipeline/colour/ciede2000.py",
     "g = 0.5 * (1 - np.sqrt(c_mean ** 7 / (c_mean ** 7 + 25.0 ** 7)))",
     "g = 0.5 * (1 - np.sqrt(c_mean ** 7 / (c_mean ** 7 + 24.0 ** 7)))",
     ["tests/test_colour_characterisation.py"]),
    ("Snell: sin^2 t = sin^2 i / ior", "capture_pipeline/ps/specular.py",
     "sine_t2 = (1.0 - cosine * cosine) / ior**2", "sine_t2 = (1.0 - cosine * cosine) / ior",
     ["tests/test_ps.py", "tests/test_ps_fused.py"]),
    ("nearby LED falloff 1/r", "capture_pipeline/ps/nearby.py",
     "factor = 1.0 / distance**2", "factor = 1.0 / distance", ["tests/test_ps.py"]),
    ("roulette survivors not reweighted", "lightsim/mitsuba/interior.py",
     "beta[roulette] *= dr.rcp(rr_prob)", "beta[roulette] *= 1.0",
     ["tests/test_interior_roulette.py"]),
    ("flame patch flux without its pi", "lightsim/mitsuba/interior.py",
     "flux = emitted * (np.pi * 4.0 * np.pi)", "flux = emitted * (4.0 * np.pi)",
     ["tests/test_interior_flames.py"]),
    ("ecliptic obliquity 23.44 -> 24.44 deg", "abacus/moonlight.py",
     "23.439291 - 0.0130042 * t", "24.439291 - 0.0130042 * t", ["tests/test_moonlight.py"]),
    ("sRGB toe slope 12.92 -> 12", "lightsim/display.py",
     "12.92 * linear", "12.0 * linear", ["tests/test_spectra.py"]),
    ("oil-on-wood ior 1.55 -> 1.5", "capture_pipeline/asset/painting.py",
     '{"wood": 1.55, "canvas": 1.45}', '{"wood": 1.5, "canvas": 1.45}',
     ["tests/test_asset.py"]),
    ("glTF v not flipped (the asset upside down)", "capture_pipeline/asset/gltf.py",
     "uv = np.column_stack([st[:, 0], 1.0 - st[:, 1]])",
     "uv = np.column_stack([st[:, 0], st[:, 1]])", ["tests/test_asset.py"]),
    ("tangent-space bitangent reversed", "capture_pipeline/asset/tangent_space.py",
     "frame_b = np.cross(frame_n, frame_t)", "frame_b = np.cross(frame_t, frame_n)",
     ["tests/test_asset.py"]),
    ("depth in pixels read as millimetres", "capture_pipeline/asset/painting.py",
     'return depth * pitch, f"pixels x', 'return depth, f"pixels x', ["tests/test_asset.py"]),
    ("normal map's pitch dropped by photometric stereo", "capture_pipeline/ps/io.py",
     'write_map(out, "normal", maps.pop("normals"), pitch_mm=pitch_mm)',
     'write_map(out, "normal", maps.pop("normals"))',
     ["tests/test_maps.py", "tests/test_session.py"]),
    ("least squares: an edge's gradient from one pixel, not the two's mean",
     "capture_pipeline/integration/least_squares.py",
     "rhs.append(0.5 * (g[i, j, component] + g[i + di, j + dj, component]))",
     "rhs.append(g[i, j, component])", ["tests/test_integration_exact.py"]),
    ("fused GGX highlight without Fresnel", "capture_pipeline/ps/fused.py",
     "lobe = fresnel_dielectric(h_v, ior, dr) * distribution",
     "lobe = 1.0 * distribution", ["tests/test_ps_fused.py"]),
    ("coated conductor: the refraction's Jacobian without 1/eta^2",
     "lightsim/mitsuba/coated_conductor.py",
     "jacobian = cos_o / (self.eta * self.eta * dr.maximum(wo_in.z, 1e-8))",
     "jacobian = cos_o / dr.maximum(wo_in.z, 1e-8)",
     ["tests/test_coated_conductor.py"]),
    ("coated conductor: Beer-Lambert along the outside angle",
     "lightsim/mitsuba/coated_conductor.py",
     "si, wi_in.z, cos_in_o, active & ~mirror & leaves)",
     "si, mi.Frame3f.cos_theta(si.wi), cos_in_o, active & ~mirror & leaves)",
     ["tests/test_coated_conductor.py"]),
    ("coated conductor: no exit Fresnel", "lightsim/mitsuba/coated_conductor.py",
     "weight = base_weight * (1.0 - f_o) * self", "weight = base_weight * self",
     ["tests/test_coated_conductor.py"]),
    ("coated conductor: the metal's index not relative to the coat's",
     "lightsim/mitsuba/coated_conductor.py",
     '"k": _regular(wavelengths, k / coat_ior)', '"k": _regular(wavelengths, k)',
     ["tests/test_coated_conductor.py"]),
    ("varnish: the coat's transmission towards the camera dropped", "capture_pipeline/ps/varnish.py",
     "seen * coat_factor(mu_view, alpha, ior), np.nan)", "seen, np.nan)",
     ["tests/test_capture_chain.py"]),
    ("varnish: the lights weighted by their irradiance, not its square",
     "capture_pipeline/ps/varnish.py",
     "weights = (np.asarray(factor, dtype=np.float32) * lit) ** 2",
     "weights = np.asarray(factor, dtype=np.float32) * lit",
     ["tests/test_capture_chain.py"]),
    ("streaming depth: the sine transform's eigenvalues over rows, not rows + 1",
     "capture_pipeline/integration/streaming.py",
     "(2 * np.cos(np.pi * k / (rows + 1)) - 2)", "(2 * np.cos(np.pi * k / rows) - 2)",
     ["tests/test_integration_streaming.py"]),
    ("lobe fit: an absolute ridge", "capture_pipeline/ps/specular.py",
     "ridge = 1e-12 * np.trace(gram, axis1=1, axis2=2)[:, None, None] + 1e-300",
     "ridge = 1e-30", ["tests/test_ps.py"]),
]
"""(name, file, exact original text, mutated text, tests of the area)."""


def _copy_tree(target: Path):
    """The working tree without its environment and outputs, beside the repository, so that
    the tests find ``../shared/data`` from the copy as they do from the original."""
    ignore = shutil.ignore_patterns(".git", ".venv", "out", "__pycache__", ".pytest_cache",
                                    "*.egg-info", "node_modules")
    shutil.copytree(ROOT, target, ignore=ignore)


def _pytest(tree: Path, tests, *flags) -> subprocess.CompletedProcess:
    """pytest on ``tests`` in ``tree``, the data required: a missing data folder fails the
    unmutated run, and cannot pass for a caught mutant."""
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           *flags, *tests], cwd=tree, capture_output=True, text=True,
                          env={**os.environ, "LIGHTSIM_REQUIRE_DATA": "1"})


def run_mutant(tree: Path, mutant) -> tuple[bool, float, str]:
    """(caught, seconds, last line of pytest) of one mutant applied to ``tree``."""
    name, relative, old, new, tests = mutant
    path = tree / relative
    original = path.read_text()
    if original.count(old) != 1:
        raise SystemExit(f"mutant {name!r}: {relative} holds {original.count(old)} copies of "
                         f"{old!r}; update MUTANTS")
    path.write_text(original.replace(old, new))
    try:
        t0 = time.perf_counter()
        result = _pytest(tree, tests, "-x")
        lines = [line for line in result.stdout.splitlines() if line.strip()]
        return result.returncode != 0, time.perf_counter() - t0, lines[-1] if lines else ""
    finally:
        path.write_text(original)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="*", help="names (substrings) of mutants to run")
    args = parser.parse_args()
    chosen = [m for m in MUTANTS if not args.only or any(s in m[0] for s in args.only)]
    survivors = []
    tree = ROOT.parent / f".mutants-{os.getpid()}"
    _copy_tree(tree)
    try:
        imported = subprocess.run([sys.executable, "-c", "import lightsim, sys; "
                                   "sys.stdout.write(lightsim.__file__)"],
                                  cwd=tree, capture_output=True, text=True).stdout
        if not imported.startswith(str(tree)):
            raise SystemExit(f"the copy does not import first ({imported}); cannot mutate it")
        clean = _pytest(tree, sorted({t for mutant in chosen for t in mutant[4]}))
        if clean.returncode != 0:
            raise SystemExit("the unmutated tests fail in the copy:\n" + clean.stdout[-2000:])
        print("mutant | caught | s | pytest")
        for mutant in chosen:
            caught, seconds, last = run_mutant(tree, mutant)
            print(f"{mutant[0]} | {'yes' if caught else 'NO'} | {seconds:.0f} | {last}",
                  flush=True)
            if not caught:
                survivors.append(mutant[0])
    finally:
        shutil.rmtree(tree)
    print(f"{len(chosen) - len(survivors)} of {len(chosen)} mutants caught; survivors: "
          + (", ".join(survivors) or "none"))


if __name__ == "__main__":
    main()
