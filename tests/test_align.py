"""Aligning a painting with a photogrammetry scan of it in its frame (capture_pipeline.align),
against a synthetic panel whose true pose and scale are known: brush-stroke relief on a warped
panel, a frame whose lip hides the panel's edge, a scan on another grid with 0.02 mm noise."""

import json

import numpy as np
import pytest

from capture_pipeline.align import (apply_similarity, icp_point_to_plane, point_normals,
                                    rotation_matrix, similarity_from_pairs, similarity_matrix)

TRUE_SCALE = 1.004
"""The asset's millimetres against the real ones (a 0.4 % error of the capture's pitch)."""


@pytest.fixture(scope="module")
def framed():
    """The painting (its asset coordinates) and the scan moved into a photogrammetry frame by a
    known similarity (30 deg about a skew axis, 310 mm away)."""
    import trimesh

    from capture_pipeline.synthetic import framed_painting

    scene = framed_painting(scan_pitch_mm=0.6)
    axis = np.array([0.3, 0.5, 0.8]) / np.linalg.norm([0.3, 0.5, 0.8])
    rotation, translation = rotation_matrix(np.radians(30) * axis), np.array([120., -40., 310.])
    normals = trimesh.Trimesh(scene["scan"].vertices, scene["scan"].faces,
                              process=False).vertex_normals
    source = scene["painting"].vertices / TRUE_SCALE
    return {"source": source, "faces": scene["painting"].faces,
            "source_normals": trimesh.Trimesh(source, scene["painting"].faces,
                                              process=False).vertex_normals,
            "target": scene["scan"].vertices @ rotation.T + translation,
            "target_faces": scene["scan"].faces, "normals": normals @ rotation.T,
            "truth": similarity_matrix(rotation, translation, TRUE_SCALE),
            "depth": scene["depth"], "visible": scene["visible"]}


def _start(framed, seed, degrees=5.0, offset_mm=20.0, scale=1.0):
    """The truth turned by ``degrees`` about a random axis through the painting's centre and
    moved ``offset_mm`` in a random direction, with the given scale."""
    rng = np.random.default_rng(seed)
    axis = rng.normal(size=3)
    shift = rng.normal(size=3)
    centre = apply_similarity(framed["truth"], framed["source"]).mean(axis=0)
    turn = rotation_matrix(np.radians(degrees) * axis / np.linalg.norm(axis))
    start = framed["truth"].copy()
    start[:3, :3] = turn @ start[:3, :3] / TRUE_SCALE * scale
    start[:3, 3] = turn @ (start[:3, 3] - centre) + centre + offset_mm * shift / np.linalg.norm(
        shift)
    return start


def _error_mm(framed, matrix, points=None):
    points = framed["source"] if points is None else points
    moved = apply_similarity(matrix, points) - apply_similarity(framed["truth"], points)
    return float(np.sqrt(np.mean(np.sum(moved ** 2, axis=1))))


@pytest.mark.parametrize("seed", [0, 3])
def test_painting_pose_and_scale_from_5_deg_and_20_mm_away(framed, seed):
    """Pose and scale from a start 5 deg and 20 mm off, scale unknown (started at 1): the
    painting's points within 0.05 mm RMS of their true place (the issue's figure; measured
    0.009 mm for both starts), the scale to 1e-4 (measured 1.00396 for 1.004). 200 x 150 mm,
    120701 points, 88 % of them seen by the scan. (500 x 375 mm, 1 M points:
    benchmarks/align.py.)"""
    from capture_pipeline.align import align_painting

    start = _start(framed, seed)
    assert _error_mm(framed, start) > 19.0
    found = align_painting(framed["source"], framed["target"], framed["normals"], start,
                           estimate_scale=True, source_normals=framed["source_normals"],
                           sample=30000)
    result = found["result"]
    error = _error_mm(framed, result.matrix)
    print(f"seed {seed}: {error:.4f} mm RMS, scale {result.scale:.5f}, RMS residual "
          f"{result.rms_mm:.4f} mm, {result.iterations} iterations, relief response "
          f"{found['relief_response']:.2f}")
    assert error < 0.05
    assert abs(result.scale - TRUE_SCALE) < 1e-4
    assert result.converged and found["relief_used"]
    assert result.rms_mm < 0.03                  # the scan's noise is 0.02 mm


