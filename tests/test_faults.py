"""Faults a long command must survive: SIGINT and SIGKILL mid-render then a resume, two
renders racing into one folder, a full disk, a corrupt or stale checkpoint.

The renders run as real ``lightsim`` processes (``python -m lightsim.cli``) so that the
signals, the lock and the file-size limit act on a process as a user's would.
"""

from __future__ import annotations

import json
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from lightsim.cli import main
from tests import usd_builders as ub

RESOLUTION = "48x32"
LONG_SPP = "65536"      # far more than a test waits for: the signal always comes mid-render


def _textured_plane(path: Path, texture: Path, value: int) -> None:
    from PIL import Image
    from pxr import Sdf, UsdShade

    Image.fromarray(np.full((4, 4, 3), value, np.uint8)).save(texture)
    stage = ub.new_stage(path)
    material, shader = ub.preview_material(stage, "/World/Looks/Tex", ior=1.0)
    tex = UsdShade.Shader.Define(stage, "/World/Looks/Tex/Albedo")
    tex.CreateIdAttr("UsdUVTexture")
    tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(f"./{texture.name}")
    tex.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
    shader.GetInput("diffuseColor").ConnectToSource(tex.ConnectableAPI(), "rgb")
    ub.lit_plane(stage, material, st=True).Save()


@pytest.fixture
def scene(tmp_path):
    path = tmp_path / "plane.usda"
    _textured_plane(path, tmp_path / "albedo.png", 128)
    return path


def _lightsim(*args, **kwargs) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "lightsim.cli", *map(str, args)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kwargs)


def _wait_for(path: Path, process: subprocess.Popen, timeout: float = 120.0) -> None:
    start = time.monotonic()
    while not path.exists():
        assert process.poll() is None, process.communicate()
        assert time.monotonic() - start < timeout, f"{path} never appeared"
        time.sleep(0.05)


def _render_args(scene, out, spp=LONG_SPP):
    return ["render", str(scene), "--out", str(out), "--spp", spp, "--resolution", RESOLUTION]


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL])
def test_a_render_stopped_mid_way_resumes_from_its_checkpoint(scene, tmp_path, sig):
    """Stopped by Ctrl-C (exit 130, a message) or killed, a render leaves its checkpoint and no
    product; the same command then resumes (saying so without -v) and the lock the dead
    process held is free."""
    out = tmp_path / "out"
    checkpoint = out / ".plane.checkpoint.npz"
    process = _lightsim(*_render_args(scene, out, "4096"))
    _wait_for(checkpoint, process)
    process.send_signal(sig)
    _, err = process.communicate(timeout=60)
    if sig == signal.SIGINT:
        assert process.returncode == 130 and "interrupted" in err, err
    else:
        assert process.returncode == -signal.SIGKILL
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == []
    with np.load(checkpoint) as saved:
        done = int(saved["spp"])
    assert 0 < done < 4096
    resumed = _lightsim(*_render_args(scene, out, "4096"))
    _, err = resumed.communicate(timeout=600)
    assert resumed.returncode == 0, err
    assert "resuming" in err
    record = json.loads((out / "plane.json").read_text())
    assert record["sampling"]["resumed"] is True and record["spp"] == 4096
    assert not checkpoint.exists()
    assert sorted(p.name for p in out.iterdir()) == ["plane.exr", "plane.json", "plane.png"]


def test_a_second_render_into_the_same_folder_is_refused_while_the_first_runs(scene, tmp_path):
    out = tmp_path / "out"
    first = _lightsim(*_render_args(scene, out))
    _wait_for(out / ".plane.checkpoint.npz", first)
    try:
        second = _lightsim(*_render_args(scene, out, "8"))
        _, err = second.communicate(timeout=120)
        assert second.returncode == 2
        assert f"pid {first.pid}" in err and "writing into this folder" in err
        assert "Traceback" not in err
    finally:
        first.kill()
        first.communicate()
    assert not (out / "plane.exr").exists()


