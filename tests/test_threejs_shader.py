"""The exported three.js shader on a real WebGL 2 pipeline (headless Chromium, SwiftShader),
against the numpy reference shader it was written from.

A plane lit by a point light is rendered by three.js with ``lightsimMaterial`` into a float
render target and read back; every pixel's radiance is compared with
:func:`lightsim.validate.shader.shade` for the same position, normal, albedo, roughness and
light: within 0.2 % (measured 0.09 %) for equation (1), with the varnish coat, and with a tilted normal map. The
same comparison against a shader without Fresnel or without the normal map fails by far more,
so a viewer that dropped either would be caught."""

from __future__ import annotations

import json
import math
import shutil
import threading
import time
from functools import partial
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
THREE = ROOT / ".venv" / "node" / "node_modules" / "three" / "build"
SIZE = 64
FOV_DEG = 40.0
CAMERA = np.array([0.0, 0.0, 2.0])
LIGHT = {"position": [0.4, 0.3, 0.8], "intensity": [5.0, 4.0, 3.0]}
ALBEDO_BYTES = (128, 102, 77)
ROUGHNESS, IOR = 0.3, 1.55
TILT_DEG = 20.0

_PAGE = """<!doctype html><html><body><canvas id="c" width="{size}" height="{size}"></canvas>
<script type="module">
import * as THREE from "./three.module.js";
import {{lightsimMaterial}} from "./lightsim_shader.js";
const size = {size}, options = {options};
const renderer = new THREE.WebGLRenderer({{canvas: document.getElementById("c")}});
const target = new THREE.WebGLRenderTarget(size, size, {{type: THREE.FloatType}});
const camera = new THREE.PerspectiveCamera({fov}, 1, 0.01, 100);
camera.position.set(0, 0, 2); camera.lookAt(0, 0, 0);
function texture(bytes) {{
  const t = new THREE.DataTexture(new Uint8Array([...bytes, 255]), 1, 1);
  t.needsUpdate = true; return t;
}}
options.albedoMap = texture(options.albedoBytes);
if (options.normalBytes) options.normalMap = texture(options.normalBytes);
const scene = new THREE.Scene();
const plane = new THREE.PlaneGeometry(1.5, 1.5);
for (const [name, value] of Object.entries(options.attributes || {{}}))   // one value a vertex
  plane.setAttribute(name, new THREE.Float32BufferAttribute(
    Array.from({{length: plane.attributes.position.count}}, () => value).flat(), 4));
scene.add(new THREE.Mesh(plane, lightsimMaterial(THREE, options)));
renderer.setRenderTarget(target);
renderer.render(scene, camera);
const pixels = new Float32Array(size * size * 4);
renderer.readRenderTargetPixels(target, 0, 0, size, size, pixels);
window.lightsimResult = Array.from(pixels);
</script></body></html>
"""


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    from lightsim.validate.shader_export import shader_source

    if not (THREE / "three.module.js").is_file():
        pytest.fail("three.js is missing: `make test` installs it from npm into .venv/node")
    folder = tmp_path_factory.mktemp("threejs")
    for name in ("three.module.js", "three.core.js"):
        shutil.copy(THREE / name, folder / name)
    (folder / "lightsim_shader.js").write_text(shader_source("threejs"))
    handler = partial(SimpleHTTPRequestHandler, directory=str(folder))
    handler.log_message = lambda *args: None
    server = ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    from tests.browser import headless_chromium

    browser = headless_chromium(folder / "profile", "200,200")
    yield folder, f"http://127.0.0.1:{server.server_address[1]}", browser
    browser.quit()
    server.shutdown()


def _gpu(served, name: str, options: dict) -> np.ndarray:
    """(SIZE, SIZE, 3) radiance rendered by three.js, rows from the top."""
    folder, base, browser = served
    (folder / f"{name}.html").write_text(_PAGE.format(size=SIZE, fov=FOV_DEG,
                                                      options=json.dumps(options)))
    browser.get(f"{base}/{name}.html")
    t0 = time.monotonic()
    result = None
    while result is None and time.monotonic() - t0 < 60:
        result = browser.execute_script("return window.lightsimResult || null")
        time.sleep(0.1)
    assert result is not None, browser.get_log("browser") if hasattr(browser, "get_log") else ""
    image = np.array(result, np.float64).reshape(SIZE, SIZE, 4)[::-1, :, :3]
    return image


def _reference(normal_local=(0.0, 0.0, 1.0), **shade_options) -> np.ndarray:
    """The numpy shader at the pixel centres' points of the plane z = 0."""
    from lightsim.validate.shader import PointLight, shade

    half = math.tan(math.radians(FOV_DEG / 2))
    centres = ((np.arange(SIZE) + 0.5) / SIZE * 2 - 1) * half
    x, y = np.meshgrid(centres, -centres)          # rows from the top
    position = np.stack([2 * x, 2 * y, np.zeros_like(x)], axis=-1)
    normal = np.broadcast_to(np.asarray(normal_local, float), position.shape).copy()
    albedo = np.broadcast_to(np.array(ALBEDO_BYTES) / 255.0, position.shape)
    shape = position.shape[:2]
    return shade(position, normal, albedo, np.full(shape, ROUGHNESS), np.full(shape, IOR),
                 CAMERA, [PointLight(np.array(LIGHT["position"]),
                                     np.array(LIGHT["intensity"]))], **shade_options)