def test_relief_phase_correlation_finds_the_in_plane_pose(framed):
    """Turned 4 deg and moved 20 mm in the painting's plane: the relief's phase correlation
    brings every point within 0.3 mm of its place (measured 0.12 mm), where ICP from the
    same start crawls (on a 500 x 375 mm panel it needed 300 iterations)."""
    from capture_pipeline.align import register_relief

    c, s = np.cos(np.radians(4)), np.sin(np.radians(4))
    offset = np.eye(4)
    offset[:2, :2] = [[c, -s], [s, c]]
    offset[:2, 3] = [100 - 100 * c + 75 * s + 12.0, 75 - 100 * s - 75 * c - 16.0]
    painting_frame = np.linalg.inv(framed["truth"] @ offset)        # scan in the start's frame
    target = apply_similarity(painting_frame, framed["target"])
    motion, response = register_relief(framed["source"], target)
    error = _error_mm(framed, framed["truth"] @ offset @ motion)
    print(f"relief registration: {error:.3f} mm RMS, response {response:.2f}")
    assert error < 0.3 and response > 0.5


def test_residuals_along_the_paintings_normals_are_not_pulled_by_scan_noise(framed):
    """From the true pose, along the scan's noisy vertex normals ICP drifts 0.035 mm RMS; along
    the painting's own normals it stays within 0.015 mm (measured 0.007)."""
    from capture_pipeline.align import icp_point_to_plane

    kwargs = {"estimate_scale": False, "sample": 30000}
    along_scan = icp_point_to_plane(framed["source"], framed["target"], framed["normals"],
                                    framed["truth"], **kwargs)
    along_painting = icp_point_to_plane(framed["source"], framed["target"], framed["normals"],
                                        framed["truth"], source_normals=framed[
                                            "source_normals"], **kwargs)
    scan_error, painting_error = (_error_mm(framed, r.matrix) for r in (along_scan,
                                                                       along_painting))
    print(f"from the truth: {scan_error:.4f} mm along the scan's normals, "
          f"{painting_error:.4f} mm along the painting's")
    assert painting_error < 0.015 < 0.025 < scan_error


def test_trimming_is_what_keeps_the_frame_from_pulling(framed):
    """Every pair kept (no trimming): the frame's lip over the panel's hidden edge drags the
    painting millimetres off (measured 4.1 mm RMS, scale 0.947)."""
    result = icp_point_to_plane(framed["source"], framed["target"], framed["normals"],
                                _start(framed, 0), estimate_scale=True, sample=30000,
                                overlap=1.0)
    assert _error_mm(framed, result.matrix) > 1.0


def test_pairs_give_the_similarity_in_closed_form():
    rng = np.random.default_rng(2)
    points = rng.uniform(-100, 100, (6, 3))
    truth = similarity_matrix(rotation_matrix([0.3, -1.1, 0.4]), [5.0, -7.0, 2.0], 1.7)
    found = similarity_from_pairs(points, apply_similarity(truth, points))
    np.testing.assert_allclose(found, truth, atol=1e-9)
    rigid = similarity_from_pairs(points, apply_similarity(truth, points), with_scale=False)
    assert abs(np.linalg.det(rigid[:3, :3]) - 1.0) < 1e-9
    mirrored = points * [1, 1, -1]            # a reflection is not a rotation: det stays +1
    assert np.linalg.det(similarity_from_pairs(points, mirrored)[:3, :3]) > 0
    with pytest.raises(ValueError, match="collinear"):
        line = np.outer(np.arange(4.0), [1.0, 2.0, 3.0])
        similarity_from_pairs(line, line)


def test_point_cloud_normals_on_a_sphere():
    """Hoppe normals of 20000 random points on a 100 mm sphere, 12 neighbours (about 5 mm
    around each point, 2.8 deg of arc): 0.41 deg from the radial direction on average (up to
    sign), 2.2 deg at worst, where the neighbours fall on one side."""
    rng = np.random.default_rng(4)
    radial = rng.normal(size=(20000, 3))
    radial /= np.linalg.norm(radial, axis=1, keepdims=True)
    normals = point_normals(100.0 * radial)
    angle = np.degrees(np.arccos(np.clip(np.abs(np.sum(normals * radial, axis=1)), 0, 1)))
    assert angle.mean() < 0.6 and angle.max() < 2.8


