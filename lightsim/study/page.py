"""A study's comparison sheets (one per camera; per date and hour too when a camera has many
jobs) and its page: pick any two jobs and see what a visitor would see under each, at the
images' native size, with their figures and, when one is the other's baseline, the CIEDE2000
map between them."""

from __future__ import annotations

import html
import json
from pathlib import Path

__all__ = ["write_study_sheets", "write_study_page"]

_HYPOTHESIS_FREE = ("camera", "date", "hour")


def _label(job) -> str:
    parts = [str(v) for a, v in job.values.items() if a not in _HYPOTHESIS_FREE]
    return " · ".join(parts) or job.id


def write_study_sheets(study, out: Path, records: dict) -> list[dict]:
    """One ``lightsim compare`` sheet per group of finished jobs; returns ``[{group, folder,
    jobs}]``."""
    from lightsim.compare.sheet import compare_renders
    from lightsim.study.run import SHEET_MAX

    groups: dict = {}
    for job in study.jobs:
        if job.id in records:
            groups.setdefault(job.values.get("camera", "default-camera"), []).append(job)
    final = {}
    for camera, jobs in groups.items():
        if len(jobs) <= SHEET_MAX:
            final[(camera,)] = jobs
            continue
        for job in jobs:
            final.setdefault((camera, job.values.get("date"), job.values.get("hour")),
                             []).append(job)
    sheets = []
    for key, jobs in final.items():
        if len(jobs) < 2:
            continue
        name = "__".join(str(k).rsplit("/", 1)[-1].replace(":", "") for k in key if k)
        folder = out / "sheets" / (name or "all")
        labels = [_label(j) for j in jobs]
        if len(set(labels)) < len(labels):
            labels = [j.id for j in jobs]
        compare_renders([out / "jobs" / j.id / records[j.id]["outputs"]["exr"] for j in jobs],
                        folder, labels=labels, force=True)
        sheets.append({"group": name, "folder": str(folder.relative_to(out)),
                       "jobs": [j.id for j in jobs]})
    return sheets


