"""``lightsim capture align PAINTING FRAME --out DIR``: the painting asset placed in its frame.

``PAINTING`` is a painting asset folder (its ``painting.usda``, millimetres) or a mesh file (PLY,
OBJ, GLB, STL; millimetres); ``FRAME`` a photogrammetry mesh or point cloud of the painting in
its frame (PLY, OBJ, GLB, STL; ``frame_units`` says its unit). The start is the identity, or
``init``: a JSON file with a ``matrix`` (4 x 4, painting to frame) or ``pairs`` (``{"painting":
[[x, y, z], ...], "frame": [[x, y, z], ...]}``, three or more points picked on both). The scale
is 1 (the asset is at its measured size), or fixed by ``references`` (``(x1, y1, x2, y2,
distance_mm)``: two points on the painting, in its plane's coordinates, and the distance
measured between them on the object), or estimated by ICP (``estimate_scale``).

Written in ``DIR`` (each file atomically): ``report.json`` (the similarity, its scale, rotation
and translation, the RMS, the matched fraction, the scale's source), ``painting_aligned.ply``
(the painting mesh in the frame's coordinates, mm), ``residuals.png`` (the point-to-plane
residual over the painting) and, for an asset, ``placed.usda`` (the frame mesh and the asset
referenced under the transform, mm).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

__all__ = ["UNITS_MM", "align_files", "read_frame", "read_painting"]

UNITS_MM = {"mm": 1.0, "cm": 10.0, "m": 1000.0}
"""Millimetres per unit of a frame mesh."""

REFERENCE_RMS_MM = 0.1
"""The reference workflow's alignment RMS."""


def read_painting(path) -> dict:
    """The painting's ``vertices`` (N, 3) mm, ``faces`` (M, 3) and ``usda`` (its asset's
    ``painting.usda``, or None for a mesh file)."""
    path = Path(path)
    usda = path / "painting.usda" if path.is_dir() else (path if path.suffix in (
        ".usda", ".usd", ".usdc") else None)
    if usda is None:
        mesh = _load_mesh(path, "painting")
        if not len(mesh["faces"]):
            raise ValueError(f"{path}: the painting is a point cloud; give its mesh or asset")
        return {**mesh, "usda": None}
    from pxr import Usd, UsdGeom

    if not usda.is_file():
        raise ValueError(f"{path}: no painting.usda; give a painting asset folder "
                         "(lightsim capture asset) or a mesh file")
    stage = Usd.Stage.Open(str(usda))
    to_mm = UsdGeom.GetStageMetersPerUnit(stage) * 1000.0
    prim = stage.GetPrimAtPath("/Painting/Canvas")
    if not prim or not prim.IsA(UsdGeom.Mesh):
        raise ValueError(f"{usda}: no mesh at /Painting/Canvas (a painting asset's surface)")
    mesh = UsdGeom.Mesh(prim)
    points = np.array(mesh.GetPointsAttr().Get(), np.float64)
    world = np.array(mesh.ComputeLocalToWorldTransform(Usd.TimeCode.Default()), np.float64)
    points = (points @ world[:3, :3] + world[3, :3]) * to_mm       # USD: row vectors
    counts = np.array(mesh.GetFaceVertexCountsAttr().Get())
    if np.any(counts != 3):
        raise ValueError(f"{usda}: /Painting/Canvas has faces that are not triangles")
    faces = np.array(mesh.GetFaceVertexIndicesAttr().Get(), np.int64).reshape(-1, 3)
    return {"vertices": points, "faces": faces, "usda": usda}


