"""``lightsim capture run SESSION.yaml --out DIR``: a capture session to a painting asset.

A session file (YAML or JSON; paths relative to it) names the painting and its capture::

    painting: {title: "Alfonso I d'Este", size_mm: [984, 1270], support: canvas,
               varnish: true}         # false: a matte surface (the asset has no coat)
    rig: rig.json                 # a rig manifest (capture_pipeline.ps.manifest), or
    # dataset: diligent/          # a DiLiGenT-layout folder (distant lights), or
    # tiles:                      # a painting shot in tiles, each a rig or a dataset
    #   - {rig: tile_00/rig.json, offset_px: [0, 0]}
    #   - {rig: tile_01/rig.json, offset_px: [5800, 0]}
    # mosaic: {model: similarity, blend: feather}
    flat: flat/                   # optional: flat-target frames, one per light
    photometric_stereo: {method: near, materials: 1, memory: 6GB, flat_mode: radiometric}
    integration: {method: lsq}
    asset: {step: 1, decimate: null, panel_mm: null}

and the stages (:data:`STAGES`) run in order, each into its own folder of ``DIR`` with its
``report.json``: ``lights`` (with ``dataset: frames/`` and ``lights: {chrome_sphere: [images,
one per frame], circle: [cx, cy, r]}``: the light directions from a mirror ball), ``colour``
(when the session has ``colour: {chart: chart.tiff, corners:
[[x, y] x 4], transfer: linear}``: a profile from the chart, the frames through it into linear
sRGB), ``ps`` (photometric stereo; of each tile into ``ps/tile_KK/`` when the session has
tiles), ``mosaic`` (the tiles' maps registered and composed, :mod:`capture_pipeline.mosaic`;
only with tiles), ``integration`` (depth, of the mosaic's normals with tiles), ``asset`` (USD and
glTF), ``preview`` (a sheet of albedo, normals, shaded relief and the asset's thumbnail). The
maps pass between them through :mod:`capture_pipeline.maps`.

Each stage records a key (a digest of its parameters, its input files and the keys of the
stages before it) in ``.stage.json`` once it has finished: a rerun keeps every stage whose key
still holds and runs the rest, so changing the integration method reruns integration, asset
and preview but not photometric stereo, and an interrupted stage resumes where its own
command would (the tiled photometric stereo keeps its finished bands). A stage that fails
raises :class:`StageError` naming the stage and the file; the stages before it stay.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import time
from pathlib import Path

import numpy as np

__all__ = ["STAGES", "StageError", "read_session", "run_session"]

SESSION_KEYS = {"painting", "rig", "dataset", "tiles", "lights", "flat", "colour",
                "photometric_stereo", "mosaic", "integration", "asset"}


class StageError(ValueError):
    """A stage of a session could not run: the message names the stage and the file."""


def _fail(path, message: str):
    raise ValueError(f"{path}: {message}")


def _numbers():
    """(section, key) -> the range check (:mod:`lightsim.ranges`) of each number a session may
    give."""
    from lightsim.ranges import count, number

    return {("painting", "ior"): number(1, 3), ("photometric_stereo", "ior"): number(1, 3),
            ("photometric_stereo", "materials"): count(1, 16),
            ("integration", "pixel_size_mm"): number(0, low_open=True),
            ("integration", "prior_crossover_px"): number(2, low_open=True),
            ("asset", "step"): count(1), ("asset", "decimate"): number(0, 1, low_open=True),
            ("asset", "panel_mm"): number(0, low_open=True)}


def _check_numbers(path: Path, session: dict) -> None:
    from capture_pipeline.ps.tiled import check_memory

    checks = {**_numbers(), **{(section, "memory"): check_memory
                               for section in ("photometric_stereo", "mosaic")}}
    for (section, key), check in checks.items():
        if key in session.get(section, {}):
            try:
                check(session[section][key])
            except ValueError as error:
                _fail(path, f"{section}.{key}: {error}")


def read_session(path) -> dict:
    """The session file, validated, with its paths made absolute.

    Raises
    ------
    ValueError
        Unreadable file, an unknown key, a missing painting size or support, no capture.
    """
    from capture_pipeline.specfile import read_spec_file

    path = Path(path)
    session = read_spec_file(path, "session file")
    if not isinstance(session, dict):
        _fail(path, "a session is a mapping with 'painting' and 'rig' (or 'dataset')")
    unknown = set(session) - SESSION_KEYS
    if unknown:
        _fail(path, f"unknown key(s) {sorted(unknown)}; a session has {sorted(SESSION_KEYS)}")
    painting = session.get("painting")
    if not isinstance(painting, dict):
        _fail(path, "'painting' must give size_mm: [W, H] and support: wood|canvas")
    size = painting.get("size_mm")
    try:
        size = [float(v) for v in size]
    except (TypeError, ValueError):
        size = None
    if size is None or len(size) != 2 or not all(v > 0 and v < float("inf") for v in size):
        _fail(path, f"painting.size_mm must be two positive lengths in mm, got {size!r}")
    from capture_pipeline.asset.painting import IOR_BY_SUPPORT

    if painting.get("support") not in IOR_BY_SUPPORT:
        _fail(path, f"painting.support must be one of {sorted(IOR_BY_SUPPORT)}")
    if not isinstance(painting.get("varnish", True), bool):
        _fail(path, f"painting.varnish must be true (a varnished painting, the default) or "
                    f"false (a matte surface), got {painting['varnish']!r}")
    if "tiles" in session:
        resolved_tiles = _read_tiles(path, session)
    elif ("rig" in session) == ("dataset" in session):
        _fail(path, "give one of 'rig' (a rig manifest), 'dataset' (a DiLiGenT folder) or "
                    "'tiles' (several captures of one painting, each a rig or a dataset)")
    for key in ("colour", "photometric_stereo", "mosaic", "integration", "asset"):
        if not isinstance(session.get(key, {}), dict):
            _fail(path, f"'{key}' must be a mapping of options")
    _check_numbers(path, session)
    resolved = dict(session, painting={**painting, "size_mm": size})
    if "lights" in session:
        lights = session["lights"]
        if "dataset" not in session or not isinstance(lights, dict) or \
                not lights.get("chrome_sphere"):
            _fail(path, "'lights' needs 'dataset' (the frames, filenames.txt) and "
                        "lights.chrome_sphere: the sphere's image under each light, in order")
        spheres = [(path.parent / str(name)).resolve() for name in lights["chrome_sphere"]]
        missing = [str(p) for p in spheres if not p.is_file()]
        if missing:
            _fail(path, f"lights.chrome_sphere: {missing[0]} does not exist")
        resolved["lights"] = {**lights, "chrome_sphere": [str(p) for p in spheres]}
    if "tiles" in session:
        resolved["tiles"] = resolved_tiles
    if "colour" in session:
        rigs = "rig" in session or ("tiles" in session and all("rig" in t for t in
                                                                resolved_tiles))
        if not rigs or "chart" not in session["colour"]:
            _fail(path, "a colour stage needs 'rig' (its frames) and colour.chart (a "
                        "ColorChecker Classic shot with the same camera)")
        chart = (path.parent / str(session["colour"]["chart"])).resolve()
        if not chart.is_file():
            _fail(path, f"colour.chart: {chart} does not exist")
        resolved["colour"] = {**session["colour"], "chart": str(chart)}
    for key in ("rig", "dataset", "flat"):
        if session.get(key) is not None:
            target = (path.parent / str(session[key])).resolve()
            if not target.exists():
                _fail(path, f"{key}: {target} does not exist")
            resolved[key] = str(target)
    resolved["path"] = str(path.resolve())
    return resolved


def _read_tiles(path: Path, session: dict) -> list:
    """The session's tiles, each ``{rig: FILE}`` or ``{dataset: FOLDER}`` with ``offset_px:
    [x, y]`` (where the stand put it), paths made absolute."""
    from capture_pipeline.mosaic.compose import BLENDS
    from capture_pipeline.mosaic.registration import MODELS

    tiles = session["tiles"]
    if "rig" in session or "dataset" in session or "lights" in session:
        _fail(path, "with 'tiles', give each tile its 'rig' or 'dataset' (and no top-level "
                    "'rig', 'dataset' or 'lights')")
    if not isinstance(tiles, list) or len(tiles) < 2:
        _fail(path, "'tiles' must list at least two captures: {rig: FILE, offset_px: [x, y]}")
    resolved = []
    for index, tile in enumerate(tiles):
        if not isinstance(tile, dict) or ("rig" in tile) == ("dataset" in tile):
            _fail(path, f"tile {index}: give one of 'rig' or 'dataset', and 'offset_px'")
        try:
            offset = [float(v) for v in tile.get("offset_px")]
        except (TypeError, ValueError):
            offset = []
        if len(offset) != 2:
            _fail(path, f"tile {index}: 'offset_px' must be [x, y], the stand's offset in "
                        "pixels of the first tile")
        kind = "rig" if "rig" in tile else "dataset"
        target = (path.parent / str(tile[kind])).resolve()
        if not target.exists():
            _fail(path, f"tile {index}: {kind}: {target} does not exist")
        resolved.append({kind: str(target), "offset_px": offset})
    options = session.get("mosaic", {})
    if isinstance(options, dict):
        if options.get("model", "similarity") not in MODELS:
            _fail(path, f"mosaic.model: choose one of {sorted(MODELS)}")
        if options.get("blend", "feather") not in BLENDS:
            _fail(path, f"mosaic.blend: choose one of {list(BLENDS)}")
    return resolved


def _captures(session: dict) -> list:
    """(subfolder, capture) per capture: one ("", session) or one per tile."""
    if "tiles" in session:
        return [(f"tile_{k:02d}", tile) for k, tile in enumerate(session["tiles"])]
    return [("", session)]


def _maps_stage(session: dict) -> str:
    """The stage whose folder holds the painting's maps: the mosaic of tiles, or ps."""
    return "mosaic" if "tiles" in session else "ps"