def test_a_full_disk_leaves_no_product_and_names_the_file(scene, tmp_path):
    """A file-size limit (RLIMIT_FSIZE) makes every write past 64 kB fail with EFBIG, as a
    full disk fails with ENOSPC: exit 2, one line naming the file, no EXR, PNG or JSON left."""
    out = tmp_path / "out"

    def small_disk():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (64 * 1024, 64 * 1024))

    process = _lightsim("render", scene, "--out", out, "--spp", "16", "--resolution",
                        "160x120", preexec_fn=small_disk)
    _, err = process.communicate(timeout=300)
    assert process.returncode == 2, err
    assert "Traceback" not in err and "File too large" in err and str(out) in err
    left = sorted(p.name for p in out.iterdir()) if out.exists() else []
    assert not any(name.startswith("plane.") for name in left), left
    assert not [p for p in (out.rglob(".staging-*") if out.exists() else [])]


def _stop_after_first_pass(scene, out, **settings):
    from lightsim.render import RenderSettings, render_channels

    out.mkdir(parents=True, exist_ok=True)
    checkpoint = out / ".plane.checkpoint.npz"

    def stop(image, count):
        raise KeyboardInterrupt

    # the checkpoint is written after the pass; stop at the second pass's callback
    calls = []

    def second(image, count):
        calls.append(count)
        if len(calls) == 2:
            stop(image, count)

    with pytest.raises(KeyboardInterrupt):
        render_channels(scene, settings=RenderSettings(**settings), checkpoint=checkpoint,
                        on_pass=second)
    return checkpoint


def test_a_checkpoint_of_a_changed_texture_is_not_resumed(scene, tmp_path, caplog):
    """The issue's stale resume: a render killed, its texture changed, rerun. The checkpoint's
    key digests every asset the stage uses, so the rerun starts again and renders the new
    texture (at 128 -> 255, twice as bright), not a mix of the two."""
    settings = dict(spp=64, pass_spp=16, resolution=(12, 8), seed=1)
    checkpoint = _stop_after_first_pass(scene, tmp_path / "out", **settings)
    assert checkpoint.exists()
    _textured_plane(scene, tmp_path / "albedo.png", 255)
    from lightsim.render import RenderSettings, render_channels

    channels, record = render_channels(scene, settings=RenderSettings(**settings),
                                       checkpoint=checkpoint)
    assert record["sampling"]["resumed"] is False
    assert "changed since it was written" in caplog.text
    clean, _ = render_channels(scene, settings=RenderSettings(**settings))
    np.testing.assert_allclose(channels[..., 1], clean[..., 1], rtol=1e-5)


def test_a_corrupt_checkpoint_is_discarded_with_a_warning_and_force_clears_one(scene, tmp_path,
                                                                              caplog):
    out = tmp_path / "out"
    out.mkdir()
    checkpoint = out / ".plane.checkpoint.npz"
    checkpoint.write_bytes(b"PK\x03\x04 not a zip at all")
    assert main(_render_args(scene, out, "8")) == 0
    assert "discarding unreadable checkpoint" in caplog.text
    assert not checkpoint.exists()
    settings = dict(spp=64, pass_spp=16, resolution=(48, 32), seed=0)
    _stop_after_first_pass(scene, out / "again", **settings)
    assert (out / "again" / ".plane.checkpoint.npz").exists()
    assert main(["render", str(scene), "--out", str(out / "again"), "--spp", "64",
                 "--resolution", RESOLUTION, "--force"]) == 0
    record = json.loads((out / "again" / "plane.json").read_text())
    assert record["sampling"]["resumed"] is False


def test_every_writing_command_has_force():
    """The output contract: each subcommand that writes files offers --force."""
    from lightsim.cli import build_parser

    parser = build_parser()
    writers = []

    def walk(action_parser, path):
        for action in action_parser._actions:
            if hasattr(action, "choices") and isinstance(action.choices, dict):
                for name, sub in action.choices.items():
                    walk(sub, path + [name])
        options = {o for a in action_parser._actions for o in a.option_strings}
        if "--out" in options or "--report" in options:
            writers.append((" ".join(path), "--force" in options))

    walk(parser, [])
    assert len(writers) >= 18
    assert [name for name, has in writers if not has] == []


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    """A rendered 32-LED session of 128 x 192 px and the smallest budget that solves it in
    16-row bands (8 bands, two passes with ``near``: long enough to be stopped mid-way)."""
    from capture_pipeline.ps.tiled import band_rows

    folder = tmp_path_factory.mktemp("rig")
    assert main(["capture", "synthesize", "--out", str(folder), "--size", "128", "192",
                 "--alpha", "0.2"]) == 0
    budget = next(mb for mb in range(200, 600) if _rows_or_zero(band_rows, mb) >= 16)
    return folder / "rig.json", f"{budget}MB"