def read_frame(path, units: str = "mm") -> dict:
    """The frame's ``points`` (M, 3) mm, their ``normals`` and ``faces`` (empty for a point
    cloud, whose normals are estimated, :mod:`.normals`)."""
    from capture_pipeline.align.normals import point_normals

    if units not in UNITS_MM:
        raise ValueError(f"--frame-units {units!r}: choose one of {sorted(UNITS_MM)}")
    mesh = _load_mesh(Path(path), "frame")
    points = mesh["vertices"] * UNITS_MM[units]
    if len(mesh["faces"]):
        import trimesh

        normals = trimesh.Trimesh(points, mesh["faces"], process=False).vertex_normals
    else:
        normals = point_normals(points)
    return {"points": points, "normals": np.asarray(normals, np.float64),
            "faces": mesh["faces"]}


def _load_mesh(path: Path, role: str) -> dict:
    import trimesh

    if not path.is_file():
        raise ValueError(f"{path}: the {role} mesh does not exist")
    try:
        loaded = trimesh.load(str(path), process=False)
    except Exception as error:      # trimesh raises many kinds on a bad file
        raise ValueError(f"{path}: not a readable {role} mesh ({error})") from None
    if isinstance(loaded, trimesh.Scene):
        loaded = loaded.to_geometry() if loaded.geometry else None
    vertices = np.asarray(getattr(loaded, "vertices", np.empty((0, 3))), np.float64)
    if len(vertices) < 10 or not np.isfinite(vertices).all():
        raise ValueError(f"{path}: the {role} mesh has {len(vertices)} vertices (or "
                         "non-finite ones); need at least 10")
    faces = np.asarray(getattr(loaded, "faces", np.empty((0, 3))), np.int64).reshape(-1, 3)
    return {"vertices": vertices, "faces": faces}


def _start(init) -> np.ndarray:
    from capture_pipeline.align.pairs import similarity_from_pairs
    from capture_pipeline.specfile import read_spec_file

    if init is None:
        return np.eye(4)
    spec = read_spec_file(Path(init), "start transform")
    if isinstance(spec, dict) and "matrix" in spec:
        matrix = np.asarray(spec["matrix"], np.float64)
        if matrix.shape != (4, 4) or not np.isfinite(matrix).all() or abs(
                np.linalg.det(matrix[:3, :3])) < 1e-12:
            raise ValueError(f"{init}: 'matrix' must be an invertible 4 x 4 similarity")
        return matrix
    if isinstance(spec, dict) and isinstance(spec.get("pairs"), dict):
        pairs = spec["pairs"]
        try:
            return similarity_from_pairs(pairs["painting"], pairs["frame"], with_scale=False)
        except (KeyError, ValueError, TypeError) as error:
            raise ValueError(f"{init}: pairs: {error}") from None
    raise ValueError(f"{init}: give a 'matrix' (4 x 4) or 'pairs' ({{'painting': [[x, y, z], "
                     "...], 'frame': [...]}})")


def _reference_scale(references, vertices: np.ndarray) -> tuple[float, list]:
    from scipy.spatial import cKDTree

    from capture_pipeline.align.icp import scale_from_references

    tree = cKDTree(vertices[:, :2])
    pairs, measured = [], []
    for reference in references:
        x1, y1, x2, y2, distance = (float(v) for v in reference)
        ends = [vertices[tree.query([x, y])[1]] for x, y in ((x1, y1), (x2, y2))]
        pairs.append(ends)
        measured.append(distance)
    try:
        scale = scale_from_references(np.array(pairs), measured)
    except ValueError as error:
        raise ValueError(f"--reference-distance: {error}") from None
    report = [{"points_mm": np.round(p, 3).tolist(), "model_mm": float(np.linalg.norm(
        p[1] - p[0])), "measured_mm": m} for p, m in zip(np.array(pairs), measured)]
    return scale, report