def _file_digest(path: Path, hasher) -> None:
    """Small files by content; frames (they can be 100 MP each) by size and mtime."""
    stat = path.stat()
    if stat.st_size < 1 << 20:
        hasher.update(path.read_bytes())
    else:
        hasher.update(f"{stat.st_size}:{stat.st_mtime_ns}".encode())


def _inputs_digest(paths) -> str:
    hasher = hashlib.sha256()
    for path in paths:
        path = Path(path)
        for item in sorted(path.rglob("*")) if path.is_dir() else [path]:
            if item.is_file():
                hasher.update(str(item.name).encode())
                _file_digest(item, hasher)
    return hasher.hexdigest()


def _capture_inputs(session: dict) -> list:
    from capture_pipeline.ps.manifest import manifest_layout

    files = []
    for _, capture in _captures(session):
        if "rig" in capture:
            layout = manifest_layout(capture["rig"])
            files += [capture["rig"]] + [str(Path(layout["folder"]) / n)
                                         for n in layout["names"]]
            if layout.get("mask_path"):
                files.append(str(layout["mask_path"]))
        else:
            files.append(capture["dataset"])
    files += [session["colour"]["chart"]] if "colour" in session else []
    files += session["lights"]["chrome_sphere"] if "lights" in session else []
    return files + ([session["flat"]] if session.get("flat") else [])


