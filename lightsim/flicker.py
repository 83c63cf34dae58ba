"""Flicker over time: the frames of a candlelit room as its flames flicker, from one render a
flame.

Light transport is linear in each source's emission, so a frame in which flame k burns at
``s_k(t)`` times its mean intensity is exactly ``B_0 + sum_k s_k(t) B_k``: ``B_k`` the render
with flame k alone at its mean, ``B_0`` with every other light (sky, lamps that do not flicker)
and no flame. Every channel of a render is linear in the light (XYZ, scotopic, cone
excitations, the lux on the paintings), so K + 1 renders of the one scene give any number of
frames at the renders' noise, and the noise is the same in every frame: the animation shows
the flicker, not the noise shimmering. (The standard error of a frame combines the bases' in
quadrature.)

The series are the abacus's seeded flicker generators (:meth:`abacus.source.Source.flicker`),
one seed a flame (the study's seed and the flame's rank among the scene's flames), sampled at
``SERIES_RATE_HZ`` and averaged over each frame's interval, as an eye or a camera integrates
them. The visitor's images are tone-mapped under one adaptation, that of the mean frame: the
eye adapts over seconds to minutes, not to a flicker of a few hertz.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import logging
from pathlib import Path

import numpy as np

__all__ = ["SERIES_RATE_HZ", "flickering_lights", "flicker_series", "render_flicker"]

LOGGER = logging.getLogger(__name__)

SERIES_RATE_HZ = 240.0
"""Rate the flicker series are generated at before averaging into frames (above twice the
highest frequency of every regime of :mod:`abacus.flicker`)."""


def flickering_lights(scene_path, variants=None, camera=None) -> tuple[list, list]:
    """(``[(light prim path, abacus Source)]`` of the lights whose abacus entry flickers, in
    prim-path order; the prim paths of the other lights)."""
    import abacus
    from lightsim.usd.stage import open_stage
    from lightsim.usd.translate import translate_stage

    translation = translate_stage(open_stage(scene_path, variants), camera)
    found, others = [], []
    for light in translation.lights:
        name = light.get("abacus_source")
        if name and name in abacus.names() and abacus.get(name).flicker_regime:
            found.append((light["prim"], abacus.get(name)))
        else:
            others.append(light["prim"])
    return sorted(found, key=lambda item: item[0]), sorted(others)


def flicker_series(lights, duration_s: float, fps: float, seed: int = 0) -> np.ndarray:
    """(n_frames, K) relative intensity of each light in each frame (mean 1 over a long
    series), each the average of its generator's series over the frame's interval."""
    n_frames = int(round(duration_s * fps))
    if n_frames < 1:
        raise ValueError(f"{duration_s:g} s at {fps:g} frames a second is no frame")
    per_frame = SERIES_RATE_HZ / fps
    samples = int(np.ceil(n_frames * per_frame))
    columns = []
    for rank, (_, source) in enumerate(lights):
        series = source.flicker(samples / SERIES_RATE_HZ, SERIES_RATE_HZ,
                                seed=int(seed) * 1000 + rank)
        edges = np.round(np.arange(n_frames + 1) * per_frame).astype(int)
        columns.append([series[a:b].mean() for a, b in zip(edges[:-1], edges[1:])])
    return np.array(columns).T.reshape(n_frames, len(lights))


def _basis(scene_path, variants, camera, settings, scales, cache: Path, progress):
    """(channels, painting extras, record) of one basis render, cached in ``cache``."""
    from dataclasses import replace

    from lightsim.render import _painting_channels, render_channels

    basis_settings = replace(settings, emitter_scales=scales)
    key = hashlib.sha256(json.dumps([str(scene_path), variants, camera,
                                     basis_settings.__dict__], sort_keys=True,
                                    default=str).encode()).hexdigest()
    if cache.is_file():
        try:
            with np.load(cache, allow_pickle=False) as saved:
                if str(saved["key"]) == key:
                    extra = {k[6:]: saved[k] for k in saved.files if k.startswith("extra:")}
                    return saved["channels"], extra, json.loads(str(saved["record"]))
        except Exception as error:      # a damaged cache is rendered again
            LOGGER.warning("discarding %s (%s)", cache, error)
    channels, record = render_channels(scene_path, variants, camera, basis_settings, progress,
                                       guides=True)
    extra = _painting_channels(scene_path, variants, camera, basis_settings, record)
    from lightsim.atomic import atomic_path

    with atomic_path(cache, suffix=".npz") as tmp:
        np.savez(tmp, channels=channels, key=key, record=json.dumps(record, default=str),
                 **{f"extra:{k}": v for k, v in extra.items()})
    return channels, extra, record


def render_flicker(scene_path, out_dir, variants: dict | None = None, camera: str | None = None,
                   settings=None, duration_s: float = 4.0, fps: float = 12.0, seed: int = 0,
                   force: bool = False, progress: bool = False, denoise: bool = True) -> dict:
    """Render the flicker of a scene's flames as EXR frames, an animation of what a visitor
    sees, and the lux on each painting over time.

    Writes into ``out_dir``: ``NAME_tFFFF.exr`` (absolute frames, as ``lightsim render``'s),
    ``NAME.webp`` (animated, the visitor's view), ``NAME_lux.csv`` and ``NAME_lux.png`` (lux on
    each painting, frame by frame), ``NAME_flicker.json``, as one set
    (:class:`lightsim.output.OutputSet`). The bases are cached in the folder
    (``.NAME.basis-K.npz``), so an interrupted run resumes from the finished ones.

    Raises
    ------
    SceneError
        No light of the scene flickers; bad scene or parameters.
    """
    from lightsim.errors import SceneError
    from lightsim.exr import write_render_exr
    from lightsim.output import OutputSet
    from lightsim.render import RenderSettings, output_name

    settings = settings or RenderSettings()
    variants = dict(variants or {})
    lights, others = flickering_lights(scene_path, variants, camera)
    if not lights:
        raise SceneError("no light of the scene flickers (give it flames: abacus entries with "
                         "a flicker regime)", file=str(scene_path))
    try:
        series = flicker_series(lights, duration_s, fps, seed)
    except ValueError as error:
        raise SceneError(str(error), parameter="--duration / --fps") from None
    name = output_name(scene_path, variants)
    frames = [f"{name}_t{f:04d}.exr" for f in range(len(series))]
    products = frames + [f"{name}.webp", f"{name}_lux.csv", f"{name}_lux.png",
                         f"{name}_flicker.json"]
    output = OutputSet(out_dir, products, force)
    flames = [prim for prim, _ in lights]
    with output as stage:
        off = {prim: 0.0 for prim in flames}
        bases = [_basis(scene_path, variants, camera, settings, {**off, prim: 1.0},
                        output.folder / f".{name}.basis-{k}.npz", progress)
                 for k, prim in enumerate(flames, 1)]
        if others:          # the lights that do not flicker, all flames out
            bases.insert(0, _basis(scene_path, variants, camera, settings, off,
                                   output.folder / f".{name}.basis-0.npz", progress))
        else:               # nothing but flames: the constant term is black
            zero = np.zeros_like(bases[0][0])
            zero[..., 8:] = bases[0][0][..., 8:]
            bases.insert(0, (zero, {k: (v if k == "painting.id" else np.zeros_like(v))
                                    for k, v in bases[0][1].items()}, bases[0][2]))
        record = _write(stage, name, bases, series, lights, len(flames) + bool(others),
                        duration_s, fps, seed, frames, denoise, write_render_exr)
    for k in range(len(bases)):
        (output.folder / f".{name}.basis-{k}.npz").unlink(missing_ok=True)
    return record


def _frame(bases, weights):
    """Channels (H, W, C) of a frame: the bases weighted, the standard error in quadrature."""
    channels = sum(w * b[0] for w, b in zip(weights, bases)).astype(np.float32)
    channels[..., 7] = np.sqrt(sum((w * b[0][..., 7].astype(np.float64)) ** 2
                                   for w, b in zip(weights, bases)))
    channels[..., 8:] = bases[0][0][..., 8:]                # the guides are geometry
    extra = {"painting.id": bases[0][1].get("painting.id")}
    if "painting.E" in bases[0][1]:
        extra["painting.E"] = sum(w * b[1]["painting.E"] for w, b in zip(weights, bases))
    return channels, {k: v for k, v in extra.items() if v is not None}


def _write(stage, name, bases, series, lights, renders, duration_s, fps, seed, frames,
           denoise, write_render_exr) -> dict:
    from PIL import Image

    from lightsim.atomic import atomic_path, write_text_atomic
    from lightsim.mitsuba.guides import GUIDE_CHANNELS
    from lightsim.perception.display import encode_display, visitor_display
    from lightsim.perception.models import estimate_adaptation

    record = bases[0][2]
    mean_channels, mean_extra = _frame(bases, [1.0] + list(series.mean(axis=0)))
    adaptation = estimate_adaptation(mean_channels[..., :3].astype(np.float64),
                                     mean_channels[..., 3].astype(np.float64), "centre", None,
                                     mean_extra.get("painting.id"))
    paintings = record.get("paintings", [])
    lux_rows, images = [], []
    for f, weights in enumerate(series):
        channels, extra = _frame(bases, [1.0] + list(weights))
        provenance = {k: record.get(k) for k in ("scene", "variants", "camera", "resolution",
                                                 "spp", "seed", "mitsuba_variant")}
        provenance.update(frame=f, time_s=f / fps, flicker=dict(zip(
            [p for p, _ in lights], (float(w) for w in weights))))
        extra_channels = dict(extra)
        extra_channels["Y.stderr"] = channels[..., 7]
        extra_channels.update({g: channels[..., 8 + k] for k, g in enumerate(GUIDE_CHANNELS)})
        write_render_exr(stage / frames[f], channels[..., :3], provenance,
                         vision=channels[..., 3:7], extra=extra_channels)
        display, _ = visitor_display(channels[..., :3].astype(np.float64),
                                     channels[..., 3].astype(np.float64), "auto", adaptation,
                                     channels[..., 4:7].astype(np.float64),
                                     channels[..., 7], (channels[..., 8:11], channels[..., 11:14]),
                                     denoise, extra.get("painting.id"))
        images.append(Image.fromarray(encode_display(display), "RGB"))
        row = {"frame": f, "time_s": round(f / fps, 6)}
        for p in paintings:
            mask = extra.get("painting.id") == p["id"]
            row[p.get("title", p["prim"])] = (float(extra["painting.E"][mask].mean())
                                              if "painting.E" in extra and mask.any() else None)
        lux_rows.append(row)
    with atomic_path(stage / f"{name}.webp", suffix=".webp") as tmp:
        images[0].save(tmp, format="WEBP", save_all=True, append_images=images[1:],
                       duration=int(round(1000 / fps)), loop=0, lossless=True)
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(lux_rows[0]))
    writer.writeheader()
    writer.writerows(lux_rows)
    write_text_atomic(stage / f"{name}_lux.csv", buffer.getvalue())
    _plot_lux(stage / f"{name}_lux.png", lux_rows, series, lights, fps)
    summary = {"scene": record.get("scene"), "variants": record.get("variants"),
               "camera": record.get("camera"), "frames": len(series), "fps": fps,
               "duration_s": duration_s, "seed": seed, "series_rate_hz": SERIES_RATE_HZ,
               "renders": renders, "spp": record.get("spp"),
               "adaptation_cd_m2": adaptation.photopic_cd_m2,
               "lights": [{"prim": p, "abacus_source": s.name, "regime": s.flicker_regime,
                           "seed": int(seed) * 1000 + k,
                           "relative_intensity": [float(v) for v in series[:, k]]}
                          for k, (p, s) in enumerate(lights)],
               "lux": lux_rows}
    write_text_atomic(stage / f"{name}_flicker.json", json.dumps(summary, indent=2) + "\n")
    return summary


def _plot_lux(path: Path, rows, series, lights, fps) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from lightsim.atomic import atomic_path

    t = np.array([r["time_s"] for r in rows])
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 5.5), dpi=100, sharex=True)
    for title in [k for k in rows[0] if k not in ("frame", "time_s")]:
        values = [r[title] for r in rows]
        if all(v is not None for v in values):
            top.plot(t, values, marker=".", label=title)
    top.set_ylabel("illuminance on the painting (lx)")
    top.legend(fontsize=8)
    top.set_title(f"flicker, {len(rows)} frames at {fps:g} frames/s", fontsize=10)
    for k, (prim, source) in enumerate(lights):
        bottom.plot(t, series[:, k], lw=1, label=f"{prim.rsplit('/', 2)[-2]} ({source.name})")
    bottom.set_ylabel("relative intensity")
    bottom.set_xlabel("time (s)")
    bottom.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)