def _asset(framed, folder):
    """A painting asset of the framed panel's surface (maps through the contract)."""
    from capture_pipeline.asset import write_painting_asset
    from capture_pipeline.maps import write_map
    from capture_pipeline.synthetic import _normals_of

    depth = framed["depth"] / TRUE_SCALE
    pitch = 0.5 / TRUE_SCALE
    maps = folder / "maps"
    h, w = depth.shape
    write_map(maps, "albedo", np.full((h, w, 3), 0.4, np.float32), pitch_mm=pitch)
    write_map(maps, "normal", _normals_of(depth, pitch), pitch_mm=pitch)
    write_map(maps, "roughness", np.full((h, w), 0.2, np.float32), pitch_mm=pitch)
    write_map(maps, "depth", depth, units="mm", pitch_mm=pitch)
    write_painting_asset(maps, folder / "asset", "wood", ((w - 1) * pitch, (h - 1) * pitch))
    return folder / "asset", float(np.median(depth))


def test_capture_align_places_the_asset_in_its_frame(framed, tmp_path, capsys):
    """``lightsim capture align ASSET FRAME.ply --init pairs.json --reference-distance ...``:
    three corners picked 3 mm off, the scale from two measured distances (0.02 mm tape error);
    the placed asset's canvas (composed through USD) within 0.05 mm RMS of its true place
    (measured 0.008 mm)."""
    import trimesh
    from pxr import Usd, UsdGeom

    from lightsim.cli import main

    asset, median = _asset(framed, tmp_path)
    frame = tmp_path / "frame.ply"
    trimesh.Trimesh(framed["target"], framed["target_faces"], process=False).export(str(frame))
    rng = np.random.default_rng(7)
    corners = np.array([[0.0, 0.0, 0.0], [199.0, 0.0, 0.0], [199.0, 149.0, 0.0]]) / TRUE_SCALE
    picked = apply_similarity(framed["truth"], corners) + rng.normal(0, 3.0 / np.sqrt(3), (3, 3))
    (tmp_path / "pairs.json").write_text(json.dumps(
        {"pairs": {"painting": corners.tolist(), "frame": picked.tolist()}}))
    w_mm, h_mm = 200 / TRUE_SCALE, 150 / TRUE_SCALE
    out = tmp_path / "aligned"
    code = main(["capture", "align", str(asset), str(frame), "--out", str(out), "--init",
                 str(tmp_path / "pairs.json"), "--reference-distance", "0", "0", f"{w_mm}", "0",
                 "200.02", "--reference-distance", "0", "0", "0", f"{h_mm}", "149.99"])
    assert code == 0, capsys.readouterr().err
    report = json.loads((out / "report.json").read_text())
    assert report["scale_source"] == "reference distances"
    assert abs(report["scale"] - TRUE_SCALE) < 2e-4
    assert report["rms_mm"] < 0.03 and not report["warnings"]
    stage = Usd.Stage.Open(str(out / "placed.usda"))
    canvas = UsdGeom.Mesh(stage.GetPrimAtPath("/Framed/Painting/Canvas"))
    points = np.array(canvas.GetPointsAttr().Get(), np.float64)
    world = np.array(canvas.ComputeLocalToWorldTransform(Usd.TimeCode.Default()))
    placed = points @ world[:3, :3] + world[3, :3]
    expected = apply_similarity(framed["truth"], points + [0, 0, median])
    error = float(np.sqrt(np.mean(np.sum((placed - expected) ** 2, axis=1))))
    print(f"placed asset: {error:.4f} mm RMS, scale {report['scale']:.5f}")
    assert error < 0.05
    aligned = trimesh.load(str(out / "painting_aligned.ply"), process=False)
    np.testing.assert_allclose(aligned.vertices, placed, atol=1e-3)
    assert (out / "residuals.png").stat().st_size > 10000


def test_capture_align_refuses_a_frame_elsewhere_and_a_bad_file(framed, tmp_path, capsys):
    """A frame scan 2 m away (no overlap at the start) and a file that is no mesh: exit 2,
    the file named, nothing written."""
    import trimesh

    from lightsim.cli import main

    painting = tmp_path / "painting.ply"
    trimesh.Trimesh(framed["source"], framed["faces"], process=False).export(str(painting))
    far = tmp_path / "far.ply"
    trimesh.Trimesh(framed["target"] + 2000.0, framed["target_faces"],
                    process=False).export(str(far))
    out = tmp_path / "out"
    assert main(["capture", "align", str(painting), str(far), "--out", str(out)]) == 2
    message = capsys.readouterr().err
    assert "far.ply" in message and "do not overlap" in message and "--init" in message
    broken = tmp_path / "broken.ply"
    broken.write_text("ply\nthis is not a mesh\n")
    assert main(["capture", "align", str(painting), str(broken), "--out", str(out)]) == 2
    assert "broken.ply" in capsys.readouterr().err
    assert not out.exists()