def _stage_colour(session, folder: Path, progress: bool) -> dict:
    """The chart to a profile (:func:`capture_pipeline.colour.calibrate.calibrate_chart`), and
    every frame of the rig through it into linear sRGB: 16-bit PNGs scaled by one factor for
    all frames, with a copy of the manifest whose LED intensities carry that factor and the
    profile's gain on the chart's white patch, so photometric stereo's albedo keeps its scale.
    The session's flat frames go through the same profile and scale into ``flat/`` (the
    frames are divided by them, which a 3 x 3 or root-polynomial profile does not commute
    with), and photometric stereo reads them there."""
    from capture_pipeline.colour.apply import to_space
    from capture_pipeline.colour.calibrate import calibrate_chart
    from capture_pipeline.colour.chart import sample_chart
    from capture_pipeline.colour.characterisation import apply_profile
    from capture_pipeline.colour.images import read_linear
    from capture_pipeline.imageio import write_png
    from capture_pipeline.ps.manifest import manifest_layout, read_manifest_file
    from lightsim.atomic import write_text_atomic

    options = session["colour"]
    transfer = options.get("transfer", "linear")      # a rig's frames are linear by contract
    corners = None if options.get("corners") is None else np.asarray(options["corners"], float)
    report = calibrate_chart(options["chart"], folder / "profile.json", folder, corners,
                             transfer=transfer)
    profile = json.loads((folder / "profile.json").read_text())
    chart, _, _ = read_linear(options["chart"], "half", transfer)
    white_raw = sample_chart(chart, np.asarray(report["corners"]))[0][18]
    white_srgb = to_space(apply_profile(white_raw[None], profile), "srgb")[0][0]
    gain = float(white_srgb.mean() / white_raw.mean())

    def corrected(path):
        raw, _, _ = read_linear(path, "full", transfer)
        return to_space(apply_profile(raw, profile), "srgb")[0]

    captures = []
    for name, capture in _captures(session):
        layout = manifest_layout(capture["rig"])
        captures.append((folder / name, capture["rig"],
                         [Path(layout["folder"]) / n for n in layout["names"]]))
    flats = _flat_frames(session["flat"]) if session.get("flat") else []
    # one scale for every frame of every tile (and the flat frames), so the tiles keep their
    # relative exposure and nothing is clipped
    brightest = max(float(corrected(path).max()) for path in
                    [p for _, _, frames in captures for p in frames] + flats)
    scale = 1.0 / max(brightest, 1e-12)
    factor = gain * scale
    if flats:           # the same profile: photometric stereo divides frames by flat frames
        (folder / "flat").mkdir(parents=True, exist_ok=True)
        for path in flats:
            write_png(folder / "flat" / f"{path.stem}.png",
                      np.round(np.clip(corrected(path) * scale, 0.0, 1.0) * 65535
                               ).astype(np.uint16))
        write_text_atomic(folder / "flat" / "filenames.txt",
                          "".join(f"{path.stem}.png\n" for path in flats))
    for target, rig, frames in captures:
        (target / "frames").mkdir(parents=True, exist_ok=True)
        for path in frames:
            pixels = np.clip(corrected(path) * scale, 0.0, 1.0)
            write_png(target / "frames" / f"{path.stem}.png",
                      np.round(pixels * 65535).astype(np.uint16))
        manifest = read_manifest_file(rig)
        for entry in manifest["images"]:
            entry["file"] = f"frames/{Path(entry['file']).stem}.png"
            for led in entry["leds"]:
                led["intensity"] = [v * factor for v in led.get("intensity", [1.0, 1.0, 1.0])]
        if manifest.get("mask"):
            manifest["mask"] = str(Path(rig).parent / manifest["mask"])
        write_text_atomic(target / "rig.json", json.dumps(manifest, indent=1) + "\n")
    summary = {"chart": options["chart"], "profile": str(folder / "profile.json"),
               "model": profile["model"],
               "chart_delta_e2000": report["delta_e2000"][profile["model"]],
               "frames": sum(len(frames) for _, _, frames in captures),
               "space": "linear sRGB (D65, Bradford from D50)",
               "white_patch_gain": gain, "frame_scale": scale,
               "led_intensity_factor": factor,
               "flat": str(folder / "flat") if flats else None, "flat_frames": len(flats)}
    write_text_atomic(folder / "colour.json", json.dumps(summary, indent=2) + "\n")
    return summary