def align_files(painting, frame, out_dir, references=(), init=None,
                estimate_scale: bool = False, frame_units: str = "mm", force: bool = False,
                progress=None) -> dict:
    """Align, write the outputs, return the report (see the module's docstring)."""
    from scipy.spatial import cKDTree

    from capture_pipeline.align.icp import apply_similarity
    from capture_pipeline.align.painting import align_painting
    from lightsim.atomic import write_text_atomic
    from lightsim.output import OutputSet

    output = OutputSet(out_dir, ["report.json", "painting_aligned.ply", "residuals.png",
                                 "placed.usda"], force)
    model = read_painting(painting)
    target = read_frame(frame, frame_units)
    start = _start(init)
    start[:3, :3] /= np.cbrt(np.linalg.det(start[:3, :3]))     # the scale comes from below
    scale_source, reference_report = "unit (the asset's measured size)", []
    if references:
        scale, reference_report = _reference_scale(references, model["vertices"])
        start[:3, :3] *= scale
        scale_source = "reference distances"
    elif estimate_scale:
        scale_source = "estimated by ICP"
    vertices = model["vertices"]
    extent = float(np.ptp(vertices, axis=0).max())
    tree = cKDTree(target["points"])
    probe = vertices[np.linspace(0, len(vertices) - 1, min(len(vertices), 2000)).astype(int)]
    distance, _ = tree.query(apply_similarity(start, probe))
    if np.median(distance) > 0.1 * extent:
        raise ValueError(f"{frame}: at the start the painting lies {np.median(distance):.1f} mm "
                         f"(median) from the frame mesh, {100 * np.median(distance) / extent:.0f}"
                         " % of its size: the meshes do not overlap. Give --init with three "
                         "picked point pairs or a matrix (or check --frame-units)")
    import trimesh

    normals = trimesh.Trimesh(vertices, model["faces"], process=False).vertex_normals
    found = align_painting(vertices, target["points"], target["normals"], start,
                           estimate_scale=estimate_scale and not references,
                           source_normals=normals, progress=progress)
    result = found["result"]
    aligned = apply_similarity(result.matrix, vertices)
    distance, _ = tree.query(aligned, workers=-1)
    matched = float(np.mean(distance < max(1.0, 5 * result.rms_mm)))
    if matched < 0.5:
        raise ValueError(f"{frame}: after ICP only {100 * matched:.0f} % of the painting lies on "
                         "the frame mesh: it does not cover the painting, or the start is too "
                         "far; give --init")
    angle = float(np.degrees(np.arccos(np.clip((np.trace(result.rotation) - 1) / 2, -1, 1))))
    warnings = []
    if result.rms_mm > REFERENCE_RMS_MM:
        warnings.append(f"RMS {result.rms_mm:.3f} mm is above the reference workflow's "
                        f"{REFERENCE_RMS_MM} mm")
    if not result.converged:
        warnings.append(f"ICP stopped after {result.iterations} iterations without converging")
    report = {"painting": str(painting), "frame": str(frame), "frame_units": frame_units,
              "matrix": result.matrix.tolist(), "scale": result.scale,
              "scale_source": scale_source, "references": reference_report,
              "rotation_deg": angle, "translation_mm": result.translation.tolist(),
              "rms_mm": result.rms_mm, "matched_fraction": matched,
              "iterations": result.iterations, "converged": result.converged,
              "overlap_kept": result.overlap, "relief_response": found["relief_response"],
              "relief_start_used": found["relief_used"], "warnings": warnings,
              "method": "relief phase correlation, then point-to-plane ICP (Chen and Medioni "
              "1992), trimmed, Huber-weighted"}
    with output as stage:
        _write_ply(stage / "painting_aligned.ply", aligned, model["faces"])
        residual = _residuals(aligned, target, tree)
        _residual_picture(stage / "residuals.png", vertices, residual, result.rms_mm)
        if model["usda"] is not None:
            _placed_usda(stage / "placed.usda", model["usda"], result.matrix, target,
                         output.folder)
            report["placed"] = str(output.folder / "placed.usda")
        write_text_atomic(stage / "report.json", json.dumps(report, indent=2) + "\n")
    return report


def _residuals(aligned: np.ndarray, target: dict, tree) -> np.ndarray:
    _, index = tree.query(aligned, workers=-1)
    return np.einsum("ij,ij->i", target["normals"][index], aligned - target["points"][index])