def _rows_or_zero(band_rows, mb):
    try:
        return band_rows(mb * 2**20, 32, 192, 128, lobe=True)
    except ValueError:
        return 0


def test_photometric_stereo_killed_mid_way_resumes_to_the_same_maps(rig, tmp_path):
    from capture_pipeline.maps import read_map

    manifest, memory = rig
    out = tmp_path / "ps"
    args = ["capture", "ps", manifest, "--out", out, "--method", "near", "--memory", memory]
    process = _lightsim(*args)
    start = time.monotonic()
    while not list((out / ".tiles").glob("band_*.npz")):
        assert process.poll() is None and time.monotonic() - start < 120, process.communicate()
        time.sleep(0.02)
    process.kill()
    process.communicate()
    assert not (out / "report.json").exists() and not (out / "normal.exr").exists()
    again = _lightsim(*args)
    _, err = again.communicate(timeout=600)
    assert again.returncode == 0, err
    report = json.loads((out / "report.json").read_text())
    assert report["bands_resumed"] >= 1 and "resumed:" in err
    assert not (out / ".tiles").exists()
    assert main(["capture", "ps", str(manifest), "--out", str(tmp_path / "clean"), "--method",
                 "near", "--memory", memory]) == 0
    for name in ("normal", "albedo"):
        np.testing.assert_allclose(read_map(out, name)[0], read_map(tmp_path / "clean", name)[0],
                                   atol=1e-6)


def test_a_capture_session_interrupted_keeps_its_finished_work_and_resumes(rig, tmp_path):
    manifest, memory = rig
    session = tmp_path / "session.yaml"
    session.write_text(manifest.with_name("session.yaml").read_text().replace(
        "rig: rig.json", f"rig: {manifest}").replace(
        "photometric_stereo: {method: near}", f"photometric_stereo: {{method: near, memory: "
                                              f"{memory}}}"))
    out = tmp_path / "run"
    process = _lightsim("capture", "run", session, "--out", out)
    start = time.monotonic()
    while not list((out / "ps" / ".tiles").glob("band_*.npz")):
        assert process.poll() is None and time.monotonic() - start < 120, process.communicate()
        time.sleep(0.02)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 130 and "interrupted" in err, err
    assert not (out / "report.json").exists()
    again = _lightsim("capture", "run", session, "--out", out)
    said, err = again.communicate(timeout=600)
    assert again.returncode == 0, err
    assert "ps: ran" in said and "resumed:" in err
    assert json.loads((out / "ps" / "report.json").read_text())["bands_resumed"] >= 1


@pytest.mark.parametrize("command", ["synthesize", "validate"])
def test_a_killed_command_leaves_no_product_and_the_rerun_cleans_up(command, scene, tmp_path):
    """Commands with no resume state (a synthetic session's 32 renders, a validation's two
    ground truths) killed mid-way: no product under its name, and the same command then
    finishes and leaves no staging folder or lock behind."""
    out = tmp_path / "out"
    args = {"synthesize": ["capture", "synthesize", "--out", out, "--size", "128", "192"],
            "validate": ["validate", scene, "--candidate", "builtin", "--out", out, "--spp",
                         "4096", "--resolution", RESOLUTION]}[command]
    products = {"synthesize": "session.yaml", "validate": "report.json"}[command]
    process = _lightsim(*args)
    start = time.monotonic()
    while not (out.exists() and list(out.glob(".staging-*"))):
        assert process.poll() is None and time.monotonic() - start < 120, process.communicate()
        time.sleep(0.01)
    process.kill()
    process.communicate()
    assert not (out / products).exists()
    again = _lightsim(*args)
    _, err = again.communicate(timeout=600)
    assert again.returncode == 0, err
    assert (out / products).exists()
    assert not [p.name for p in out.iterdir() if p.name.startswith(".")]