def _flat_frames(folder) -> list:
    """The flat target's frames of a session (``filenames.txt`` in ``folder``), in order."""
    listing = Path(folder) / "filenames.txt"
    if not listing.is_file():
        raise ValueError(f"{listing}: the flat frames need a filenames.txt (one per light, in "
                         "the frames' order)")
    paths = [Path(folder) / name for name in listing.read_text().split()]
    missing = [str(p) for p in paths if not p.is_file()]
    if missing:
        raise ValueError(f"{listing}: {missing[0]} does not exist")
    return paths


def _stage_lights(session, folder: Path, progress: bool) -> dict:
    """Light directions from a chrome sphere's images (:mod:`capture_pipeline.ps.chrome_sphere`)
    for the session's frames: a DiLiGenT-layout folder (``filenames.txt`` naming the frames
    where they are, ``light_directions.txt``, ``light_intensities.txt``, the mask if any)."""
    from capture_pipeline.ps.chrome_sphere import (calibrate_lights, read_psbox_circle,
                                                   read_sphere_images)
    from lightsim.atomic import write_text_atomic

    options, frames = session["lights"], Path(session["dataset"])
    listing = frames / "filenames.txt"
    if not listing.is_file():
        raise ValueError(f"{listing}: the frames need a filenames.txt (one per light, in the "
                         "chrome sphere's order)")
    names = listing.read_text().split()
    spheres = options["chrome_sphere"]
    if len(names) != len(spheres):
        raise ValueError(f"{listing}: {len(names)} frames, {len(spheres)} chrome-sphere images;"
                         " one of each per light")
    images = read_sphere_images(spheres)
    if options.get("circle") is not None:
        circle = [float(v) for v in options["circle"]]
    else:
        beside = Path(spheres[0]).with_name("circle_data.txt")
        if not beside.is_file():
            raise ValueError(f"{beside}: give lights.circle [cx, cy, r] (pixels, origin "
                             "top-left) or put PSBox's circle_data.txt beside the images")
        circle = list(read_psbox_circle(beside, images[0].shape[0]))
    directions = calibrate_lights(images, (circle[0], circle[1]), circle[2])
    intensity = np.broadcast_to(np.asarray(options.get("intensity", 1.0), float),
                                (len(names), 3))
    write_text_atomic(folder / "filenames.txt",
                      "".join(f"{(frames / name).resolve()}\n" for name in names))
    np.savetxt(folder / "light_directions.txt", directions)
    np.savetxt(folder / "light_intensities.txt", intensity)
    if (frames / "mask.png").is_file():
        shutil.copyfile(frames / "mask.png", folder / "mask.png")
    report = {"chrome_sphere": spheres, "circle": circle, "directions": directions.tolist(),
              "frames": len(names), "method": "highlight centroid on a mirror ball, "
              "orthographic view (Woodham 1980)"}
    write_text_atomic(folder / "report.json", json.dumps(report, indent=2) + "\n")
    return report


