"""The self-contained comparison page: what a visitor sees with an A/B slider, the figures in
plain words, and the sheet's maps with their legends.

Everything is inlined (images as base64 PNG, no script or style from elsewhere), so the page can
be mailed or opened from a USB stick in a museum. Images are shown at their native size: an
upscaled render magnifies its noise.
"""

from __future__ import annotations

import base64
import html
from pathlib import Path

__all__ = ["HYPOTHESIS_COLUMNS", "PAINTING_COLUMNS", "EVIDENCE_COLUMNS", "evidence_rows",
           "write_index_html"]

HYPOTHESIS_COLUMNS = {
    "hypothesis": "Hypothesis",
    "group": "Light",
    "model": "Vision",
    "adaptation_cd_m2": "Eye adapted to (cd/m²)",
    "luminance_mean_cd_m2": "Mean luminance (cd/m²)",
    "luminance_p95_cd_m2": "Brightest 5 % above (cd/m²)",
    "compared_with": "Colours compared with",
    "de2000_mean": "Mean colour difference (ΔE00)",
    "de2000_p95": "Colour difference exceeded by 5 % of the view (ΔE00)",
}
"""Summary key -> plain column heading of the page."""

PAINTING_COLUMNS = {
    "hypothesis": "Hypothesis",
    "painting": "Painting",
    "luminance_mean_cd_m2": "Mean luminance (cd/m²)",
    "contrast_p95_p05": "Contrast (brightest 5 % / darkest 5 %)",
    "illuminance_mean_lx": "Light falling on it (lux)",
}

EVIDENCE_COLUMNS = {
    "level": "Evidence",
    "kind": "Element",
    "prim": "USD prim",
    "source": "What it rests on",
    "hypotheses": "In",
}


def evidence_rows(hypotheses) -> list[dict]:
    """One row per element carrying a ``lightsim:evidence`` in any hypothesis's render JSON
    (its ``evidence`` listing), with the hypotheses it is in ("all" when in every one)."""
    rows: dict[str, dict] = {}
    for h in hypotheses:
        for row in h.record.get("evidence", []):
            entry = rows.setdefault(row["prim"], {**row, "hypotheses": []})
            entry["hypotheses"].append(h.label)
    for entry in rows.values():
        entry["hypotheses"] = ("all" if len(entry["hypotheses"]) == len(hypotheses)
                               else ", ".join(entry["hypotheses"]))
        if entry.get("kind") == "painting":
            entry["source"] += f" (size {entry.get('size')}" + (
                "; placeholder image)" if entry.get("placeholder") else ")")
    return list(rows.values())


_PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>lightsim: {title}</title>
<style>
body {{ font-family: system-ui, sans-serif; margin: 1.5em; background: #111; color: #ddd;
        max-width: 72em; }}