def _error(gpu, reference) -> float:
    """Relative error of the luminance-like sum, RMS over the plane."""
    a, b = gpu.sum(axis=2), reference.sum(axis=2)
    return float(np.sqrt(np.mean((a / b - 1) ** 2)))


def _options(**extra) -> dict:
    return {"albedoBytes": list(ALBEDO_BYTES), "roughness": ROUGHNESS, "ior": IOR,
            "lights": [LIGHT], **extra}


def test_equation_1_on_webgl_matches_the_numpy_shader(served):
    gpu = _gpu(served, "reference", _options())
    assert _error(gpu, _reference()) < 0.002         # measured 0.09 %
    assert _error(gpu, _reference(fresnel=False)) > 0.05   # a shader without Fresnel: caught


def test_the_varnish_coat_on_webgl_matches_the_numpy_shader(served):
    from lightsim.validate.shader_export import coat_table

    gpu = _gpu(served, "coat", _options(coat=True, **coat_table(ROUGHNESS, IOR)))
    assert _error(gpu, _reference(diffuse_model="coat")) < 0.002
    assert _error(gpu, _reference()) > 0.05                # the coat darkens the paint


def test_the_normal_map_on_webgl_matches_the_numpy_shader(served):
    tilt = math.radians(TILT_DEG)
    m = np.array([math.sin(tilt), 0.0, math.cos(tilt)])
    encoded = [int(round(v)) for v in (m + 1) / 2 * 255]
    decoded = np.array(encoded) / 255.0 * 2 - 1
    gpu = _gpu(served, "normal", _options(normalBytes=encoded))
    # the plane's tangent is +X (u grows with x), its bitangent +Y
    assert _error(gpu, _reference(normal_local=decoded / np.linalg.norm(decoded))) < 0.002
    assert _error(gpu, _reference()) > 0.05                # the map ignored: caught


def test_a_metal_reflects_the_baked_light_of_its_mirror_direction(served):
    """A silver-like metal (F0 0.95, 0.93, 0.88; roughness 0.25) whose vertices carry an
    irradiance E and a first moment M (light from over the camera's right shoulder): the
    three.js module reflects ``F0 (c0 + g c . r)``, with ``(c0, c)`` the linear radiance of
    :func:`lightsim.view.bake.linear_radiance`, ``r`` the mirror direction of each pixel's view
    and ``g`` GGX's mean cosine at alpha 0.0625, within 0.2 % (measured 0.03 %); reflecting F0
    of E / pi instead (the light as if from everywhere alike) is 51 % off."""
    from lightsim.view.bake import linear_radiance

    f0 = np.array([0.95, 0.93, 0.88])
    irradiance = np.array([30.0, 28.0, 25.0, 40.0])
    moment = np.array([[6.0, 5.5, 5.0, 8.0], [3.0, 2.8, 2.5, 4.0], [17.0, 16.0, 14.0, 23.0]])
    gpu = _gpu(served, "metal_baked", {
        "albedoBytes": list(ALBEDO_BYTES), "roughness": 0.25, "ior": 1.0, "lights": [],
        "metalF0": list(f0), "bakedLight": True, "bakedMoments": True,
        "attributes": {"_irradiance": list(irradiance), "_momentx": list(moment[0]),
                       "_momenty": list(moment[1]), "_momentz": list(moment[2])}})
    n = np.array([[0.0, 0.0, 1.0]])
    c0, c = linear_radiance(irradiance[None, :3], moment[None, :, :3], n)
    half = math.tan(math.radians(FOV_DEG / 2))
    centres = ((np.arange(SIZE) + 0.5) / SIZE * 2 - 1) * half
    x, y = np.meshgrid(centres, -centres)
    position = np.stack([2 * x, 2 * y, np.zeros_like(x)], axis=-1)
    view = CAMERA - position
    view /= np.linalg.norm(view, axis=-1, keepdims=True)
    mirror = view * np.array([-1.0, -1.0, 1.0])           # reflect(-v, n) for n = +z
    g = np.interp(0.25**2, [0.0, 0.05, 0.1], [1.0, 0.978, 0.939])
    expected = f0 * np.clip(c0[0] + g * (mirror @ c[0]), 0, None)
    assert _error(gpu, expected) < 0.002, _error(gpu, expected)
    assert _error(gpu, np.broadcast_to(f0 * irradiance[:3] / np.pi, gpu.shape)) > 0.05