def _stage_ps(session, folder: Path, progress: bool) -> dict:
    """Photometric stereo of the capture, or of each tile into ``tile_KK/`` (a tile already
    finished is kept, so an interrupted stage resumes from the next)."""
    from capture_pipeline.asset.painting import IOR_BY_SUPPORT
    from capture_pipeline.ps.io import run_photometric_stereo
    from lightsim.atomic import write_text_atomic

    support = session["painting"]["support"]
    reports = []
    for name, capture in _captures(session):
        options = {"method": "near" if "rig" in capture else "robust",
                   **session.get("photometric_stereo", {})}
        dataset = (str(folder.parent / "colour" / name / "rig.json") if "colour" in session
                   else str(folder.parent / "lights") if "lights" in session
                   else capture.get("rig") or capture["dataset"])
        target = folder / name
        if name and (target / "report.json").is_file():
            reports.append(json.loads((target / "report.json").read_text()))
            continue
        reports.append(run_photometric_stereo(
            dataset, target, options["method"], force=False,
            flat=(str(folder.parent / "colour" / "flat") if "colour" in session and
                  session.get("flat") else session.get("flat")),
            flat_mode=options.get("flat_mode", "radiometric"),
            ior=float(options.get("ior", session["painting"].get("ior",
                                                                 IOR_BY_SUPPORT[support]))),
            memory=options.get("memory", "6GB"), progress=progress,
            materials=int(options.get("materials", 1))))
    if "tiles" not in session:
        return reports[0]
    summary = {"tiles": [str(folder / name) for name, _ in _captures(session)],
               "pixels": int(sum(r["pixels"] for r in reports)),
               "mean_residual": float(np.mean([r["mean_residual"] for r in reports]))}
    write_text_atomic(folder / "report.json", json.dumps(summary, indent=2) + "\n")
    return summary


def _stage_mosaic(session, folder: Path, progress: bool) -> dict:
    """The tiles' maps registered and composed (:mod:`capture_pipeline.mosaic.run`); the depth
    is left to the integration stage, with the session's options."""
    from capture_pipeline.mosaic.run import mosaic_files
    from lightsim.atomic import write_text_atomic

    options = {"model": "similarity", "blend": "feather", **session.get("mosaic", {})}
    ps = folder.parent / "ps"
    tiles = {"model": options["model"], "blend": options["blend"],
             "tiles": [{"maps": str(ps / name), "offset_px": capture["offset_px"]}
                       for name, capture in _captures(session)]}
    write_text_atomic(folder / "tiles.json", json.dumps(tiles, indent=2) + "\n")
    return mosaic_files(folder / "tiles.json", folder, force=True, depth=False,
                        memory=options.get("memory", "6GB"), out_of_core=False)


def _stage_integration(session, folder: Path, progress: bool) -> dict:
    from capture_pipeline.integration.io import integrate_files

    options = {"method": "lsq", **session.get("integration", {})}
    maps = folder.parent / _maps_stage(session)
    return integrate_files(maps / "normal.exr", folder, maps / "mask.png", None,
                           options["method"], options.get("pixel_size_mm"), True,
                           options.get("prior"), float(options.get("prior_crossover_px", 64.0)))


def _stage_asset(session, folder: Path, progress: bool) -> dict:
    from capture_pipeline.asset.painting import write_painting_asset

    options = session.get("asset", {})
    painting = session["painting"]
    return write_painting_asset(
        [folder.parent / _maps_stage(session), folder.parent / "integration"], folder,
        painting["support"],
        painting["size_mm"], painting.get("ior") if painting.get("varnish", True) else 1.0,
        int(options.get("step", 1)), True,
        options.get("decimate"), options.get("panel_mm"), bool(options.get("tiff", False)),
        title=painting.get("title"))