def _write_ply(path: Path, vertices: np.ndarray, faces: np.ndarray) -> None:
    import trimesh

    from lightsim.atomic import atomic_path

    with atomic_path(path, suffix=".ply") as tmp:
        trimesh.Trimesh(vertices, faces, process=False).export(str(tmp), file_type="ply")


def _residual_picture(path: Path, vertices: np.ndarray, residual: np.ndarray,
                      rms_mm: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from lightsim.atomic import atomic_path

    chosen = np.linspace(0, len(vertices) - 1, min(len(vertices), 120000)).astype(int)
    limit = max(3 * rms_mm, 1e-3)
    span = np.ptp(vertices[:, :2], axis=0)
    figure, axis = plt.subplots(figsize=(8, 8 * span[1] / max(span[0], 1e-9) + 0.8),
                                constrained_layout=True)
    shown = axis.scatter(vertices[chosen, 0], vertices[chosen, 1], c=residual[chosen], s=0.5,
                         cmap="coolwarm", vmin=-limit, vmax=limit, linewidths=0)
    figure.colorbar(shown, ax=axis, label="point-to-plane residual, mm (beyond ±3 RMS: "
                    "hidden by the frame or not scanned)", shrink=0.8)
    axis.set_aspect("equal")
    axis.set_xlabel("x on the painting, mm")
    axis.set_ylabel("y, mm")
    axis.set_title(f"painting against its frame scan after ICP: RMS {rms_mm:.4f} mm")
    with atomic_path(path, suffix=".png") as tmp:
        figure.savefig(tmp, dpi=90)
    plt.close(figure)


def _placed_usda(path: Path, asset: Path, matrix: np.ndarray, target: dict,
                 final_dir: Path) -> None:
    """``placed.usda``: the frame mesh and the asset referenced under the transform. Written
    at ``path`` (a staging folder) to be read from ``final_dir``: the asset's relative
    reference is made against ``final_dir`` and authored through Sdf after the stage is
    closed, so that nothing tries to resolve it from the staging folder."""
    from pxr import Gf, Sdf, Usd, UsdGeom, Vt

    from lightsim.atomic import atomic_path

    layer = Sdf.Layer.CreateAnonymous(".usda")
    stage = Usd.Stage.Open(layer)
    UsdGeom.SetStageMetersPerUnit(stage, 0.001)
    root = UsdGeom.Xform.Define(stage, "/Framed")
    stage.SetDefaultPrim(root.GetPrim())
    points = Vt.Vec3fArray.FromNumpy(target["points"].astype(np.float32))
    if len(target["faces"]):
        frame = UsdGeom.Mesh.Define(stage, "/Framed/Frame")
        frame.CreatePointsAttr(points)
        frame.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(
            np.full(len(target["faces"]), 3, np.int32)))
        frame.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(
            target["faces"].ravel().astype(np.int32)))
        frame.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    else:
        frame = UsdGeom.Points.Define(stage, "/Framed/Frame")
        frame.CreatePointsAttr(points)
    frame.CreateExtentAttr([tuple(target["points"].min(axis=0)),
                            tuple(target["points"].max(axis=0))])
    painting = UsdGeom.Xform.Define(stage, "/Framed/Painting")
    # the asset's own metres per unit is the same (mm); USD multiplies row vectors
    painting.AddTransformOp().Set(Gf.Matrix4d(np.asarray(matrix, np.float64).T.tolist()))
    del stage
    reference = os.path.relpath(asset.resolve(), Path(final_dir).resolve())
    layer.GetPrimAtPath("/Framed/Painting").referenceList.Prepend(
        Sdf.Reference(reference if reference.startswith(".") else f"./{reference}"))
    with atomic_path(path, suffix=".usda") as tmp:
        tmp.write_text(layer.ExportToString())
