"""Photometric stereo by bands of rows: a memory budget, resume, one route for every size.

Thirty-two 100-megapixel RGB frames are ~19.5 GB as 16-bit pixels, ~80 GB as float64: they are
never held whole. Every frame is streamed top to bottom through libvips (sequential access, so
a PNG or TIFF is decoded once, band by band) and each band of rows is solved with the same
per-pixel estimators (one band when the frames fit the budget):

* ``ls`` and ``robust`` (distant lights), with radiometric flat-field correction (the flat
  frames' means over the whole frame are measured in a first streaming pass) or the
  systematic-normal (bias) correction, both per pixel;
* ``near`` (nearby LEDs) with the plane prior, i.e. the first iteration of
  :func:`capture_pipeline.ps.nearby.estimate_nearby` (refining the surface by integration
  made it slower and no better: see :mod:`.io`), flat frames as a gain on the LED model
  (radiometric; the gain's means over the field measured in a first streaming pass) or as the
  flat target's normal bias, and the specular lobe: a regular sample
  of pixels (every ``stride``-th row and column, about ``LOBE_SAMPLES`` in all) is kept from
  each band with its observations, normal and albedo; after the last band one GGX lobe per
  material is fitted to the sample, alternating three times with the sample's normals
  (:func:`capture_pipeline.ps.materials.fit_lobe_per_material`); every
  pixel takes its material's lobe (nearest cluster centre of its albedo), and a second pass
  over the frames removes each pixel's fitted highlight and solves again: normals and albedo
  without highlights, ``roughness.exr``, ``materials.png`` and ``specular.exr`` (observed minus
  Lambertian, mean over the images).

``ls`` and ``near`` run as fused Dr.Jit kernels (:mod:`.fused`) when an LLVM is available --
normals, albedo, residual and shadow counts from one kernel per band -- numpy otherwise; the
report names the backend.

Finished bands are saved in ``OUT/.tiles/`` (one ``.npz`` each, written atomically) with the
run's parameters; a rerun with the same parameters solves only the missing bands (of either
pass), so an interrupted 30-minute job loses at most one band. When every band is done the
maps are assembled (float32, 28 bytes per pixel; 33 for ``near``) and written through the map
contract, and the ``.tiles`` folder is removed.

The band height is the largest multiple of 16 rows that keeps the estimated working set — eight
float64 values per image, channel and pixel of the band, plus the assembled maps — inside the
``--memory`` budget.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import resource
import shutil
import time
from pathlib import Path

import numpy as np

__all__ = ["BAND_ALIGN", "BYTES_PER_SAMPLE", "check_memory", "lights_at", "parse_memory",
           "band_rows", "run_tiled", "LOBE_SAMPLES", "sample_stride"]

LOGGER = logging.getLogger(__name__)

PS_PRODUCTS = ("report.json", "albedo.exr", "albedo.png", "normal.exr", "normal.png",
               "mask.png", "residual.exr", "roughness.exr", "specular.exr", "materials.png")
"""The files of a photometric-stereo folder (``--force`` replaces them, and only them)."""

BYTES_PER_SAMPLE = 8 * 8
"""Working bytes per image, channel and pixel of a band: eight float64 copies. Measured on the
DiLiGenT ball in bands of 64 rows: 35 bytes (least squares and robust); the margin covers the
nearby-LED irradiance vectors."""

BAND_ALIGN = 16
"""Band heights are multiples of this many rows (libvips decodes PNG in 16-line strips and
reads them strictly in order)."""

_OUTPUT_BYTES_PER_PIXEL = 4 * 8 + 1
"""Assembled maps: albedo (3) + normals (3) + residual (1) + reflection (1) float32, and the
mask."""
_LOBE_BYTES_PER_PIXEL = 1
"""``near`` adds the material labels (uint8); its second
pass holds the first pass's normals with per-pixel roughness and specular albedo (22 bytes),
never together with the assembled maps."""

_BASELINE_BYTES = 256 * 2**20
"""Interpreter, numpy, OpenCV, libvips and OpenEXR before any pixel is read (measured 53 MiB;
the CLI imports more)."""


def parse_memory(text) -> int:
    """Bytes of ``"6GB"``, ``"512MB"``, ``"6GiB"`` or a plain number of bytes."""
    if isinstance(text, (int, float)):
        return int(text)
    value = str(text).strip().upper().replace("IB", "B")
    for suffix, factor in (("TB", 2**40), ("GB", 2**30), ("MB", 2**20), ("KB", 2**10),
                           ("B", 1)):
        if value.endswith(suffix):
            try:
                return int(float(value[:-len(suffix)]) * factor)
            except ValueError:
                break
    try:
        return int(float(value))
    except ValueError:
        raise ValueError(f"--memory {text!r}: give a size such as 6GB or 512MB") from None


def check_memory(text):
    """``text`` if it is a positive memory budget (:func:`parse_memory`), else ValueError."""
    try:
        size = parse_memory(text)
    except ValueError:
        size = 0
    if size <= 0:
        raise ValueError(f"{text!r}: give a positive size such as 6GB or 512MB")
    return text


def band_rows(budget: int, k: int, width: int, height: int, flats: bool = False,
              lobe: bool = False) -> int:
    """Rows per band that keep the estimated peak within ``budget`` bytes (``lobe``: the
    ``near`` route's specular maps too).

    Raises
    ------
    ValueError
        Not even one row fits: the message says how much memory a row needs.
    """
    fixed = _BASELINE_BYTES + (_OUTPUT_BYTES_PER_PIXEL + lobe * _LOBE_BYTES_PER_PIXEL) \
        * width * height
    per_row = BYTES_PER_SAMPLE * k * 3 * width * (2 if flats else 1)
    rows = (budget - fixed) // per_row // BAND_ALIGN * BAND_ALIGN
    if rows < 1:
        need = -(-(fixed + BAND_ALIGN * per_row) // 2**20)     # MiB, rounded up
        raise ValueError(f"--memory {budget / 2**20:.0f}MB is too small for {k} frames of "
                         f"{width}x{height}: give at least {need}MB")
    return int(min(rows, height))


LOBE_SAMPLES = 40000
"""Pixels sampled across the frame for the specular-lobe fit of the tiled ``near`` route."""


def sample_stride(width: int, height: int) -> int:
    """Row and column step of the lobe sample: about ``LOBE_SAMPLES`` pixels in all."""
    return max(1, int(np.ceil(np.sqrt(width * height / LOBE_SAMPLES))))


class _Frames:
    """Frames streamed by bands of rows (libvips, sequential access), linear RGB in [0, 1]."""

    def __init__(self, folder: Path, names):
        import pyvips

        from capture_pipeline.imageio import check_complete

        self.paths = [Path(folder) / name for name in names]
        self.images = []
        for path in self.paths:
            # TIFF strips and tiles are read where asked; other formats (PNG) decode top to
            # bottom, so bands are whole multiples of libvips' 16-line strips (BAND_ALIGN).
            access = "random" if path.suffix.lower() in (".tif", ".tiff") else "sequential"
            check_complete(path)
            try:
                image = pyvips.Image.new_from_file(str(path), access=access)
            except pyvips.Error as error:
                raise ValueError(f"{path}: not a readable image ({str(error).strip()})") \
                    from None
            if self.images and (image.width, image.height) != self.size:
                raise ValueError(f"{path}: {image.width}x{image.height} differs from the "
                                 f"first image ({self.size[0]}x{self.size[1]})")
            self.images.append(image)

    @property
    def size(self) -> tuple[int, int]:
        return self.images[0].width, self.images[0].height

    def _crop(self, index: int, top: int, rows: int) -> np.ndarray:
        path, image = self.paths[index], self.images[index]
        pixels = image.crop(0, top, image.width, rows).numpy()
        if pixels.ndim == 2:
            pixels = pixels[..., None]
        if pixels.dtype not in (np.uint8, np.uint16):
            raise ValueError(f"{path}: {pixels.dtype} samples; give 8- or 16-bit images")
        return pixels[..., :3] if pixels.shape[2] >= 3 else np.repeat(pixels[..., :1], 3, 2)

    def band(self, top: int, rows: int) -> np.ndarray:
        """(k, rows, W, 3) float64 in [0, 1]. The frames are decoded in parallel threads
        (libvips releases the GIL), each frame by one thread, in order."""
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(max_workers=min(len(self.images), os.cpu_count() or 1)) as pool:
            crops = list(pool.map(lambda index: self._crop(index, top, rows),
                                  range(len(self.images))))
        out = np.empty((len(crops),) + crops[0].shape, np.float64)
        for index, pixels in enumerate(crops):
            np.multiply(pixels, 1.0 / (65535.0 if pixels.dtype == np.uint16 else 255.0),
                        out=out[index])
        return out


def _flat_means(folder: Path, names, size, progress, per_band=None) -> np.ndarray:
    """(k, 1, 1, 3) mean over the whole field (one streaming pass) of every flat frame, or of
    ``per_band(flats, rows)`` computed on each band of them."""
    frames = _Frames(folder, names)
    if frames.size != tuple(size):
        raise ValueError(f"{folder}: flat frames are {frames.size[0]}x{frames.size[1]}, the "
                         f"images {size[0]}x{size[1]}")
    w, h = size
    total = np.zeros((len(names), 3))
    for top in range(0, h, 16 * BAND_ALIGN):
        count = min(16 * BAND_ALIGN, h - top)
        band = frames.band(top, count)
        if per_band is not None:
            band = per_band(band, slice(top, top + count))
        total += band.sum(axis=(1, 2))
        progress()
    return (total / (w * h))[:, None, None, :]


def _near_flat_gain(source: dict, flats: np.ndarray, rows: slice) -> np.ndarray:
    """(k, rows, W, 3) the LED model's irradiance on the painting plane over the flat frames':
    what the nearby model leaves out (vignetting, the LEDs' patterns), per pixel."""
    from capture_pipeline.ps.manifest import nearby_geometry
    from capture_pipeline.ps.nearby import irradiance_vectors

    w, h = source["size"]
    nearby = nearby_geometry(source["layout"], h, w, rows)
    shape = flats.shape[1:3]
    plane = np.stack([np.broadcast_to(nearby["pixel_x_mm"], shape),
                      np.broadcast_to(nearby["pixel_y_mm"], shape),
                      np.full(shape, float(nearby["plane_z_mm"]))], axis=2)
    modelled = np.stack([irradiance_vectors(plane, nearby["positions_mm"], nearby["owner"],
                                            len(flats), nearby["directions"],
                                            nearby["anisotropy"], nearby["rgb"][:, c])[..., 2]
                         for c in range(3)], axis=-1)
    return modelled / np.maximum(flats, 1e-12)


def _solve_band(source: dict, images, flats, mask, rows, method, flat_mode, flat_means,
                sample: bool = True):
    """Normals, albedo and residual of one band with the solver's estimator; for
    ``near`` also its reflection map and, with ``sample``, its share of the lobe sample."""
    from capture_pipeline.ps import estimate_normals, fused
    from capture_pipeline.ps.flatfield import rotate_by_bias
    from capture_pipeline.ps.manifest import nearby_geometry
    from capture_pipeline.ps.nearby import estimate_nearby, irradiance_vectors
    from capture_pipeline.ps.woodham import albedo_per_channel

    if method == "near":
        w, h = source["size"]
        nearby = nearby_geometry(source["layout"], h, w, rows)
        geometry = dict(directions=nearby["directions"], anisotropy=nearby["anisotropy"])
        if flats is not None and flat_mode == "radiometric":
            # the LED model keeps the inverse-square and anisotropy falloff; the flat frames
            # correct what it leaves out (``flat_means`` holds the gain's means here)
            images = images * _near_flat_gain(source, flats, rows) / flat_means
        bias = flats is not None and flat_mode == "bias"
        if fused.available() and not bias:
            # Normals, albedo, residual, shadow counts and reflection from one kernel.
            normals, albedo, residual, shadowed, reflection = fused.nearby_plane_fused(
                images, nearby["positions_mm"], nearby["pixel_x_mm"], nearby["pixel_y_mm"],
                nearby["plane_z_mm"], intensities=nearby["rgb"].mean(axis=1),
                owner=nearby["owner"], mask=mask, channel_intensities=nearby["rgb"], **geometry)
            return {**_band_result(normals, albedo, residual, int(shadowed[mask].sum()),
                                   images, mask),
                    **_lobe_sample(images, normals, albedo, reflection, mask, nearby, rows,
                                   source["stride"] if sample else 0)}
        normals, _, height = estimate_nearby(
            images.mean(axis=3), nearby["positions_mm"], nearby["pixel_x_mm"],
            nearby["pixel_y_mm"], nearby["pixel_size_mm"], nearby["plane_z_mm"],
            intensities=nearby["rgb"].mean(axis=1), mask=mask, owner=nearby["owner"],
            iterations=1, **geometry)
        if bias:        # the flat target's normals on the plane: the systematic error field
            flat_normals, _, _ = estimate_nearby(
                flats.mean(axis=3), nearby["positions_mm"], nearby["pixel_x_mm"],
                nearby["pixel_y_mm"], nearby["pixel_size_mm"], nearby["plane_z_mm"],
                intensities=nearby["rgb"].mean(axis=1), owner=nearby["owner"], iterations=1,
                **geometry)
            normals = np.where(mask[..., None], rotate_by_bias(np.nan_to_num(normals),
                                                               np.nan_to_num(flat_normals)),
                               np.nan)
        points = np.stack([np.broadcast_to(nearby["pixel_x_mm"], height.shape),
                           np.broadcast_to(nearby["pixel_y_mm"], height.shape), height], axis=2)
        vectors = np.stack([irradiance_vectors(points, nearby["positions_mm"], nearby["owner"],
                                               len(images), intensities=nearby["rgb"][:, c],
                                               **geometry) for c in range(3)])
        albedo = np.stack([albedo_per_channel(images[..., c:c + 1], vectors[c],
                                              np.nan_to_num(normals))[..., 0]
                           for c in range(3)], axis=2)
        observed = images
    else:
        divided = images / source["intensities"][:, None, None, :]
        observed = divided
        if flats is not None and flat_mode == "radiometric":
            observed = divided * flat_means / flats     # the light intensities cancel
        if method == "ls" and fused.available() and not (flats is not None
                                                         and flat_mode == "bias"):
            # Normals, albedo, residual, shadow counts and reflection from one kernel.
            normals, albedo, residual, shadowed, reflection = fused.woodham_fused(
                observed.astype(np.float32), source["lights"], mask, statistics=True)
            return {**_band_result(normals, albedo, residual, int(shadowed[mask].sum()),
                                   images, mask),
                    "reflection": np.where(mask, reflection, 0.0).astype(np.float32)}
        if method == "ls" and fused.available():
            normals, albedo = fused.woodham_fused(observed.astype(np.float32),
                                                  source["lights"], mask)
            normals, albedo = normals.astype(np.float64), albedo.astype(np.float64)
        else:
            normals, albedo = estimate_normals(observed, source["lights"], mask, method)
        if flats is not None and flat_mode == "bias":
            flat_normals, _ = estimate_normals(flats / source["intensities"][:, None, None, :],
                                               source["lights"], None, method)
            normals = np.where(mask[..., None], rotate_by_bias(np.nan_to_num(normals),
                                                               np.nan_to_num(flat_normals)),
                               np.nan)
    albedo = np.where(mask[..., None], albedo, np.nan)
    filled = np.nan_to_num(normals)
    if method == "near":
        shading = np.einsum("ckhwj,hwj->khwc", vectors, filled)
    else:   # one light vector per image for every channel: a (k, 3) x (3, H*W) product
        shading = (source["lights"] @ filled.reshape(-1, 3).T).reshape(
            (len(images),) + filled.shape[:2])[..., None]
    np.maximum(shading, 0.0, out=shading)
    error = shading * np.nan_to_num(albedo)[None]
    error -= observed
    count = error.shape[0] * error.shape[3]
    # Sums over the images first and the 3 channels last: numpy reduces a short last axis slowly.
    reflection = -error.sum(axis=0).sum(axis=-1) / count
    residual = np.sqrt(np.square(error, out=error).sum(axis=0).sum(axis=-1) / count)
    result = _band_result(normals, albedo, residual,
                          int(((shading[..., 0] <= 0) & mask[None]).sum()), images, mask)
    if method == "near":
        result.update(_lobe_sample(images, normals, albedo, reflection, mask, nearby, rows,
                                   source["stride"] if sample else 0))
    else:
        result["reflection"] = np.where(mask, reflection, 0.0).astype(np.float32)
    return result


def _lobe_sample(images, normals, albedo, reflection, mask, nearby, rows: slice,
                 stride: int) -> dict:
    """The band's reflection map and its share of the lobe sample (every ``stride``-th row and
    column of the frame, valid pixels only; none for a stride of 0)."""
    reflection = {"reflection": np.where(mask, reflection, 0.0).astype(np.float32)}
    if stride == 0:
        return reflection
    top = rows.start
    band_rows = np.arange(top, top + mask.shape[0])
    picked_rows = np.flatnonzero(band_rows % stride == stride // 2)
    picked_cols = np.arange(stride // 2, mask.shape[1], stride)
    r, c = np.meshgrid(picked_rows, picked_cols, indexing="ij")
    r, c = r.ravel(), c.ravel()
    keep = mask[r, c] & np.isfinite(normals[r, c]).all(axis=1)
    r, c = r[keep], c[keep]
    view = nearby["view"]
    return reflection | {
        "sample_grey": images[:, r, c].mean(axis=-1).astype(np.float32),
        "sample_normals": normals[r, c].astype(np.float32),
        "sample_albedo": albedo[r, c].astype(np.float32),
        "sample_x_mm": np.broadcast_to(nearby["pixel_x_mm"], mask.shape)[r, c],
        "sample_y_mm": np.broadcast_to(nearby["pixel_y_mm"], mask.shape)[r, c],
        "sample_view": np.broadcast_to(view, (len(r), 3)) if view.ndim == 1 else view[r, c]}


def _band_result(normals, albedo, residual, shadowed: int, images, mask) -> dict:
    """One band's maps (float32, NaN / 0 outside the mask) and counts, as saved."""
    return {"normals": normals.astype(np.float32),
            "albedo": np.where(mask[..., None], albedo, np.nan).astype(np.float32),
            "residual": np.where(mask, residual, 0.0).astype(np.float32),
            "shadowed": shadowed,
            "saturated": int(((images.max(axis=0) >= 0.999).any(axis=-1) & mask).sum())}


def _backend(method: str) -> str:
    from capture_pipeline.ps import fused

    return "Dr.Jit fused kernel (LLVM)" if method in ("ls", "near") and fused.available() \
        else "numpy"


def _save_band(path: Path, result: dict) -> None:
    from lightsim.atomic import atomic_path

    with atomic_path(path, suffix=".npz") as tmp:
        with open(tmp, "wb") as handle:
            np.savez(handle, **{k: np.asarray(v) for k, v in result.items()})


def run_tiled(source: dict, out_dir, method: str, budget: int, flat=None,
              flat_mode: str = "radiometric", force: bool = False, progress: bool = False,
              stop_after: int | None = None, ior: float = 1.55, materials: int = 1) -> dict:
    """Solve ``source`` band by band into ``out_dir`` (see the module docstring).

    Parameters
    ----------
    source : dict
        ``diligent_layout`` or ``manifest_layout`` output (``"layout"`` kept for "near").
    budget : int
        Peak memory budget, bytes.
    stop_after : int, optional
        Stop (raising ``KeyboardInterrupt``) after solving this many bands: how the tests
        interrupt a run.
    ior, materials : float, int
        The varnish's refractive index and the number of materials of the lobe fit (``near``).
    """
    from rich.progress import Progress

    from capture_pipeline.imageio import read_mask
    from capture_pipeline.ps.flatfield import check_flat_frames
    from capture_pipeline.ps.io import layout_pitch_mm, write_ps_maps
    from lightsim.atomic import write_text_atomic
    from lightsim.output import OutputSet

    output = OutputSet(out_dir, PS_PRODUCTS, force)
    out = output.folder
    frames = _Frames(source["folder"], source["names"])
    w, h = frames.size
    k = len(source["names"])
    source = {**source, "size": (w, h), "stride": sample_stride(w, h)}
    flat_names = None
    if flat is not None:
        flat_names = (Path(flat) / "filenames.txt").read_text().split() \
            if (Path(flat) / "filenames.txt").is_file() else None
        if flat_names is None or len(flat_names) != k:
            raise ValueError(f"{flat}: needs filenames.txt listing one flat frame per light "
                             f"({k})")
    rows = band_rows(budget, k, w, h, flats=flat is not None, lobe=method == "near")
    tops = list(range(0, h, rows))
    parameters = {"dataset": [str(p) for p in frames.paths], "method": method,
                  "flat": str(flat) if flat else None, "flat_mode": flat_mode,
                  "rows": rows, "size": [w, h], "sample_stride": source["stride"]}
    if method == "near":           # the second pass removes the lobe these parameters fit
        parameters.update(ior=ior, materials=materials)
    parameters["inputs"] = _input_digest(source, frames.paths, flat, flat_names)
    key = hashlib.sha256(json.dumps(parameters, sort_keys=True).encode()).hexdigest()[:16]
    tiles = out / ".tiles"
    with output as stage:
        if force and tiles.exists():
            shutil.rmtree(tiles)
        tiles.mkdir(parents=True, exist_ok=True)
        recorded = tiles / "parameters.json"
        if recorded.exists() and _recorded_key(recorded) != key:
            LOGGER.warning("%s: discarding the finished bands of an earlier run: its frames, "
                           "manifest, mask, flat frames or parameters differ from this one's",
                           tiles)
            shutil.rmtree(tiles)
            tiles.mkdir()
        write_text_atomic(recorded, json.dumps({"key": key, **parameters}, indent=2) + "\n")
        mask = read_mask(source.get("mask_path"), (h, w))
        flat_frames = None if flat is None else _Frames(flat, flat_names)
        t0 = time.perf_counter()
        counts = {"resumed": 0, "solved": 0}
        with Progress(disable=not progress, transient=True) as bar:
            flat_means = None
            if flat is not None and flat_mode == "radiometric":
                task = bar.add_task("flat-frame means", total=len(range(0, h, 16 * BAND_ALIGN)))
                # near: the mean of the LED model's gain, which normalises it (the intensities'
                # scale stays the model's)
                gain = (lambda flats, rows: _near_flat_gain(source, flats, rows)) \
                    if method == "near" else None
                flat_means = _flat_means(Path(flat), flat_names, (w, h),
                                         lambda: bar.advance(task), gain)

            def run_pass(prefix: str, label: str, solve) -> None:
                task = bar.add_task(f"{label}: {len(tops)} bands of {rows} rows", total=len(tops))
                for top in tops:
                    path = tiles / f"{prefix}_{top:06d}.npz"
                    if path.exists() and not _band_readable(path):
                        LOGGER.warning("%s: unreadable (a damaged disk?); solving it again",
                                       path)
                        path.unlink()
                    if path.exists():
                        counts["resumed"] += 1
                        bar.advance(task)
                        continue
                    _save_band(path, solve(top, min(rows, h - top)))
                    counts["solved"] += 1
                    bar.advance(task)
                    if stop_after is not None and counts["solved"] >= stop_after:
                        raise KeyboardInterrupt(f"stopped after {counts['solved']} bands")

            def first(top: int, count: int) -> dict:
                flats = None if flat_frames is None else flat_frames.band(top, count)
                if flats is not None:
                    check_flat_frames(flats)
                return _solve_band(source, frames.band(top, count), flats, mask[top:top + count],
                                   slice(top, top + count), method, flat_mode, flat_means)

            run_pass("band", method, first)
            maps = _assemble(tiles, "band", tops, (h, w))
            mask &= np.isfinite(maps["normals"]).all(axis=2)
            lobe = None
            if method == "near":
                lobe, labels = _fit_lobe_on_sample(source["layout"], maps.pop("samples"),
                                                   maps["albedo"], mask, ior, materials)
                cluster_alpha = np.array([c["roughness"] for c in lobe["clusters"]], np.float32)
                cluster_specular = np.array([c["specular_albedo"] for c in lobe["clusters"]],
                                            np.float32)
                saturated, lambertian = maps["saturated"], maps.pop("normals")
                del maps                     # the first pass's albedo and residual are replaced
                alpha_map, specular_map = cluster_alpha[labels], cluster_specular[labels]
                again = _Frames(source["folder"], source["names"])   # PNGs decode top to bottom
                again_flats = None if flat is None else _Frames(flat, flat_names)

                def second(top: int, count: int) -> dict:
                    band = slice(top, top + count)
                    images = again.band(top, count)
                    highlight = _band_highlight(source, lambertian[band], alpha_map[band],
                                                specular_map[band], band, ior)
                    flats = None if again_flats is None else again_flats.band(top, count)
                    if flats is not None and flat_mode == "radiometric":
                        # the lobe was fitted to the corrected frames: correct, then remove it
                        images = images * _near_flat_gain(source, flats, band) / flat_means
                        flats = None
                    result = _solve_band(source, images - highlight[..., None], flats, mask[band],
                                         band, method, flat_mode, None, sample=False)
                    result["reflection"] += np.where(mask[band], highlight.mean(axis=0), 0.0)
                    result["saturated"] = 0       # counted on the frames in the first pass
                    return result

                # Highlights bias the Lambertian normals: remove the fitted lobe and solve again.
                run_pass("clean", "without highlights", second)
                del lambertian, alpha_map, specular_map
                maps = _assemble(tiles, "clean", tops, (h, w))
                maps["saturated"] = saturated
                mask &= np.isfinite(maps["normals"]).all(axis=2)
        seconds = time.perf_counter() - t0
        if not mask.any():
            raise ValueError(f"{source.get('path', source['folder'])}: no pixel could be "
                             "solved (every normal is undefined): are the lights' directions "
                             "and the images of this capture?")
        mean_residual = float(maps["residual"][mask].mean())
        shadowed, saturated = maps["shadowed"], maps["saturated"]
        varnish = _varnish_transmission(source, maps["normals"], mask,
                                        cluster_alpha[labels] if lobe is not None else None,
                                        ior)
        written = write_ps_maps(stage, maps, mask, layout_pitch_mm(source),
                                None if lobe is None else cluster_alpha,
                                None if lobe is None else labels, varnish)
        del maps
        resumed = counts["resumed"]
        if resumed:
            LOGGER.warning("%s: resumed: %d of %d bands were finished by an earlier run with "
                           "the same inputs", out, resumed, len(tops) * (2 if lobe else 1))
        report = {"dataset": str(source.get("path", source["folder"])), "method": method,
                  "route": "bands", "images": k, "backend": _backend(method),
                  "flat_field": None if flat is None else {"frames": str(flat), "mode": flat_mode},
                  "specular_lobe": lobe, "varnish": varnish,
                  "memory_budget_gib": round(budget / 2**30, 3), "band_rows": rows,
                  "bands": len(tops), "bands_resumed": resumed,
                  "maps": written, "light_directions": source["lights"].tolist(),
                  "pixels": int(mask.sum()),
                  "shadowed_observations": shadowed, "saturated_pixels": saturated,
                  "mean_residual": mean_residual, "seconds": round(seconds, 3),
                  "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}
        write_text_atomic(stage / "report.json", json.dumps(report, indent=2) + "\n")
    shutil.rmtree(tiles)
    return report


def _band_readable(path: Path) -> bool:
    try:
        with np.load(path) as band:
            return "residual" in band.files and band["residual"].ndim == 2
    except Exception:               # numpy raises several types for a damaged archive
        return False


def _recorded_key(path: Path) -> str | None:
    try:
        return json.loads(path.read_text()).get("key")
    except (OSError, ValueError, AttributeError):
        return None                 # unreadable: discarded as another run's


def _input_digest(source: dict, frames, flat, flat_names) -> str:
    """sha256 of what the bands depend on besides the parameters: the manifest and mask
    (their bytes) and every frame and flat frame (path, size and modification time: reading
    32 frames of 100 MP again to hash them would cost as much as a band)."""
    digest = hashlib.sha256()
    for small in (source.get("path"), source.get("mask_path")):
        if small is not None and Path(small).is_file():
            digest.update(str(small).encode() + Path(small).read_bytes())
    stated = list(frames) + ([Path(flat) / n for n in flat_names] if flat_names else [])
    for path in stated:
        info = Path(path).stat()
        digest.update(f"{path}|{info.st_size}|{info.st_mtime_ns}".encode())
    return digest.hexdigest()


def _fit_lobe_on_sample(layout: dict, samples: dict, albedo, mask, ior: float,
                        materials: int) -> tuple[dict, np.ndarray]:
    """The report's lobe entry and the (H, W) uint8 material labels (0-based).

    The fit alternates with the normals (highlights bias the
    Lambertian ones): the fitted highlights are removed from the sample's observations and its
    normals re-solved, ``LOBE_ALTERNATIONS`` times, on the sample alone."""
    from capture_pipeline.ps.io import LOBE_ALTERNATIONS
    from capture_pipeline.ps.materials import assign_materials, fit_lobe_per_material
    from capture_pipeline.ps.nearby import estimate_nearby

    sample = {key: np.concatenate(values, axis=1 if key == "sample_grey" else 0)
              for key, values in samples.items()}
    count = len(sample["sample_x_mm"])
    if count < max(materials, 1):
        raise ValueError(f"only {count} valid pixels in the lobe sample; check the mask")
    x, y = sample["sample_x_mm"][None], sample["sample_y_mm"][None]
    plane_z = float(layout["plane_z_mm"])
    points = np.stack([x, y, np.full(x.shape, plane_z)], axis=2)
    nearby = {key: layout[key] for key in ("positions_mm", "owner", "directions", "anisotropy",
                                           "rgb")} | {"view": sample["sample_view"][None]}
    grey = sample["sample_grey"][:, None, :].astype(np.float64)
    normals = sample["sample_normals"][None].astype(np.float64)
    sample_albedo = sample["sample_albedo"][None].astype(np.float64)
    valid = np.ones((1, count), bool)
    start = None
    for _ in range(LOBE_ALTERNATIONS):
        fit = fit_lobe_per_material(nearby, grey[..., None], normals, points, valid, ior,
                                    sample_albedo, materials, start)
        start = [cluster["roughness"] for cluster in fit["clusters"]]
        normals = estimate_nearby(grey - fit["highlight"], layout["positions_mm"], x, y, 1.0,
                                  plane_z, directions=layout["directions"],
                                  anisotropy=layout["anisotropy"],
                                  intensities=layout["rgb"].mean(axis=1), owner=layout["owner"],
                                  iterations=1)[0]
    roughness = np.array([cluster["roughness"] for cluster in fit["clusters"]])
    labels = np.zeros(mask.shape, np.uint8)
    if materials > 1:
        for top in range(0, mask.shape[0], 256):      # bounded memory on 100 MP maps
            labels[top:top + 256] = assign_materials(albedo[top:top + 256],
                                                     sample["sample_albedo"], fit["labels"][0])
    return {"model": "GGX", "ior": ior, "materials": len(fit["clusters"]),
            "roughness": float(roughness[labels[mask]].mean()), "clusters": fit["clusters"],
            "fitted_on": f"{count} sampled pixels, {LOBE_ALTERNATIONS} alternations with "
                         "their normals"}, labels


def _assemble(tiles: Path, prefix: str, tops, size) -> dict:
    """The saved bands of one pass as whole float32 maps, summed counts and the lobe sample."""
    h, w = size
    maps = {"normals": np.empty((h, w, 3), np.float32), "albedo": np.empty((h, w, 3), np.float32),
            "residual": np.empty((h, w), np.float32), "shadowed": 0, "saturated": 0,
            "samples": {}}
    for top in tops:
        with np.load(tiles / f"{prefix}_{top:06d}.npz") as band:
            rows = slice(top, top + band["residual"].shape[0])
            for key in ("normals", "albedo", "residual"):
                maps[key][rows] = band[key]
            maps["shadowed"] += int(band["shadowed"])
            maps["saturated"] += int(band["saturated"])
            if "reflection" in band.files:
                maps.setdefault("reflection", np.zeros((h, w), np.float32))[rows] = \
                    band["reflection"]
            for key in band.files:
                if key.startswith("sample_"):
                    maps["samples"].setdefault(key, []).append(band[key])
    return maps


def lights_at(source: dict, rows: slice, cols: slice):
    """((R, C, 3) view, (n, R, C, 3) unit light directions, (n, R, C) irradiance factors) at
    the pixels of image rows ``rows`` and columns ``cols``: the rig's LEDs seen from the
    painting plane, or the distant lights (factor 1: their images are divided by the lights'
    intensities before the solve)."""
    from capture_pipeline.ps.manifest import nearby_geometry
    from capture_pipeline.ps.nearby import light_field

    w, h = source["size"]
    shape = (len(range(h)[rows]), w)
    if "positions_mm" not in source.get("layout", {}):
        lights = np.asarray(source["lights"], np.float64)
        picked = (shape[0], len(range(w)[cols]))
        return (np.broadcast_to(np.array([0.0, 0.0, 1.0]), picked + (3,)),
                np.broadcast_to(lights[:, None, None, :], (len(lights),) + picked + (3,)),
                np.ones((len(lights),) + picked))
    nearby = nearby_geometry(source["layout"], h, w, rows)
    x = np.broadcast_to(nearby["pixel_x_mm"], shape)[:, cols]
    y = np.broadcast_to(nearby["pixel_y_mm"], shape)[:, cols]
    points = np.stack([x, y, np.full(x.shape, float(nearby["plane_z_mm"]))], axis=2)
    unit, factor = light_field(points, nearby["positions_mm"], nearby["directions"],
                               nearby["anisotropy"], nearby["rgb"].mean(axis=1))
    view = np.broadcast_to(nearby["view"], shape + (3,))[:, cols]
    return view, unit, factor


def _varnish_transmission(source: dict, normals, mask, alpha, ior: float) -> dict | None:
    """The coat's transmission at the capture's lights (:mod:`.varnish`) over every
    ``stride``-th row and column of the final maps; ``alpha`` (H, W) each pixel's fitted
    roughness (``DEFAULT_ALPHA`` when None)."""
    from capture_pipeline.ps.io import DEFAULT_ALPHA
    from capture_pipeline.ps.varnish import sampled_transmission

    stride = source["stride"]
    rows, cols = slice(stride // 2, None, stride), slice(stride // 2, None, stride)
    inside = mask[rows, cols] & np.isfinite(normals[rows, cols]).all(axis=2)
    if not inside.any():
        return None
    view, unit, factor = lights_at(source, rows, cols)
    sampled_alpha = np.full(int(inside.sum()), DEFAULT_ALPHA) if alpha is None else \
        alpha[rows, cols][inside]
    sampled = sampled_transmission(normals[rows, cols][inside].astype(np.float64), sampled_alpha,
                                   view[inside], unit[:, inside], factor[:, inside], ior)
    if sampled is None:
        return None
    return {**sampled, "meaning": "albedo over the paint's base reflectance under a varnish of "
                                  "this index and GGX alpha (the fitted lobe's), at this "
                                  "capture's lights"}


def _band_highlight(source: dict, normals, alpha, specular, rows: slice, ior: float):
    """(k, rows, W) fitted GGX highlights of one band (grey), on the painting plane."""
    from capture_pipeline.ps import fused
    from capture_pipeline.ps.manifest import nearby_geometry
    from capture_pipeline.ps.nearby import sum_by_image
    from capture_pipeline.ps.specular import ggx_basis

    w, h = source["size"]
    nearby = nearby_geometry(source["layout"], h, w, rows)
    k = len(source["names"])
    if fused.available():
        return fused.ggx_highlight_fused(normals, nearby["positions_mm"], nearby["pixel_x_mm"],
                                         nearby["pixel_y_mm"], nearby["plane_z_mm"],
                                         nearby["view"], alpha, specular, ior,
                                         intensities=nearby["rgb"].mean(axis=1),
                                         owner=nearby["owner"], images=k,
                                         directions=nearby["directions"],
                                         anisotropy=nearby["anisotropy"])
    shape = normals.shape[:2]
    view, unit, factor = lights_at(source, rows, slice(None))
    highlight = np.zeros((k,) + shape)
    for value in np.unique(alpha):
        where = (alpha == value) & np.isfinite(normals).all(axis=2)
        _, basis = ggx_basis(normals[where], unit[:, where], view[where], factor[:, where],
                             float(value), ior)
        highlight[:, where] = sum_by_image(basis, nearby["owner"], k) * specular[where]
    return highlight
