"""``lightsim view``: a self-contained web viewer of a scene's lighting hypotheses.

The output folder holds ``index.html``, ``viewer.js`` (three.js 0.187, its glTF loader and
lightsim's shader module, bundled by esbuild into one classic script, so the page opens from
the file system, where browsers refuse ES modules) and ``scenes.js`` (every hypothesis: its
glTF as base64, its materials, lights, camera and display pass, :mod:`lightsim.view.export`).
The page draws the scene with the reference shader into a float target (linear Rec.709
radiance, scotopic luminance in alpha), adding each vertex's baked light, then tone-maps it
(:mod:`lightsim.view.display`: the photopic, mesopic or scotopic model at the hypothesis's
adaptation) to the canvas; the visitor walks at eye height (W A S D or the arrows, drag to
look), the flames flicker with their abacus series (a box stops them), and a menu switches the
hypothesis. Of each texture's pyramid (:func:`lightsim.view.export.texture_pyramid`) the GPU
holds the level the visitor's distance needs, at least a texel a screen pixel
(``index.html?lod=full``: the largest always). Without WebGL 2 the page says so instead of
showing a black canvas.

three.js and esbuild come from npm into the virtual environment's ``node`` folder (``make
bootstrap``); they are copied into the output, not into the project.
"""

from __future__ import annotations

import base64
import json
import logging
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from lightsim.errors import SceneError

__all__ = ["NODE_MODULES", "VARIANT_SET", "write_viewer"]

LOGGER = logging.getLogger(__name__)

NODE_MODULES = Path(sys.prefix) / "node" / "node_modules"
VARIANT_SET = "lighting"
EYE_HEIGHT_M = 1.6

