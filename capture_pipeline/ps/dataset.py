"""Reading a DiLiGenT-layout dataset: filenames.txt, light_directions.txt, light_intensities.txt,
mask.png and 16-bit images (BGR on disk; divided by each light's RGB intensity)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["diligent_layout", "read_diligent", "read_flat_frames", "read_images"]


def diligent_layout(folder) -> dict:
    """The dataset without its images: ``names``, ``folder``, unit ``lights`` (k, 3),
    ``intensities`` (k, 3) and ``mask_path`` (None when there is no mask.png)."""
    folder = Path(folder)
    for name in ("filenames.txt", "light_directions.txt", "light_intensities.txt"):
        if not (folder / name).is_file():
            raise ValueError(f"{folder}: {name} is missing (DiLiGenT layout)")
    names = (folder / "filenames.txt").read_text().split()
    lights = _rows_of_three(folder / "light_directions.txt")
    intensities = _rows_of_three(folder / "light_intensities.txt")
    if not len(names) == len(lights) == len(intensities):
        raise ValueError(f"{folder}: {len(names)} images, {len(lights)} directions and "
                         f"{len(intensities)} intensities; they must match")
    norms = np.linalg.norm(lights, axis=1)
    zero, dark = np.nonzero(norms < 1e-6)[0] + 1, np.nonzero((intensities <= 0).all(axis=1))[0] + 1
    if zero.size:
        raise ValueError(f"{folder / 'light_directions.txt'}: line(s) {zero.tolist()} are zero "
                         "vectors; give each light's direction (x, y, z towards the camera)")
    if dark.size:
        raise ValueError(f"{folder / 'light_intensities.txt'}: line(s) {dark.tolist()} have no "
                         "positive intensity")
    mask_path = folder / "mask.png"
    return {"names": names, "folder": folder, "intensities": intensities,
            "lights": lights / norms[:, None],
            "mask_path": mask_path if mask_path.is_file() else None}


def _rows_of_three(path: Path) -> np.ndarray:
    """(n, 3) finite numbers from a text file, or a ValueError naming the file."""
    import warnings

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")         # an empty file: refused below
            values = np.loadtxt(path, ndmin=2)
    except ValueError as error:
        raise ValueError(f"{path}: not rows of three numbers ({error})") from None
    if values.size == 0 or values.shape[1] != 3 or not np.isfinite(values).all():
        raise ValueError(f"{path}: needs one row of three finite numbers per image")
    return values


def read_diligent(folder) -> dict:
    """``{"images": (k, H, W, 3) float64, "lights": (k, 3), "mask": (H, W) bool, "names"}``."""
    from capture_pipeline.imageio import read_mask

    layout = diligent_layout(folder)
    images = read_images(layout["folder"], layout["names"])
    stack = images / layout["intensities"][:, None, None, :]
    return {"images": stack, "lights": layout["lights"], "intensities": layout["intensities"],
            "mask": read_mask(layout["mask_path"], stack.shape[1:3]), "names": layout["names"]}


def read_flat_frames(folder, dataset: dict) -> np.ndarray:
    """(k, H, W, 3) frames of the flat target (``filenames.txt`` and images, one per light of
    ``dataset`` in the same order), divided by the dataset's light intensities."""
    folder = Path(folder)
    if not (folder / "filenames.txt").is_file():
        raise ValueError(f"{folder}: filenames.txt is missing (one flat-target image per light)")
    names = (folder / "filenames.txt").read_text().split()
    if len(names) != len(dataset["names"]):
        raise ValueError(f"{folder}: {len(names)} flat frames for {len(dataset['names'])} "
                         "lights; capture one flat frame per light, in the same order")
    flats = read_images(folder, names)
    if flats.shape != dataset["images"].shape:
        raise ValueError(f"{folder}: flat frames are {flats.shape[2]}x{flats.shape[1]}, the "
                         f"images {dataset['images'].shape[2]}x{dataset['images'].shape[1]}")
    return flats / dataset["intensities"][:, None, None, :]


def read_images(folder: Path, names) -> np.ndarray:
    """(k, H, W, 3) linear RGB in [0, 1] from 8- or 16-bit images (BGR on disk)."""
    from capture_pipeline.imageio import imread

    images = []
    for name in names:
        image = imread(folder / name)
        if image.ndim == 2:
            image = np.repeat(image[..., None], 3, axis=2)
        if images and image.shape != images[0].shape:
            raise ValueError(f"{folder / name}: {image.shape[1]}x{image.shape[0]} differs from "
                             f"the first image")
        scale = 65535.0 if image.dtype == np.uint16 else 255.0
        images.append(image[..., ::-1].astype(np.float64) / scale)
    return np.stack(images)
