"""Comparison of lighting hypotheses: a sheet, CIEDE2000 maps, a summary and an HTML page.

Reads only lightsim EXRs (and the JSON beside each, for the paintings' names): nothing is
rendered again. For every hypothesis it shows what a visitor would see (the perceptual image,
under that hypothesis' own adaptation, denoised for display unless told not to), a false-colour
map of log luminance, the illuminance on the paintings, and a luminance histogram.

Hypotheses are grouped by the kind of light (:data:`GROUPS`): daylight (the scene has a sky)
or artificial light. CIEDE2000 maps compare each hypothesis with the first of its group under
one *common* adaptation (that first image's), so that they measure the light and not the
visitor's adaptation to it; they are computed from the renders as they are, not denoised. Across groups there is no map: day against candlelight differs by
more than 20 everywhere, which says nothing; those are shown side by side.
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lightsim.errors import SceneError

__all__ = ["GROUPS", "Hypothesis", "load_hypothesis", "group_of", "compare_renders"]

GROUPS = ("daylight", "artificial light")
"""Kinds of light a hypothesis is compared within."""


@dataclass
class Hypothesis:
    """One render: label, XYZ (H, W, 3) cd/m^2, scotopic (H, W), painting ids and lux, record,
    cone excitations (H, W, 3) when the render has them."""

    label: str
    path: Path
    xyz: np.ndarray
    scotopic: np.ndarray
    painting_id: np.ndarray | None
    painting_lux: np.ndarray | None
    record: dict
    cones: np.ndarray | None = None
    stderr: np.ndarray | None = None
    guides: tuple = (None, None)
    white_xy: tuple | None = None


def group_of(h: Hypothesis) -> str:
    """``daylight`` when the render's lights include a sky (Mitsuba ``sunsky`` or ``envmap``),
    ``artificial light`` otherwise."""
    skies = [light for light in h.record.get("lights", [])
             if light.get("mitsuba") in ("sunsky", "envmap")]
    return GROUPS[0] if skies else GROUPS[1]


def load_hypothesis(path, label: str | None = None) -> Hypothesis:
    """Read a lightsim EXR (and its JSON, when present)."""
    from lightsim.exr import cone_excitations, provenance_of, read_vision_exr
    from lightsim.perception.denoise import guides_of

    path = Path(path)
    channels, header = read_vision_exr(path)
    sidecar = path.with_suffix(".json")
    record = json.loads(sidecar.read_text()) if sidecar.is_file() else {}
    white = provenance_of(header).get("illuminant_xy")
    return Hypothesis(label or path.stem, path,
                      np.stack([channels[c] for c in "XYZ"], axis=2).astype(np.float64),
                      channels["scotopic.Y"].astype(np.float64),
                      channels.get("painting.id"), channels.get("painting.E"), record,
                      cone_excitations(channels), channels.get("Y.stderr"),
                      guides_of(channels), tuple(white) if white else None)


def _png_bytes(pixels: np.ndarray) -> bytes:
    from PIL import Image

    buffer = io.BytesIO()
    Image.fromarray(pixels).save(buffer, format="PNG")
    return buffer.getvalue()


def _painting_rows(h: Hypothesis) -> list[dict]:
    rows = []
    if h.painting_id is None:
        return rows
    names = {p["id"]: p for p in h.record.get("paintings", [])}
    y = h.xyz[..., 1]
    for number in sorted(int(v) for v in np.unique(h.painting_id) if v > 0):
        mask = h.painting_id == number
        lum = y[mask]
        entry = names.get(number, {"prim": f"painting {number}", "title": f"painting {number}"})
        rows.append({
            "hypothesis": h.label, "painting": entry.get("title", entry["prim"]),
            "prim": entry["prim"],
            "luminance_mean_cd_m2": float(lum.mean()),
            "luminance_p05_cd_m2": float(np.percentile(lum, 5)),
            "luminance_p95_cd_m2": float(np.percentile(lum, 95)),
            "contrast_p95_p05": float(np.percentile(lum, 95) / max(np.percentile(lum, 5), 1e-12)),
            "illuminance_mean_lx": float(h.painting_lux[mask].mean())
            if h.painting_lux is not None else None,
        })
    return rows


def compare_renders(paths, out_dir, labels=None, model: str = "auto",
                    force: bool = False, denoise: bool = True) -> dict:
    """Write ``sheet.png``, ``visitor_K.png``, ``summary.json``, ``summary.csv`` and
    ``index.html`` comparing renders, as one set (:class:`lightsim.output.OutputSet`: existing
    ones replaced only with ``force``); returns the summary.

    Raises
    ------
    SceneError
        Fewer than two renders, renders of different sizes, a missing scotopic channel.
    """
    from lightsim.output import OutputSet

    out = Path(out_dir)
    paths = [Path(p) for p in paths]
    if len(paths) < 2:
        raise SceneError("compare needs at least two renders")
    labels = list(labels or [])
    if labels and len(labels) != len(paths):
        raise SceneError(f"{len(labels)} labels for {len(paths)} renders; give one "
                         "label a render", parameter="--labels")
    hypotheses = [load_hypothesis(p, labels[i] if labels else None) for i, p in enumerate(paths)]
    shape = hypotheses[0].xyz.shape
    for h in hypotheses[1:]:
        if h.xyz.shape != shape:
            raise SceneError(f"{h.path.name} is {h.xyz.shape[1]}x{h.xyz.shape[0]}, "
                             f"{hypotheses[0].path.name} is {shape[1]}x{shape[0]}; render them "
                             "at one resolution", file=str(h.path))
    products = ["sheet.png", "summary.json", "summary.csv", "index.html"] + [
        f"visitor_{k}.png" for k in range(len(hypotheses))]
    with OutputSet(out, products, force) as stage:
        return _write_comparison(stage, hypotheses, model, denoise)


def _write_comparison(out: Path, hypotheses, model: str, denoise: bool) -> dict:
    """The sheet, visitor images, summary and page of ``hypotheses``, written into ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    from lightsim.atomic import atomic_path, write_text_atomic
    from lightsim.compare.html import write_index_html
    from lightsim.perception.display import encode_display, visitor_display
    from lightsim.perception.models import estimate_adaptation, perceive
    from lightsim.validate.metrics import delta_e2000_map

    shape = hypotheses[0].xyz.shape
    adaptations = [estimate_adaptation(h.xyz, h.scotopic, white_xy=h.white_xy)
                   for h in hypotheses]
    perceived, parameters = [], []
    for h, adaptation in zip(hypotheses, adaptations):
        display, params = visitor_display(h.xyz, h.scotopic, model, adaptation, h.cones,
                                          h.stderr, h.guides, denoise, h.painting_id)
        perceived.append(encode_display(display))
        parameters.append(params)
    groups = [group_of(h) for h in hypotheses]
    references = {g: groups.index(g) for g in groups}
    commons = {g: adaptations[i] for g, i in references.items()}
    # Colour differences come from the renders as they are (not denoised), like every figure.
    seen_by = {g: perceive(hypotheses[i].xyz, hypotheses[i].scotopic, model, commons[g],
                           hypotheses[i].cones)[0] for g, i in references.items()}
    white = 1.0  # display-relative XYZ: the display peak is the CIELAB white
    de_maps = {}
    for k, h in enumerate(hypotheses):
        if k != references[groups[k]]:
            shown = perceive(h.xyz, h.scotopic, model, commons[groups[k]], h.cones)[0]
            de_maps[k] = delta_e2000_map(_rgb(shown), _rgb(seen_by[groups[k]]), white)

    n = len(hypotheses)
    luminances = [h.xyz[..., 1] for h in hypotheses]
    positive = np.concatenate([y[y > 0].ravel() for y in luminances])
    vmin = max(float(np.percentile(positive, 1)), 1e-6) if positive.size else 1e-3
    vmax = max(float(np.percentile(positive, 99.9)), vmin * 10) if positive.size else 1.0
    rows = 4 if any(h.painting_lux is not None for h in hypotheses) else 3
    fig, axes = plt.subplots(rows + 1, n, figsize=(4.2 * n, 3.2 * (rows + 1)), dpi=100,
                             squeeze=False)
    for k, h in enumerate(hypotheses):
        axes[0, k].imshow(perceived[k])
        axes[0, k].set_title(f"{h.label}\n{parameters[k]['model']} vision, "
                             f"L_A {parameters[k]['adaptation']['photopic_cd_m2']:.3g} cd/m²",
                             fontsize=9)
        shown = axes[1, k].imshow(np.clip(luminances[k], vmin, None), cmap="inferno",
                                  norm=LogNorm(vmin=vmin, vmax=vmax))
        axes[1, k].set_title("luminance (cd/m², log)", fontsize=9)
        fig.colorbar(shown, ax=axes[1, k], fraction=0.046)
        row = 2
        if rows == 4:
            lux = h.painting_lux if h.painting_lux is not None else np.zeros(shape[:2])
            on_painting = (h.painting_id > 0) if h.painting_id is not None else lux > 0
            masked = np.ma.masked_where(~on_painting, lux)
            top = float(np.percentile(lux[on_painting], 99)) if on_painting.any() else 1.0
            shown = axes[2, k].imshow(masked, cmap="viridis", vmin=0, vmax=max(top, 1e-6))
            axes[2, k].set_title("illuminance on the paintings (lx)", fontsize=9)
            fig.colorbar(shown, ax=axes[2, k], fraction=0.046)
            row = 3
        y = luminances[k][luminances[k] > 0]
        axes[row, k].hist(np.log10(y), bins=60, color="0.3")
        axes[row, k].set_xlabel("log10 luminance (cd/m²)", fontsize=8)
        axes[row, k].set_title("histogram", fontsize=9)
        if k in de_maps:
            shown = axes[row + 1, k].imshow(de_maps[k], cmap="magma", vmin=0, vmax=20)
            first = hypotheses[references[groups[k]]].label
            axes[row + 1, k].set_title(f"colour difference vs {first}\n(CIEDE2000; 1 = just "
                                       "noticeable)", fontsize=9)
            fig.colorbar(shown, ax=axes[row + 1, k], fraction=0.046)
        else:
            others = [hypotheses[i].label for i in range(n)
                      if groups[i] == groups[k] and i != k]
            text = (f"reference of the {groups[k]}\ncolour-difference maps" if others else
                    f"no colour-difference map:\nno other hypothesis under {groups[k]}")
            axes[row + 1, k].text(0.5, 0.5, text, ha="center", va="center", fontsize=9)
        for r in range(rows + 1):
            if r != row:
                axes[r, k].set_axis_off()
    fig.tight_layout()
    with atomic_path(out / "sheet.png", suffix=".png") as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)

    images = {}
    for k, h in enumerate(hypotheses):
        name = f"visitor_{k}.png"
        with atomic_path(out / name, suffix=".png") as tmp:
            tmp.write_bytes(_png_bytes(perceived[k]))
        images[h.label] = name
    summary_rows = []
    for k, h in enumerate(hypotheses):
        de = de_maps.get(k)
        summary_rows.append({
            "hypothesis": h.label, "render": str(h.path), "group": groups[k],
            "compared_with": hypotheses[references[groups[k]]].label if de is not None
            else None,
            "model": parameters[k]["model"],
            "adaptation_cd_m2": parameters[k]["adaptation"]["photopic_cd_m2"],
            "common_adaptation_cd_m2": commons[groups[k]].photopic_cd_m2,
            "luminance_mean_cd_m2": float(luminances[k].mean()),
            "luminance_p50_cd_m2": float(np.percentile(luminances[k], 50)),
            "luminance_p95_cd_m2": float(np.percentile(luminances[k], 95)),
            "de2000_mean": float(np.mean(de)) if de is not None else None,
            "de2000_p95": float(np.percentile(de, 95)) if de is not None else None,
            "denoised": parameters[k]["denoised"] is not None,
        })
    paintings = [row for h in hypotheses for row in _painting_rows(h)]
    summary = {"references": {g: hypotheses[i].label for g, i in references.items()},
               "common_adaptations": {g: a.__dict__ for g, a in commons.items()},
               "hypotheses": summary_rows, "paintings": paintings, "images": images,
               "sheet": "sheet.png"}
    write_text_atomic(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(summary_rows[0]))
    writer.writeheader()
    writer.writerows(summary_rows)
    write_text_atomic(out / "summary.csv", buffer.getvalue())
    write_index_html(out / "index.html", hypotheses, perceived, summary,
                     (out / "sheet.png").read_bytes())
    return summary


def _rgb(display_xyz: np.ndarray) -> np.ndarray:
    from lightsim.exr import xyz_to_rec709

    return xyz_to_rec709(display_xyz)