_ENTRY = r"""
import * as THREE from "three";
import {GLTFLoader} from "three/examples/jsm/loaders/GLTFLoader.js";
import {lightsimMaterial, MAX_LIGHTS} from "./lightsim_shader.js";

const data = window.LIGHTSIM_VIEW;
const canvas = document.getElementById("view");
const note = document.getElementById("message");
window.lightsimFrames = 0;

function fail(text) {
  note.textContent = text; note.style.display = "block"; canvas.style.display = "none";
  window.lightsimReady = "failed";
}

const DISPLAY_FRAGMENT = `
uniform sampler2D source;        // linear Rec.709 cd/m^2, scotopic cd/m^2 in alpha
uniform mat3 toDisplay;
uniform vec3 rods;               // what a scotopic cd/m^2 adds (mesopic, scotopic vision)
uniform float shoulderWhite;
in vec2 vUv;
out vec4 fragColor;
float encode(float c) {
  return c <= 0.0031308 ? 12.92 * c : 1.055 * pow(c, 1.0 / 2.4) - 0.055;
}
void main() {
  vec4 seen = texture(source, vUv);
  vec3 rgb = toDisplay * seen.rgb + rods * seen.a;
  float y = max(dot(rgb, vec3(0.2126, 0.7152, 0.0722)), 0.0);
  float mapped = y * (1.0 + y / (shoulderWhite * shoulderWhite)) / (1.0 + y);
  rgb = max(rgb * (y > 0.0 ? mapped / y : 0.0), 0.0);
  rgb /= max(max(rgb.r, max(rgb.g, rgb.b)), 1.0);
  fragColor = vec4(encode(rgb.r), encode(rgb.g), encode(rgb.b), 1.0);
}`;
const FLAME_VERTEX = `
void main() { gl_Position = projectionMatrix * modelViewMatrix * vec4(position, 1.0); }`;
const FLAME_FRAGMENT = `
uniform vec4 radiance;           // cd/m^2 and scotopic cd/m^2
out vec4 fragColor;
void main() { fragColor = radiance; }`;
const SKY_VERTEX = `
out vec3 vDirection;
void main() {
  vDirection = position;               // a unit sphere around the eye
  gl_Position = projectionMatrix * viewMatrix * vec4(position + cameraPosition, 1.0);
}`;
const SKY_FRAGMENT = `
uniform sampler2D sky;               // equirectangular, rows from the zenith
in vec3 vDirection;
out vec4 fragColor;
void main() {
  vec3 d = normalize(vDirection);
  vec2 uv = vec2(atan(d.x, -d.z) / (2.0 * 3.14159265) + 0.5, acos(clamp(d.y, -1.0, 1.0)) /
                 3.14159265);
  fragColor = texture(sky, uv);
}`;
const DISPLAY_VERTEX = `
out vec2 vUv;
void main() { vUv = uv; gl_Position = vec4(position.xy, 0.0, 1.0); }`;

function texture(uri, colour, manager, loaded) {
  const t = new THREE.TextureLoader(manager).load(uri, loaded);
  t.flipY = false;                                  // glTF's uv origin: the top-left
  t.colorSpace = colour ? THREE.SRGBColorSpace : THREE.NoColorSpace;
  t.wrapS = t.wrapT = THREE.RepeatWrapping;
  t.anisotropy = 4;
  return t;
}

// Levels of detail: each texture is a pyramid (data.textures[key], smallest level first) of
// which the GPU holds one level, the smallest giving every mesh that uses it at least a texel
// a screen pixel from where the visitor stands (a level down only when the one below would
// give 1.5).
const LOD_SLACK = 1.5;
const FULL_DETAIL = new URLSearchParams(location.search).get("lod") === "full";
const resident = {};        // key -> {level, texture, colour, pending}
const lodUses = [];         // {key, material, slot, centre, radius, extent}

function neededLevel(key, camera) {
  const sizes = data.textures[key].sizes, tan = Math.tan(camera.fov * Math.PI / 360);
  let need = 0;
  for (const use of lodUses) {
    if (use.key !== key) continue;
    const d = Math.max(camera.position.distanceTo(use.centre) - use.radius, camera.near);
    need = Math.max(need, use.radius / (d * tan) * data.height / use.extent);
  }
  const fits = (level, slack) => Math.max(...sizes[level]) >= need * slack;
  if (FULL_DETAIL) return sizes.length - 1;       // index.html?lod=full: the largest always
  let level = sizes.findIndex((_, i) => fits(i, 1.0));
  level = level < 0 ? sizes.length - 1 : level;
  const now = resident[key] ? resident[key].level : -1;
  if (level < now && !fits(now - 1, LOD_SLACK)) level = now;
  return level;
}

function residentTexture(key, level, colour, manager) {
  const held = resident[key];
  if (held && (held.level === level || held.pending === level)) return held.texture;
  const entry = resident[key] = held || {level: -1, texture: null, colour};
  entry.pending = level;
  const t = texture(data.textures[key].levels[level], colour, manager, () => {
    if (entry.pending !== level) {                          // overtaken by another level
      if (t !== entry.texture) t.dispose();
      return;
    }
    const old = entry.texture;
    entry.texture = t; entry.level = level; entry.pending = null;
    for (const use of lodUses) if (use.key === key) use.material.uniforms[use.slot].value = t;
    if (old && old !== t) old.dispose();                    // its GPU memory freed
  });
  if (!entry.texture) entry.texture = t;
  return entry.texture;
}

function updateLevels(camera) {
  for (const key of new Set(lodUses.map((use) => use.key)))
    residentTexture(key, neededLevel(key, camera), resident[key].colour, undefined);
}

window.lightsimTextureLevels = () => Object.fromEntries(Object.entries(resident).map(
  ([key, r]) => [key, {level: r.level, size: data.textures[key].sizes[r.level],
                       pending: r.pending ?? null}]));

function flat(rgb) {
  const t = new THREE.DataTexture(new Float32Array([...rgb, 1]), 1, 1, THREE.RGBAFormat,
                                  THREE.FloatType);
  t.minFilter = t.magFilter = THREE.NearestFilter;  // float textures need not be filterable
  t.generateMipmaps = false;
  t.needsUpdate = true;
  return t;
}

function start() {
  const renderer = new THREE.WebGLRenderer({canvas, antialias: false,
                                            preserveDrawingBuffer: true});
  renderer.setSize(data.width, data.height, false);
  renderer.setClearColor(0x000000, 0);              // alpha is the scotopic channel
  const target = new THREE.WebGLRenderTarget(data.width, data.height,
                                             {type: THREE.FloatType});
  const camera = new THREE.PerspectiveCamera(50, data.width / data.height, 0.02, 100);
  const pass = new THREE.ShaderMaterial({glslVersion: THREE.GLSL3, vertexShader: DISPLAY_VERTEX,
    fragmentShader: DISPLAY_FRAGMENT, uniforms: {source: {value: target.texture},
    toDisplay: {value: new THREE.Matrix3()}, rods: {value: new THREE.Vector3()},
    shoulderWhite: {value: 4.0}}});
  const screen = new THREE.Scene();
  const quad = new THREE.Mesh(new THREE.PlaneGeometry(2, 2), pass);
  quad.frustumCulled = false;                       // drawn in clip space, whatever the camera
  screen.add(quad);
  const flat_camera = new THREE.OrthographicCamera(-1, 1, 1, -1, 0, 1);
  const scenes = {};
  let current = null, yaw = 0, pitch = 0;

  function build(hypothesis, done) {
    const manager = new THREE.LoadingManager();
    const bytes = Uint8Array.from(atob(hypothesis.glb), (c) => c.charCodeAt(0));
    new GLTFLoader().parse(bytes.buffer, "", (gltf) => {
      const materials = [];
      gltf.scene.traverse((object) => {
        if (!object.isMesh) return;
        const entry = hypothesis.materials[parseInt(object.name, 10)];
        if (!entry) return;
        object.geometry.computeBoundingSphere();
        const sphere = object.geometry.boundingSphere, uv = object.geometry.attributes.uv;
        let extent = 1e-3;                   // the uv range a texture spans on this mesh
        if (uv) for (const axis of [0, 1]) {
          let low = Infinity, high = -Infinity;
          for (let i = 0; i < uv.count; i++) {
            const v = axis ? uv.getY(i) : uv.getX(i);
            low = Math.min(low, v); high = Math.max(high, v);
          }
          extent = Math.max(extent, high - low);
        }
        const maps = {};
        for (const [slot, colour] of [["albedoMap", true], ["normalMap", false]]) {
          const key = entry[slot];
          if (!key) continue;
          lodUses.push({key, slot, centre: sphere.center.clone(), radius: sphere.radius,
                        extent, material: null});
          maps[slot] = residentTexture(key, neededLevel(key, camera), colour, manager);
        }
        const material = lightsimMaterial(THREE, {
          albedoMap: maps.albedoMap || flat(entry.albedo),
          normalMap: maps.normalMap || null,
          roughness: entry.roughness, ior: entry.ior, coat: entry.coat,
          coatReflectance: entry.coatReflectance, coatInternal: entry.coatInternal,
          coatExternal: entry.coatExternal, metalF0: entry.metalF0 || null,
          bakedLight: Boolean(hypothesis.baked),
          bakedMoments: Boolean(hypothesis.baked && entry.metalF0),
          bakedRodWeights: hypothesis.baked || [0, 0, 0], scotopicAlpha: true,
          lights: hypothesis.lights.slice(0, MAX_LIGHTS)});
        material.side = THREE.DoubleSide;
        for (const use of lodUses) if (!use.material) use.material = material;
        object.material = material;
        materials.push(material);
      });
      const flames = [];
      hypothesis.lights.forEach((light, i) => {
        if (!light.radius) return;
        const flame = new THREE.Mesh(new THREE.SphereGeometry(light.radius, 16, 8),
          new THREE.ShaderMaterial({glslVersion: THREE.GLSL3, vertexShader: FLAME_VERTEX,
                                    fragmentShader: FLAME_FRAGMENT,
                                    uniforms: {radiance: {value: new THREE.Vector4()}}}));
        flame.position.set(...light.position);
        gltf.scene.add(flame);
        flames.push([i, flame.material]);
      });
      if (hypothesis.sky) {                   // the sky: behind everything, around the eye
        const raw = Uint8Array.from(atob(hypothesis.sky.rgba), (c) => c.charCodeAt(0));
        const map = new THREE.DataTexture(new Uint16Array(raw.buffer), hypothesis.sky.width,
                                          hypothesis.sky.height, THREE.RGBAFormat,
                                          THREE.HalfFloatType);
        map.minFilter = map.magFilter = THREE.LinearFilter;
        map.wrapS = THREE.RepeatWrapping;
        map.needsUpdate = true;
        const dome = new THREE.Mesh(new THREE.SphereGeometry(1, 64, 32),
          new THREE.ShaderMaterial({glslVersion: THREE.GLSL3, vertexShader: SKY_VERTEX,
                                    fragmentShader: SKY_FRAGMENT, side: THREE.BackSide,
                                    depthTest: false, depthWrite: false,
                                    uniforms: {sky: {value: map}}}));
        dome.renderOrder = -1;
        dome.frustumCulled = false;
        gltf.scene.add(dome);
      }
      const built = {scene: gltf.scene, materials, hypothesis, flames};
      let pending = false;
      manager.onStart = () => { pending = true; };
      manager.onLoad = () => done(built);
      setTimeout(() => { if (!pending) done(built); }, 0);
    }, (error) => fail("The scene could not be read: " + error));
  }

  function show(name) {
    const go = (built) => {
      scenes[name] = built; current = built;
      window.lightsimShown = name; window.lightsimShownAt = window.lightsimFrames;
      const h = built.hypothesis;
      const m = h.display.matrix;
      pass.uniforms.toDisplay.value.set(m[0][0], m[0][1], m[0][2], m[1][0], m[1][1], m[1][2],
                                        m[2][0], m[2][1], m[2][2]);
      pass.uniforms.rods.value.set(...h.display.rods);
      pass.uniforms.shoulderWhite.value = h.display.shoulder_white;
      document.getElementById("caption").textContent = name + ": eye adapted to " +
        h.display.adaptation_cd_m2.toPrecision(3) + " cd/m², " + h.display.model + " vision" +
        (h.display.m !== undefined ? " (m " + h.display.m.toFixed(2) + ")" : "") + ", " +
        h.lights.length + " lights" + (h.baked ? ", bounced light and sky baked" : "");
    };
    if (scenes[name]) go(scenes[name]); else build(data.hypotheses[name], go);
  }

  const start_view = data.camera;
  camera.position.set(...start_view.origin);
  const half_x = Math.tan(start_view.fov_x_deg * Math.PI / 360);
  camera.fov = 360 / Math.PI * Math.atan(half_x * data.height / data.width);
  camera.updateProjectionMatrix();
  yaw = Math.atan2(-start_view.forward[0], -start_view.forward[2]);
  pitch = Math.asin(start_view.forward[1]);
  const keys = new Set();
  window.addEventListener("keydown", (e) => keys.add(e.key.toLowerCase()));
  window.addEventListener("keyup", (e) => keys.delete(e.key.toLowerCase()));
  let drag = null;
  canvas.addEventListener("pointerdown", (e) => { drag = [e.clientX, e.clientY]; });
  window.addEventListener("pointerup", () => { drag = null; });
  window.addEventListener("pointermove", (e) => {
    if (!drag) return;
    yaw -= (e.clientX - drag[0]) * 0.004; pitch -= (e.clientY - drag[1]) * 0.004;
    pitch = Math.max(-1.4, Math.min(1.4, pitch)); drag = [e.clientX, e.clientY];
  });
  const select = document.getElementById("hypothesis");
  select.addEventListener("change", () => show(select.value));
  show(select.value);
  const clock = new THREE.Clock();
  let lodCheckedAt = 0;
  function intensities(t) {            // each light at its flicker's value at t (null: still)
    const lights = current.hypothesis.lights.slice(0, MAX_LIGHTS);
    for (const material of current.materials) {
      lights.forEach((light, i) => {
        const series = light.flicker;
        const k = series && t !== null ? series[Math.floor(t * data.flicker_hz) % series.length]
                                       : 1.0;
        material.uniforms.lightIntensity.value[i].set(...light.intensity).multiplyScalar(k);
      });
    }
    for (const [i, material] of current.flames) {   // the flame's own luminance, flickering
      const light = lights[i] || current.hypothesis.lights[i], series = light.flicker;
      const k = series && t !== null ? series[Math.floor(t * data.flicker_hz) % series.length]
                                     : 1.0;
      material.uniforms.radiance.value.set(...light.intensity, light.scotopic)
        .multiplyScalar(k / (Math.PI * light.radius * light.radius));
    }
  }
  function frame() {
    requestAnimationFrame(frame);
    if (!current) return;
    const dt = Math.min(clock.getDelta(), 0.1), t = clock.elapsedTime;
    const forward = new THREE.Vector3(-Math.sin(yaw), 0, -Math.cos(yaw));
    const right = new THREE.Vector3(-forward.z, 0, forward.x);
    const step = 1.2 * dt;
    if (keys.has("w") || keys.has("arrowup")) camera.position.addScaledVector(forward, step);
    if (keys.has("s") || keys.has("arrowdown")) camera.position.addScaledVector(forward, -step);
    if (keys.has("d") || keys.has("arrowright")) camera.position.addScaledVector(right, step);
    if (keys.has("a") || keys.has("arrowleft")) camera.position.addScaledVector(right, -step);
    if (keys.size) camera.position.y = data.eye_height_m;
    camera.rotation.set(pitch, yaw, 0, "YXZ");
    intensities(document.getElementById("flicker").checked ? t : null);
    if (t - lodCheckedAt > 0.25) { updateLevels(camera); lodCheckedAt = t; }
    renderer.setRenderTarget(target);
    renderer.render(current.scene, camera);
    renderer.setRenderTarget(null);
    renderer.render(screen, flat_camera);
    window.lightsimFrames += 1;
    if (window.lightsimFrames > 2 && !Object.values(resident).some((r) => r.pending !== null))
      window.lightsimReady = true;
  }
  frame();
  // Stand at origin looking at target (metres, the scene's frame); for tests and scripts.
  window.lightsimLookFrom = (origin, target) => {
    camera.position.set(...origin);
    const d = new THREE.Vector3(...target).sub(camera.position).normalize();
    yaw = Math.atan2(-d.x, -d.z); pitch = Math.asin(d.y);
    updateLevels(camera);
  };
  // The radiance the shader computes (cd/m^2, linear Rec.709, then scotopic cd/m^2; rows from
  // the bottom) with the lights at their mean intensity, for the validation against the path
  // tracer.
  // {baked: false} leaves the baked light out (the point lights' direct light alone);
  // {moments: false} has the metals reflect the baked light as if from everywhere alike.
  window.lightsimRadiance = (options = {}) => {
    intensities(null);
    const baked = options.baked ?? true, moments = options.moments ?? true;
    const directional = current.materials.map((m) => m.uniforms.bakedMoments.value);
    for (const m of current.materials) {
      m.uniforms.bakedLight.value = baked && Boolean(current.hypothesis.baked);
      m.uniforms.bakedMoments.value = m.uniforms.bakedMoments.value && moments;
    }
    renderer.setRenderTarget(target);
    renderer.render(current.scene, camera);
    const pixels = new Float32Array(data.width * data.height * 4);
    renderer.readRenderTargetPixels(target, 0, 0, data.width, data.height, pixels);
    renderer.setRenderTarget(null);
    current.materials.forEach((m, i) => {
      m.uniforms.bakedLight.value = Boolean(current.hypothesis.baked);
      m.uniforms.bakedMoments.value = directional[i];
    });
    return Array.from(pixels);
  };
}

const probe = document.createElement("canvas").getContext("webgl2");
if (!probe) fail("This viewer needs WebGL 2, which this browser does not offer or has turned " +
                 "off. Open it in a current Firefox, Chrome, Edge or Safari, with hardware " +
                 "acceleration (or software WebGL) allowed.");
else start();
"""

