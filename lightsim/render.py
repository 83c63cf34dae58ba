"""The main job: a USD stage rendered spectrally to an absolute EXR, a display PNG and a JSON.

Rendering runs in passes of at most ``pass_spp`` samples per pixel, each with its own seed; the
running sum is checkpointed after every pass so that an interrupted render resumes where it
stopped, and a progress bar shows the ETA on a terminal.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import platform
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lightsim.atomic import atomic_path, write_text_atomic
from lightsim.display import write_display_png
from lightsim.errors import SceneError
from lightsim.exr import write_render_exr
from lightsim.output import OutputSet

__all__ = ["QUALITY_PRESETS", "RenderSettings", "RenderResult", "view_noise", "output_name",
           "render_xyz", "render_channels", "render_scene", "input_digest"]

LOGGER = logging.getLogger(__name__)

MAX_RESOLUTION = 16384


QUALITY_PRESETS = {
    "preview": {"noise": 0.08, "spp": 256},
    "final": {"noise": 0.02, "spp": 16384},
}
"""``--quality`` presets: target view noise (fraction) and the sample cap."""


@dataclass
class RenderSettings:
    """Sampling settings of a render.

    Attributes
    ----------
    spp : int
        Samples per pixel; with ``noise`` or ``time_budget_s``, the most that are taken.
    resolution : (int, int) or None
        (width, height) in pixels; the camera aperture's aspect at 640 px wide by default.
    seed : int
        Base seed; pass k uses ``seed * 1000003 + k``.
    max_depth : int
        Longest path (Mitsuba's ``max_depth``; -1, the default, for unbounded paths ended by
        Russian roulette: a closed room's interreflections are not cut short).
    rr_depth : int
        Depth from which Russian roulette may end a path.
    rr_threshold : float or None
        Russian roulette of the JIT variants' integrator: a path whose throughput has fallen
        below this survives with probability throughput / rr_threshold, so survivors carry
        rr_threshold and none is boosted above it (None: Mitsuba's rule, survival =
        throughput up to 0.95 from ``rr_depth`` on, which boosts the few survivors of a dim
        room 30-1000 times). The scalar variants' ``path`` always uses Mitsuba's rule.
    pass_spp : int
        Samples per pixel per pass (checkpoint and noise-estimate granularity).
    rfilter : str
        Mitsuba reconstruction filter. ``box`` by default: each sample lands in one pixel, so
        pixel errors are independent, as a denoiser assumes (a Gaussian splat correlates them
        into blobs of 2-3 pixels that Open Image Denoise keeps as detail: on the camerino's
        wall it removed 9 % of the noise, against 83 % with ``box``).
    noise : float or None
        Stop when the view noise (median over the lit pixels of the relative standard error of
        luminance, estimated from the passes) reaches this fraction.
    time_budget_s : float or None
        Stop before a pass would end past this many seconds of rendering.
    emitter_scales : dict or None
        ``{light prim path: factor}`` multiplying those lights' emission (a flame's flicker at
        one instant, 0 to turn a light off), in the render and in its painting probe.
    """

    spp: int = 64
    resolution: tuple[int, int] | None = None
    seed: int = 0
    max_depth: int = -1
    rr_depth: int = 5
    rr_threshold: float | None = 0.05
    pass_spp: int = 16
    rfilter: str = "box"
    noise: float | None = None
    time_budget_s: float | None = None
    emitter_scales: dict | None = None

    def validate(self):
        if self.spp < 1:
            raise SceneError(f"--spp {self.spp} must be at least 1")
        if self.max_depth == 0 or self.max_depth < -1:
            raise SceneError(f"--max-depth {self.max_depth} must be -1 or at least 1")
        if self.rr_depth < 1:
            raise SceneError(f"rr_depth {self.rr_depth} must be at least 1")
        if self.rr_threshold is not None and not (np.isfinite(self.rr_threshold)
                                                  and 0 < self.rr_threshold <= 1):
            raise SceneError(f"--rr-threshold {self.rr_threshold:g} must be within (0, 1] "
                             "(or 0 for Mitsuba's roulette)")
        if self.resolution is not None:
            w, h = self.resolution
            if not (1 <= w <= MAX_RESOLUTION and 1 <= h <= MAX_RESOLUTION):
                raise SceneError(f"--resolution {w}x{h} must be within 1..{MAX_RESOLUTION}")
        if not 0 <= self.seed < 2**31:
            raise SceneError(f"--seed {self.seed} must be within 0..2^31-1")
        if self.noise is not None and not (np.isfinite(self.noise) and 0 < self.noise < 1):
            raise SceneError(f"--noise {self.noise:g} must be a fraction within (0, 1), "
                             "e.g. 2% or 0.02")
        if self.time_budget_s is not None and not (np.isfinite(self.time_budget_s)
                                                   and self.time_budget_s > 0):
            raise SceneError(f"--time-budget {self.time_budget_s:g} s must be positive")

    @property
    def adaptive(self) -> bool:
        return self.noise is not None or self.time_budget_s is not None


def view_noise(mean: np.ndarray, stderr: np.ndarray) -> float:
    """Median relative standard error over the lit pixels (mean above 1e-3 of the view's
    mean): the view noise that ``--noise`` aims at."""
    lit = mean > 1e-3 * max(float(np.mean(mean)), 1e-30)
    if not lit.any():
        return float("inf")
    return float(np.median(stderr[lit] / mean[lit]))


@dataclass
class RenderResult:
    """What a render produced: file paths, the XYZ image and its record."""

    exr: Path | None
    png: Path | None
    json: Path | None
    xyz: np.ndarray
    record: dict = field(default_factory=dict)


def output_name(scene_path: str | os.PathLike, variants: dict) -> str:
    """``stem`` plus ``__set-name`` per variant selection, sorted by set name."""
    name = Path(scene_path).stem
    for set_name in sorted(variants):
        name += f"__{set_name}-{variants[set_name]}"
    return name


def _versions() -> dict:
    from importlib.metadata import PackageNotFoundError, version

    found = {}
    for package in ("mitsuba", "drjit", "usd-core", "colour-science", "openexr", "lightsim"):
        try:
            found[package] = version(package)
        except PackageNotFoundError:
            found[package] = None
    found["python"] = platform.python_version()
    return found


def render_xyz(scene_path, variants: dict | None = None, camera: str | None = None,
               settings: RenderSettings | None = None, progress: bool = False,
               checkpoint: Path | None = None, on_pass=None):
    """Render a USD file to absolute CIE XYZ; see :func:`render_channels` for the parameters.

    Returns
    -------
    xyz : (H, W, 3) float32, cd/m^2
    record : dict
    """
    channels, record = render_channels(scene_path, variants, camera, settings, progress,
                                       checkpoint, on_pass, vision=False)
    return channels[..., :3], record


def input_digest(scene_path, info) -> str:
    """sha256 of the scene file and every layer and asset it uses (textures included), so that
    a checkpoint of a changed input is never resumed."""
    digest = hashlib.sha256()
    paths = {str(Path(scene_path).resolve())}
    for layer in info.stage.GetUsedLayers():
        if layer.realPath:
            paths.add(layer.realPath)
    for prim in info.stage.Traverse():
        for attribute in prim.GetAttributes():
            value = attribute.Get() if attribute.GetTypeName() == "asset" else None
            if value is not None and getattr(value, "resolvedPath", ""):
                paths.add(value.resolvedPath)
    for path in sorted(paths):
        digest.update(path.encode())
        try:
            digest.update(Path(path).read_bytes())
        except OSError:
            digest.update(b"<unreadable>")
    return digest.hexdigest()


def render_channels(scene_path, variants: dict | None = None, camera: str | None = None,
                    settings: RenderSettings | None = None, progress: bool = False,
                    checkpoint: Path | None = None, on_pass=None, vision: bool = True,
                    guides: bool = False):
    """Render a USD file to absolute vision channels (``lightsim.mitsuba.film``), in one pass
    over the scene per batch of samples.

    With ``vision`` False only X, Y, Z are rendered (Mitsuba's ``hdrfilm``; the other channels
    stay zero). With ``settings.noise`` or ``settings.time_budget_s`` the render stops when the
    view noise reaches the target or the budget would be exceeded, whichever comes first
    (``settings.spp`` stays the cap). Stages with ``PortalLight`` openings are rendered with
    :mod:`lightsim.mitsuba.interior`.

    Parameters
    ----------
    scene_path : path-like
        USD stage; never modified.
    variants : dict, optional
        Variant selections ``{set: name}``.
    camera : str, optional
        Camera prim path.
    settings : RenderSettings, optional
    progress : bool
        Show progress (a bar on a terminal, a line every few seconds otherwise).
    checkpoint : Path, optional
        File to save the running sums to after each pass, and to resume from; it carries a
        digest of the scene, every layer and asset it uses, and the settings.
    on_pass : callable, optional
        ``on_pass(xyz_cd_m2, spp)`` with each pass's own (H, W, 3) XYZ image, e.g. to estimate
        the Monte Carlo variance from independent passes.
    guides : bool
        Also render the denoiser's feature images (:mod:`lightsim.mitsuba.guides`).

    Returns
    -------
    channels : (H, W, 8) float32, or (H, W, 14) with ``guides``
        ``VISION_CHANNELS`` (X, Y, Z in cd/m^2, scotopic Y in scotopic cd/m^2, cone L, M, S),
        then the standard error of Y (cd/m^2, from the spread of the passes; 0 with one pass),
        then ``GUIDE_CHANNELS``.
    record : dict
        Provenance, translation facts and the sampling outcome (``sampling``).
    """
    from lightsim.mitsuba.film import VISION_CHANNELS, channels_film
    from lightsim.mitsuba.interior import assemble
    from lightsim.mitsuba.spectra import LUMINANCE_PER_FILM_Y
    from lightsim.mitsuba.variant import mitsuba
    from lightsim.progress import PassProgress
    from lightsim.usd.evidence import evidence_listing
    from lightsim.usd.stage import open_stage
    from lightsim.usd.translate import sensor_dict, translate_stage

    settings = settings or RenderSettings()
    settings.validate()
    mi, choice = mitsuba()
    t0 = time.perf_counter()
    info = open_stage(scene_path, variants)
    translation = translate_stage(info, camera, emitter_scales=settings.emitter_scales)
    width, height = settings.resolution or translation.camera.default_resolution()
    try:
        scene_dict, integrator = assemble(translation.scene, translation.portals,
                                          settings.max_depth, settings.rr_depth,
                                          settings.rr_threshold)
    except ValueError as error:
        raise SceneError(str(error), file=str(scene_path)) from None
    if vision:
        film, efficacies = channels_film(width, height, settings.rfilter)
    else:
        film, efficacies = None, np.array([LUMINANCE_PER_FILM_Y] * 3)
    scene_dict["sensor"] = sensor_dict(translation.camera, width, height, settings.pass_spp,
                                       settings.rfilter, film=film)
    try:
        scene = mi.load_dict(scene_dict)
    except RuntimeError as error:
        raise SceneError(f"Mitsuba rejected the translated scene: {error}",
                         file=str(scene_path)) from None
    t_translate = time.perf_counter() - t0

    key = hashlib.sha256(json.dumps(
        [input_digest(scene_path, info), variants or {}, camera, settings.__dict__,
         choice.variant, vision], sort_keys=True, default=str).encode()).hexdigest()
    n_channels = len(VISION_CHANNELS)
    total = np.zeros((height, width, n_channels), dtype=np.float64)
    total_y2 = np.zeros((height, width), dtype=np.float64)
    done = passes = 0
    resumed = False
    if checkpoint is not None and checkpoint.is_file():
        try:
            with np.load(checkpoint) as saved:
                if str(saved["key"]) == key and saved["sum"].shape == total.shape:
                    total, total_y2 = saved["sum"].astype(np.float64), saved["sum_y2"]
                    done, passes, resumed = int(saved["spp"]), int(saved["passes"]), True
                    LOGGER.warning("resuming %s at %d spp", checkpoint, done)
                else:
                    LOGGER.warning("discarding %s: the scene, its assets or the settings "
                                   "changed since it was written", checkpoint)
        except Exception as error:      # zipfile, numpy and pickle raise their own types
            LOGGER.warning("discarding unreadable checkpoint %s (%s)", checkpoint, error)

    def noise_now():
        if passes < 2:
            return None
        mean = total[..., 1] / done * efficacies[1]
        variance = np.maximum(total_y2 / done - mean**2, 0.0) * passes / (passes - 1)
        return view_noise(mean, np.sqrt(variance / passes))

    stopped = "spp"
    t1 = time.perf_counter()
    pass_seconds = None
    with PassProgress(settings.spp, done, progress) as bar:
        while done < settings.spp:
            noise = noise_now()
            if settings.noise is not None and noise is not None and passes >= 4 \
                    and noise <= settings.noise:
                stopped = "noise"
                break
            count = min(settings.pass_spp, settings.spp - done)
            if settings.time_budget_s is not None and pass_seconds is not None and \
                    time.perf_counter() - t1 + pass_seconds * count > settings.time_budget_s:
                stopped = "time budget"
                break
            seed = int(settings.seed * 1000003 + passes) % 2**32
            bar.start_pass(count)
            t_pass = time.perf_counter()
            image = np.array(mi.render(scene, seed=seed, spp=int(count), integrator=integrator),
                             dtype=np.float64)[..., :n_channels if vision else 3]
            pass_seconds = (time.perf_counter() - t_pass) / count
            total[..., :image.shape[-1]] += image * count
            y = image[..., 1] * efficacies[1]
            total_y2 += y * y * count
            if on_pass is not None:
                on_pass(image[..., :3] * efficacies[:3], count)
            done += count
            passes += 1
            bar.end_pass(done, noise_now())
            if checkpoint is not None and done < settings.spp:
                with atomic_path(checkpoint, suffix=".npz") as tmp:
                    np.savez(tmp, sum=total, sum_y2=total_y2, spp=done, passes=passes, key=key)
    t_render = time.perf_counter() - t1
    scale = np.ones(n_channels)
    scale[:len(efficacies)] = efficacies
    channels = (total / done * scale).astype(np.float32)
    mean_y = channels[..., 1].astype(np.float64)
    if passes >= 2:
        variance = np.maximum(total_y2 / done - mean_y**2, 0.0) * passes / (passes - 1)
        stderr = np.sqrt(variance / passes)
    else:
        stderr = np.zeros_like(mean_y)
    channels = np.concatenate([channels, stderr[..., None].astype(np.float32)], axis=2)
    t_guides = time.perf_counter()
    if guides:
        from lightsim.mitsuba.guides import render_guides

        channels = np.concatenate([channels, render_guides(scene_dict, scene_dict["sensor"],
                                                           seed=settings.seed)], axis=2)
    t_guides = time.perf_counter() - t_guides
    achieved = view_noise(mean_y, stderr) if passes >= 2 else None
    sampling = {"spp": int(done), "passes": int(passes), "stopped_because": stopped,
                "resumed": resumed, "noise_statistic": "median over lit pixels of the "
                "relative standard error of luminance (from the spread of the passes)",
                "noise": achieved, "noise_target": settings.noise,
                "time_budget_s": settings.time_budget_s}
    if settings.noise is not None:
        sampling["noise_target_met"] = bool(achieved is not None and achieved <= settings.noise)
        if not sampling["noise_target_met"]:
            LOGGER.warning("noise target %.1f%% not met: %s after %d spp (%s)",
                           100 * settings.noise,
                           "unknown" if achieved is None else f"{100 * achieved:.1f}%", done,
                           stopped)
    xyz = channels[..., :3]
    luminance = xyz[..., 1]
    record = {
        "scene": str(scene_path),
        "variants": dict(variants or {}),
        "camera": translation.camera.prim_path,
        "resolution": [int(width), int(height)],
        "fov_x_deg": float(translation.camera.fov_x_deg),
        "spp": int(done),
        "seed": int(settings.seed),
        "max_depth": int(settings.max_depth),
        "rr_depth": int(settings.rr_depth),
        "rr_threshold": settings.rr_threshold,
        "integrator": "path" if integrator is None else integrator.to_string(),
        "sampling": sampling,
        "mitsuba_variant": choice.variant,
        "llvm": choice.llvm_path,
        "versions": _versions(),
        "meters_per_unit": info.meters_per_unit,
        "up_axis": info.up_axis,
        "counts": translation.counts,
        "lights": translation.lights,
        "evidence": evidence_listing(info.stage),
        "warnings": [{"prim": p, "message": m} for p, m in translation.warnings],
        "seconds": {"translate": round(t_translate, 3), "render": round(t_render, 3),
                    "guides": round(t_guides, 3)},
        "luminance_cd_m2": {
            "mean": float(np.mean(luminance)),
            "median": float(np.median(luminance)),
            "p01": float(np.percentile(luminance, 1)),
            "p99": float(np.percentile(luminance, 99)),
            "max": float(np.max(luminance)),
        },
    }
    if vision:
        record["scotopic_luminance_cd_m2"] = {"mean": float(np.mean(channels[..., 3]))}
    if not np.all(np.isfinite(channels)):
        LOGGER.warning("the render has %d non-finite pixels",
                       int(np.sum(~np.isfinite(channels))))
    return channels, record


def _painting_channels(scene_path, variants, camera, settings, record) -> dict:
    """``painting.id`` and ``painting.E`` (lux) channels; lists the paintings in ``record``."""
    from lightsim.paintings import painting_ids, painting_illuminance
    from lightsim.usd.stage import open_stage
    from lightsim.usd.translate import translate_stage

    info = open_stage(scene_path, variants)
    translation = translate_stage(info, camera)
    width, height = record["resolution"]
    ids, listing = painting_ids(info, translation, width, height)
    record["paintings"] = listing
    if not listing:
        return {}
    illuminance, white_xy = painting_illuminance(scene_path, variants, camera, settings, ids,
                                                 spp=max(4, min(record["spp"] // 4, 256)))
    record["illuminant_xy"] = white_xy
    for entry in listing:
        mask = ids == entry["id"]
        entry["illuminance_lx"] = {"mean": float(illuminance[mask].mean()),
                                   "p95": float(np.percentile(illuminance[mask], 95))}
    return {"painting.id": ids, "painting.E": illuminance}


def _white_balanced(xyz: np.ndarray, white_xy) -> np.ndarray:
    """XYZ adapted (CAT16, the CIECAM16 degree at the view's log-average luminance) from the
    light on the paintings to D65: daylight looks white, candlelight stays warm."""
    from lightsim.perception.cat16 import adapt_incompletely, degree_of_adaptation

    if white_xy is None:
        return xyz
    x, y = white_xy
    adapting = float(np.exp(np.mean(np.log(np.clip(xyz[..., 1], 1e-9, None)))))
    return adapt_incompletely(xyz, (x / y, 1.0, (1 - x - y) / y),
                       degree_of_adaptation(adapting)).astype(np.float32)


def render_scene(scene_path, out_dir, variants: dict | None = None, camera: str | None = None,
                 settings: RenderSettings | None = None, force: bool = False,
                 progress: bool = False) -> RenderResult:
    """Render a stage and write ``NAME.exr``, ``NAME.png`` and ``NAME.json`` in ``out_dir``.

    Existing outputs are kept unless ``force``; the three are written as a set
    (:class:`lightsim.output.OutputSet`), and an interrupted render resumes from its checkpoint
    (``.NAME.checkpoint.npz``, keyed by a digest of every input; ``force`` discards it).

    Raises
    ------
    OutputExistsError
        An output exists and ``force`` is False (checked before rendering).
    SceneError
        Invalid scene or parameters; nothing is written.
    """
    variants = dict(variants or {})
    name = output_name(scene_path, variants)
    output = OutputSet(out_dir, [f"{name}.{ext}" for ext in ("exr", "png", "json")], force)
    paths = {ext: output.folder / f"{name}.{ext}" for ext in ("exr", "png", "json")}
    checkpoint = output.folder / f".{name}.checkpoint.npz"
    with output as stage:
        if force:                   # under the lock: never another running render's
            checkpoint.unlink(missing_ok=True)
        channels, record = render_channels(scene_path, variants, camera, settings, progress,
                                           checkpoint, guides=True)
        xyz = channels[..., :3]
        extra = _painting_channels(scene_path, variants, camera, settings or RenderSettings(),
                                   record)
        record["outputs"] = {k: str(v) for k, v in paths.items()}
        provenance = {k: record.get(k) for k in ("scene", "variants", "camera", "resolution",
                                                 "fov_x_deg", "spp", "seed", "max_depth",
                                                 "mitsuba_variant", "versions", "illuminant_xy")}
        extra["Y.stderr"] = channels[..., 7]
        from lightsim.mitsuba.guides import GUIDE_CHANNELS

        extra.update({name: channels[..., 8 + k] for k, name in enumerate(GUIDE_CHANNELS)})
        write_render_exr(stage / paths["exr"].name, xyz, provenance, vision=channels[..., 3:7],
                         extra=extra)
        from lightsim.exr import xyz_to_rec709

        record["display"] = write_display_png(
            stage / paths["png"].name,
            xyz_to_rec709(_white_balanced(xyz, record.get("illuminant_xy"))), xyz[..., 1],
            metadata={"scene": record["scene"], "variants": record["variants"]})
        write_text_atomic(stage / paths["json"].name,
                          json.dumps(record, indent=2, sort_keys=True) + "\n")
    checkpoint.unlink(missing_ok=True)
    return RenderResult(paths["exr"], paths["png"], paths["json"], xyz, record)