#ab {{ position: relative; line-height: 0; width: {width}px; }}
#ab img {{ display: block; width: {width}px; height: {height}px; }}
#top {{ position: absolute; left: 0; top: 0; clip-path: inset(0 50% 0 0); }}
#handle {{ position: absolute; top: 0; bottom: 0; left: 50%; width: 2px; background: #fff; }}
#slider {{ width: {width}px; }}
.side {{ display: flex; flex-wrap: wrap; gap: 1em; }}
.side figure {{ margin: 0; }}
figcaption {{ font-size: 0.9em; color: #aaa; }}
table {{ border-collapse: collapse; margin-top: 1em; }}
td, th {{ border: 1px solid #444; padding: 0.25em 0.6em; text-align: right; }}
th {{ background: #222; font-weight: normal; }}
td:first-child, th:first-child, td.text {{ text-align: left; }}
label {{ margin-right: 1em; }}
.note {{ color: #aaa; font-size: 0.95em; }}
</style></head>
<body>
<h1>{title}</h1>
<p>What a visitor would see: each image is what the eye makes of the rendered light, adapted to
that light and its level (photopic, mesopic or scotopic vision), at the render's own size.
{denoise_note}</p>
<h2>Side by side</h2>
<div class="side">{figures}</div>
<h2>A against B</h2>
<p><label>left (A) <select id="a">{options_a}</select></label>
<label>right (B) <select id="b">{options_b}</select></label></p>
<div id="ab"><img id="bottom" alt="B" src="{image_b}" width="{width}" height="{height}"><img
 id="top" alt="A" src="{image_a}" width="{width}" height="{height}"><div id="handle"></div></div>
<p><input id="slider" type="range" min="0" max="100" value="50"></p>
<h2>Hypotheses</h2>
<p class="note"><b>Eye adapted to</b>: the luminance the visitor's eye is adapted to (the
log-average of the centre of the view); above 5 cd/m² vision is photopic (cones), below
0.005 cd/m² scotopic (rods), mesopic between. <b>Colour difference</b> (CIEDE2000, ΔE00, CIE
2001): about 1 is just noticeable side by side, above 5 the colours look clearly different. It is
computed only between hypotheses under the same kind of light ({groups}), each against the
first of its kind, under that first one's adaptation; day against night would differ by more
than 20 everywhere and say nothing.</p>
{hypotheses_table}
<h2>Paintings</h2>
{paintings_table}
<h2>What is known of the room</h2>
<p class="note">Every element of the scene carries the evidence behind it:
<b>documented</b> (stated by a source or measured), <b>analogous</b> (taken from a similar element
elsewhere in Villa d'Este), <b>hypothetical</b> (assumed where no source speaks). A study can
swap a hypothetical element for another (a variant set, an abacus entry).</p>
{evidence_table}
<h2>Maps</h2>
<p class="note">Per hypothesis: what a visitor sees; luminance in cd/m² (logarithmic false
colour); the light falling on the paintings in lux; the histogram of luminance; and, under the
same kind of light, the map of colour difference against the first hypothesis.</p>
<img id="sheet" alt="comparison sheet" src="{sheet}" width="{sheet_width}"
 height="{sheet_height}">
<script>
const images = {images_js};
const slider = document.getElementById("slider");
function update() {{
  const v = slider.value;
  document.getElementById("top").style.clipPath = "inset(0 " + (100 - v) + "% 0 0)";
  document.getElementById("handle").style.left = v + "%";
}}
slider.addEventListener("input", update);
document.getElementById("a").addEventListener("change", e => {{
  document.getElementById("top").src = images[e.target.value]; }});
document.getElementById("b").addEventListener("change", e => {{
  document.getElementById("bottom").src = images[e.target.value]; }});
update();
</script>
</body></html>
"""


def _data_uri(png: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def _table(rows: list[dict], columns: dict) -> str:
    if not rows:
        return "<p>none</p>"
    head = "".join(f"<th>{html.escape(title)}</th>" for title in columns.values())
    body = []
    for row in rows:
        cells = []
        for key in columns:
            value = row.get(key)
            text = f"{value:.4g}" if isinstance(value, float) else ("—" if value is None
                                                                   else str(value))
            kind = "" if isinstance(value, (int, float)) else ' class="text"'
            cells.append(f"<td{kind}>{html.escape(text)}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table><tr>{head}</tr>{''.join(body)}</table>"


def write_index_html(path: Path, hypotheses, perceived, summary: dict,
                     sheet_png: bytes) -> Path:
    """Write the page atomically; ``perceived`` are the (H, W, 3) uint8 visitor images,
    ``sheet_png`` the comparison sheet."""
    import io
    import json

    from PIL import Image

    from lightsim.atomic import write_text_atomic
    from lightsim.compare.sheet import _png_bytes

    uris = [_data_uri(_png_bytes(p)) for p in perceived]
    labels = [h.label for h in hypotheses]
    rows = {row["hypothesis"]: row for row in summary["hypotheses"]}
    height, width = perceived[0].shape[:2]
    sheet_width, sheet_height = Image.open(io.BytesIO(sheet_png)).size
    options = lambda selected: "".join(  # noqa: E731
        f'<option value="{i}"{" selected" if i == selected else ""}>{html.escape(label)}</option>'
        for i, label in enumerate(labels))
    figures = "".join(
        f'<figure><img alt="{html.escape(label)}" src="{uri}" width="{width}" '
        f'height="{height}"><figcaption>{html.escape(label)}: {rows[label]["group"]}, '
        f'{rows[label]["model"]} vision, eye adapted to '
        f'{rows[label]["adaptation_cd_m2"]:.3g} cd/m²</figcaption></figure>'
        for label, uri in zip(labels, uris))
    denoised = all(row.get("denoised") for row in summary["hypotheses"])
    page = _PAGE.format(
        title=html.escape(" · ".join(labels)),
        denoise_note=("The images are denoised for display (Open Image Denoise); every figure "
                      "on this page comes from the renders as they are." if denoised else
                      "The images are the renders as they are (not denoised)."),
        figures=figures, width=width, height=height,
        options_a=options(0), options_b=options(1),
        image_a=uris[0], image_b=uris[1],
        images_js=json.dumps(uris),
        groups=" or ".join(sorted({row["group"] for row in summary["hypotheses"]})),
        hypotheses_table=_table(summary["hypotheses"], HYPOTHESIS_COLUMNS),
        paintings_table=_table(summary["paintings"], PAINTING_COLUMNS),
        evidence_table=_table(evidence_rows(hypotheses), EVIDENCE_COLUMNS),
        sheet=_data_uri(sheet_png), sheet_width=sheet_width, sheet_height=sheet_height,
    )
    return write_text_atomic(path, page)