_PAGE = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>{title}</title>
<style>
body {{ margin: 0; font-family: system-ui, sans-serif; background: #111; color: #ddd; }}
header {{ padding: 0.5em 1em; }} canvas {{ display: block; }}
#message {{ display: none; margin: 2em; padding: 1em; background: #422; color: #fdd;
  max-width: 40em; }}
</style></head><body>
<header><b>{title}</b> — <label>hypothesis <select id="hypothesis">{options}</select></label>
<label><input type="checkbox" id="flicker" checked> flicker</label>
<span id="caption"></span><br><small>W A S D or the arrows walk at eye height; drag to look.
The shader is lightsim's reference equation (Lambert + GGX, Fresnel for the paint's ior,
the varnish's coat), point lights of the abacus's intensity, flickering, and the light the
path tracer finds after a bounce, from the sky and from the sun, baked at the vertices; seen
as a visitor would (the photopic, mesopic or scotopic model of <code>lightsim tonemap</code>
at the eye's adaptation). {missing}</small></header>
<div id="message"></div>
<canvas id="view" width="{width}" height="{height}"></canvas>
<script src="scenes.js"></script>
<script src="viewer.js"></script>
</body></html>
"""


def _bundle(folder: Path) -> None:
    """``folder/viewer.js``: the viewer's code, three.js and its glTF loader in one script."""
    from lightsim.validate.shader_export import shader_source

    esbuild = NODE_MODULES / ".bin" / "esbuild"
    if not (NODE_MODULES / "three" / "build" / "three.module.js").is_file() or not \
            esbuild.is_file():
        raise SceneError(f"three.js and esbuild are not in {NODE_MODULES}: run `make "
                         "bootstrap` (it runs npm install three@0.187.0 esbuild@0.25.12 there)")
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        (work / "entry.js").write_text(_ENTRY)
        (work / "lightsim_shader.js").write_text(shader_source("threejs"))
        result = subprocess.run(
            [str(esbuild), str(work / "entry.js"), "--bundle", "--format=iife", "--minify",
             "--log-level=error", f"--outfile={folder / 'viewer.js'}"],
            capture_output=True, text=True, env={**os.environ, "NODE_PATH": str(NODE_MODULES)})
        if result.returncode != 0:
            raise RuntimeError(f"esbuild failed: {result.stderr.strip()}")


def write_viewer(scene_path, out_dir, camera: str | None = None, variant_set: str = VARIANT_SET,
                 size: tuple[int, int] = (1280, 720), force: bool = False,
                 bake: dict | None = None, hypotheses: list | None = None,
                 variants: dict | None = None) -> dict:
    """Write the viewer of every hypothesis of ``variant_set`` the viewer can show.

    ``bake``: the light bake's settings (:func:`lightsim.view.export.export_view`; None: point
    lights alone, and no daylight). ``hypotheses``: the variants to write (all by default).
    ``variants``: selections of other variant sets, the same for every hypothesis (e.g.
    ``{"walls": "plaster"}``).

    Returns
    -------
    dict
        ``{"hypotheses": [names], "missing": {name: why}, "metals": [material paths of the
        layered metals the viewer approximates as plain metals], "out": folder}``.

    Raises
    ------
    SceneError
        No hypothesis the viewer can show; a bad scene; three.js or esbuild missing.
    """
    from lightsim.output import OutputSet
    from lightsim.usd.stage import open_stage
    from lightsim.view.display import display_parameters
    from lightsim.view.export import FLICKER_HZ, LightNotShown, export_view

    info = open_stage(scene_path)
    root = info.stage.GetDefaultPrim()
    names = (list(root.GetVariantSets().GetVariantSet(variant_set).GetVariantNames())
             if root and root.GetVariantSets().HasVariantSet(variant_set) else [None])
    output = OutputSet(out_dir, ["index.html", "viewer.js", "scenes.js"], force)
    if hypotheses:
        unknown = sorted(set(hypotheses) - set(names))
        if unknown:
            raise SceneError(f"{variant_set} has no variant {', '.join(unknown)}; it has "
                             f"{', '.join(str(n) for n in names)}", file=str(scene_path))
        names = [n for n in names if n in hypotheses]
    chosen, hypotheses, missing, camera_view, metals, textures = names, {}, {}, None, [], {}
    fixed = dict(variants or {})
    for name in chosen:
        variants = {**fixed, variant_set: name} if name else fixed
        label = name or "scene"
        try:
            view = export_view(scene_path, variants, camera,
                               bake and {**bake, "label": label})
        except LightNotShown as error:
            missing[label] = (f"a {error.kind}, which the viewer does not show"
                              + ("" if bake is not None else " without the light bake"))
            LOGGER.warning("%s: not in the viewer (%s)", label, missing[label])
            continue
        view.display = display_parameters(scene_path, variants, camera)
        textures.update(view.textures)        # a map the hypotheses share is written once
        camera_view = camera_view or view.camera
        metals = list(dict.fromkeys(metals + [m["metal"] for m in view.materials
                                              if m.get("metal")]))
        hypotheses[label] = {"glb": base64.b64encode(view.glb).decode("ascii"),
                             "materials": view.materials, "lights": view.lights,
                             "display": view.display, "baked": view.baked_rod_weights,
                             "sky": view.sky}
    if not hypotheses:
        raise SceneError(f"no hypothesis of {variant_set!r} has lights the viewer shows "
                         f"({'; '.join(f'{k}: {v}' for k, v in missing.items())})"
                         + ("" if bake else "; the sky needs the light bake"),
                         file=str(scene_path))
    width, height = size
    data = {"hypotheses": hypotheses, "textures": textures, "camera": camera_view,
            "width": width, "height": height,
            "eye_height_m": EYE_HEIGHT_M, "flicker_hz": FLICKER_HZ}
    import html

    options = "".join(f'<option value="{html.escape(n)}">{html.escape(n)}</option>'
                      for n in hypotheses)
    note = ("Not in the viewer: " + "; ".join(f"{html.escape(n)} ({html.escape(why)})"
                                              for n, why in missing.items()) + ".") \
        if missing else ""
    if metals:
        note += (f" The layered metals ({', '.join(html.escape(m) for m in metals)}) are "
                 "shown as plain metals of their normal-incidence colour, reflecting the "
                 "baked light from their mirror direction (a linear model of it at each "
                 "vertex); their coat's glint is not shown.")
    with output as stage:
        _bundle(stage)
        (stage / "scenes.js").write_text("window.LIGHTSIM_VIEW = "
                                         + json.dumps(data).replace("</", "<\\/") + ";\n")
        (stage / "index.html").write_text(_PAGE.format(
            title=html.escape(f"{Path(scene_path).name}: lightsim viewer"), options=options,
            width=width, height=height, missing=note))
    return {"hypotheses": list(hypotheses), "missing": missing, "metals": metals,
            "out": str(output.folder)}