_PAGE = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>Study: {title}</title>
<style>
body {{ font-family: system-ui, sans-serif; margin: 1.5em; color: #222; }}
figure {{ display: inline-block; margin: 0 1em 1em 0; vertical-align: top; }}
figcaption {{ max-width: 28em; font-size: 90%; }}
table {{ border-collapse: collapse; font-size: 90%; margin: 0.5em 0 1em; }}
td, th {{ border: 1px solid #bbb; padding: 0.2em 0.5em; text-align: right; }}
th {{ background: #eee; }} td:first-child, th:first-child {{ text-align: left; }}
.note {{ max-width: 60em; color: #444; }} .failed {{ color: #a00; }}
</style></head><body>
<h1>Study: {title}</h1>
<p class="note">{count} renders of <code>{scene}</code>. Pick two to compare. The images show
what a visitor would see, each under the visitor's own adaptation (denoised for display; every
figure comes from the renders as they are). <b>CIEDE2000</b> is the colour difference a visitor
adapted to the baseline would see between the two renders (1 is about just noticeable, above
10 is a different colour); it is computed between a job and its baseline ({baseline}).
The <b>adapting luminance</b> decides the vision: photopic above about 5 cd/m², mesopic
between, scotopic below about 0.005 cd/m².</p>
<label>A <select id="a">{options_a}</select></label>
<label>B <select id="b">{options_b}</select></label>
<div>
<figure><img id="img-a" alt="A"><figcaption id="cap-a"></figcaption></figure>
<figure><img id="img-b" alt="B"><figcaption id="cap-b"></figcaption></figure>
<figure id="de-figure"><img id="img-de" alt="CIEDE2000 map"><figcaption id="cap-de">
</figcaption></figure>
</div>
<table id="rows"></table>
<h2>Comparison sheets</h2>
{sheets}
{failed}
<script>
const jobs = {jobs};
const columns = {columns};
function show(which) {{
  const job = jobs[document.getElementById(which).value];
  const img = document.getElementById("img-" + which);
  img.src = job.visitor; img.width = job.width; img.height = job.height;
  const caption = document.getElementById("cap-" + which);
  caption.textContent =
    job.id + ": " + job.vision + " vision, eye adapted to " + job.adaptation + " cd/m²";
  if (job.animation) {{
    const link = document.createElement("a");
    link.href = job.animation; link.textContent = " (the flames' flicker, animated)";
    caption.appendChild(link);
  }}
}}
function update() {{
  show("a"); show("b");
  const a = jobs[document.getElementById("a").value];
  const b = jobs[document.getElementById("b").value];
  const de = (b.baseline === a.id) ? b : (a.baseline === b.id) ? a : null;
  const figure = document.getElementById("de-figure");
  figure.style.display = de ? "inline-block" : "none";
  if (de) {{
    document.getElementById("img-de").src = de.de_map;
    document.getElementById("cap-de").textContent =
      "CIEDE2000 of " + de.id + " against " + de.baseline + " (black 0, yellow 20 and above)";
  }}
  const table = document.getElementById("rows");
  table.innerHTML = "<tr>" + Object.values(columns).map(c => "<th>" + c + "</th>").join("")
    + "</tr>";
  for (const job of [a, b]) for (const row of job.rows) {{
    table.innerHTML += "<tr>" + Object.keys(columns).map(k => {{
      const v = row[k];
      return "<td>" + (v === null || v === undefined ? "—" :
        (typeof v === "number" ? v.toPrecision(4) : v)) + "</td>"; }}).join("") + "</tr>";
  }}
}}
document.getElementById("a").addEventListener("change", update);
document.getElementById("b").addEventListener("change", update);
update();
</script>
</body></html>
"""


def write_study_page(path: Path, study, out: Path, records: dict, rows: list, sheets: list,
                     failed: dict) -> None:
    """Write ``index.html`` (atomically) for the finished jobs in ``records``."""
    from PIL import Image

    from lightsim.atomic import write_text_atomic
    from lightsim.study.table import COLUMNS

    jobs = []
    for job in study.jobs:
        if job.id not in records:
            continue
        visitor = out / "jobs" / job.id / "visitor.png"
        width, height = Image.open(visitor).size
        base = study.baseline_of(job)
        has_de = base is not None and (out / "de2000" / f"{job.id}.png").is_file()
        record = records[job.id]
        jobs.append({"id": job.id, "visitor": f"jobs/{job.id}/visitor.png", "width": width,
                     "height": height, "vision": record.get("vision"),
                     "adaptation": f"{record.get('adaptation_cd_m2', 0):.3g}",
                     "baseline": base.id if has_de else None,
                     "de_map": f"de2000/{job.id}.png" if has_de else None,
                     "animation": (f"jobs/{job.id}/{record['outputs']['animation']}"
                                   if "animation" in record.get("outputs", {}) else None),
                     "rows": [r for r in rows if r["job"] == job.id]})
    columns = {"job": "job", **{a: a for a in study.axes},
               **{k: v for k, v in COLUMNS.items() if k != "job"}}

    def options(selected):
        return "".join(f'<option value="{i}"{" selected" if i == selected else ""}>'
                       f'{html.escape(j["id"])}</option>' for i, j in enumerate(jobs))

    sheet_links = "".join(
        f'<li><a href="{html.escape(s["folder"])}/index.html">{html.escape(s["group"])}</a>: '
        f'{len(s["jobs"])} renders</li>' for s in sheets) or "<li>none</li>"
    failed_text = ("<h2 class=\"failed\">Failed jobs</h2><ul>" + "".join(
        f"<li class=\"failed\">{html.escape(k)}: {html.escape(str(r.get('error')))}</li>"
        for k, r in sorted(failed.items())) + "</ul>") if failed else ""
    baseline = ", ".join(f"{k} = {v}" for k, v in study.baseline.items()) or "none named"
    page = _PAGE.format(
        title=html.escape(study.path.stem), count=len(jobs), scene=html.escape(str(study.scene)),
        baseline=html.escape(baseline), options_a=options(0),
        options_b=options(min(1, len(jobs) - 1)), sheets=f"<ul>{sheet_links}</ul>",
        failed=failed_text, jobs=json.dumps(jobs).replace("</", "<\\/"),
        columns=json.dumps(columns))
    write_text_atomic(path, page)