def _stage_preview(session, folder: Path, progress: bool) -> dict:
    from capture_pipeline.preview import preview_sheet

    out = folder.parent
    return preview_sheet(out / _maps_stage(session), out / "integration", out / "asset",
                         folder / "sheet.png",
                         session["painting"].get("title") or Path(session["path"]).stem)


STAGES = {"colour": _stage_colour, "lights": _stage_lights, "ps": _stage_ps,
          "mosaic": _stage_mosaic, "integration": _stage_integration, "asset": _stage_asset,
          "preview": _stage_preview}
"""Stage name -> runner(session, folder, progress) returning the stage's report, in order."""


def _parameters(session: dict, name: str) -> dict:
    return {"colour": session.get("colour"), "lights": session.get("lights"),
            "ps": {k: session.get(k) for k in ("photometric_stereo", "flat")}
            | {"support": session["painting"]["support"], "ior": session["painting"].get("ior")},
            "mosaic": {"mosaic": session.get("mosaic", {}), "tiles": session.get("tiles")},
            "integration": session.get("integration", {}),
            "asset": {"asset": session.get("asset", {}), "painting": session["painting"]},
            "preview": {"title": session["painting"].get("title")}}[name]


def run_session(session_path, out_dir, force: bool = False, progress: bool = False,
                on_stage=None) -> dict:
    """Run (or resume) a capture session into ``out_dir``; returns the summary report (also
    ``out_dir/report.json``).

    ``force`` reruns every stage. ``on_stage(name, status, seconds)`` is called after each
    stage, ``status`` "ran" or "kept".

    Raises
    ------
    ValueError
        A bad session file.
    StageError
        A stage failed; the finished stages are kept.
    """
    from lightsim.atomic import write_text_atomic
    from lightsim.output import OutputSet

    session = read_session(session_path)
    # the summary is rewritten on every run; the stages are resume state, kept or replaced by
    # their keys; the set's lock keeps a second run out of the folder
    output = OutputSet(out_dir, ["report.json"], force=True)
    out = output.folder
    with output as stage:
        upstream = _inputs_digest(_capture_inputs(session))
        summary = {"session": session["path"], "painting": session["painting"], "stages": {}}
        for name, runner in STAGES.items():
            if name in ("colour", "lights") and name not in session or (
                    name == "mosaic" and "tiles" not in session):
                continue
            folder = out / name
            key = hashlib.sha256(json.dumps([name, _parameters(session, name), upstream],
                                            sort_keys=True, default=str).encode()).hexdigest()
            done, started = folder / ".stage.json", folder / ".stage-started.json"
            t0 = time.perf_counter()
            if not force and done.is_file() and json.loads(done.read_text()).get("key") == key:
                status = "kept"
            else:
                resumable = (not force and started.is_file() and not done.is_file()
                             and json.loads(started.read_text()).get("key") == key)
                if folder.exists() and not force and not (done.is_file() or started.is_file()):
                    raise ValueError(f"{folder} exists and was not written by lightsim capture "
                                     "run; move it away or pass --force to replace it")
                if folder.exists() and not resumable:
                    shutil.rmtree(folder)       # stale or forced: its outputs no longer hold
                folder.mkdir(parents=True, exist_ok=True)
                write_text_atomic(started, json.dumps({"key": key}) + "\n")
                try:
                    runner(session, folder, progress)
                except (ValueError, FileExistsError, OSError) as error:
                    raise StageError(f"stage {name}: {error}") from None
                write_text_atomic(done, json.dumps({"key": key, "finished": time.time()}) + "\n")
                started.unlink()
                status = "ran"
            seconds = time.perf_counter() - t0
            summary["stages"][name] = {"status": status, "seconds": round(seconds, 3),
                                       "folder": str(folder),
                                       "report": str(folder / "report.json")}
            if on_stage is not None:
                on_stage(name, status, seconds)
            upstream = key
        reports = {name: json.loads((out / name / "report.json").read_text())
                   for name in summary["stages"]}
        summary["figures"] = {
            "pixels": reports["ps"]["pixels"], "mean_residual": reports["ps"]["mean_residual"],
            "depth_units": reports["integration"]["depth_units"],
            "relief_mm": reports["asset"]["relief_mm"], "triangles": reports["asset"]["triangles"]}
        summary["asset"] = str(out / "asset" / "painting.usda")
        summary["preview"] = str(out / "preview" / "sheet.png")
        write_text_atomic(stage / "report.json", json.dumps(summary, indent=2) + "\n")
    return summary
