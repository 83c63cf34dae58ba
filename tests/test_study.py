"""``lightsim study``: study files checked line by line, jobs on a real dask.distributed
``LocalCluster`` with two worker processes, resumption, faults (a worker killed mid-study, the
study interrupted, a job with bad input, an unreachable scheduler) and the physics of what a
study varies (an abacus swap changes the lux on the painting by the two sources' ratio)."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from lightsim.errors import SceneError

ROOT = Path(__file__).resolve().parents[1]
CAMERINO = ROOT / "scenes" / "camerino.usda"
RENDER = "render: {resolution: 48x32, spp: 8, pass_spp: 4}\n"


def _write(folder: Path, body: str, name: str = "study.yaml") -> Path:
    path = folder / name
    path.write_text(body)
    return path


def _camerino_study(folder: Path, axes: str, extra: str = RENDER) -> Path:
    return _write(folder, f"scene: {CAMERINO}\naxes:\n{axes}{extra}")


@pytest.mark.parametrize("axes, line, words", [
    ("  lighting: [night_candles, by_moonlight]\n", 3, "no variant 'by_moonlight'"),
    ("  camera: [/Camerino/Cameras/Nowhere]\n", 3, "no camera"),
    ("  lighting: [day]\n  source:\n    - {candle/beeswax: candle/whale-oil}\n", 5,
     "no abacus entry 'candle/whale-oil'"),
    ("  lighting: [day]\n  date: [1572-13-40]\n", 4, "not a date"),
    ("  lighting: [day]\n  hour: [\"25:00\"]\n", 4, "not a hour"),
    ("  weather: [rain]\n", 3, "not a variant set"),
    ("  lighting: [night_candles]\n  source:\n    - {lamp/olive-oil: candle/tallow}\n", 5,
     "nothing would be swapped"),
])
def test_bad_study_values_are_refused_with_their_line(tmp_path, axes, line, words):
    from lightsim.study.spec import load_study

    path = _camerino_study(tmp_path, axes)
    with pytest.raises(SceneError) as caught:
        load_study(path)
    assert f"{path}:{line}" in str(caught.value) and words in str(caught.value), caught.value


def test_a_baseline_outside_the_axes_is_refused(tmp_path):
    from lightsim.study.spec import load_study

    path = _camerino_study(tmp_path, "  lighting: [night_candles]\n",
                           "baseline: {lighting: day}\n" + RENDER)
    with pytest.raises(SceneError, match=r"study.yaml:4.*not a value of the axis"):
        load_study(path)


def test_axes_that_change_nothing_are_dropped_and_overrides_compose(tmp_path):
    """An hour under candlelight has no sun to move: night is rendered once, day once an
    hour; the job's layer puts the hour on the sky prim over the scene's variant."""
    from pxr import Usd

    from lightsim.study.jobs import write_job_layer
    from lightsim.usd.stage import open_stage
    from lightsim.study.spec import load_study

    study = load_study(_camerino_study(
        tmp_path, "  lighting: [night_candles, day]\n  hour: [\"09:00\", \"12:00\"]\n"
                  "  source:\n    - {}\n    - {candle/beeswax: candle/tallow}\n"))
    ids = [job.id for job in study.jobs]
    assert ids == ["lighting-night_candles__source-as-built",
                   "lighting-night_candles__source-candle-tallow",
                   "lighting-day__hour-0900__source-as-built",
                   "lighting-day__hour-1200__source-as-built"], ids
    day = study.jobs[3]
    layer = write_job_layer(day, study.scene, tmp_path / "job")
    stage = open_stage(layer, day.variants).stage
    assert stage.GetPrimAtPath("/Camerino/Lights/Sky").GetAttribute("abacus:time").Get() == \
        "12:00"
    tallow = study.jobs[1]
    layer = write_job_layer(tallow, study.scene, tmp_path / "tallow")
    stage = open_stage(layer, tallow.variants).stage
    flames = [p for p in stage.Traverse() if p.GetAttribute("abacus:source")
              and p.GetAttribute("abacus:source").Get().startswith("candle/")]
    assert flames and all(p.GetAttribute("abacus:source").Get() == "candle/tallow"
                          for p in flames)
    assert Usd.Stage.Open(str(CAMERINO)).GetRootLayer().dirty is False  # scene untouched


def test_a_study_swaps_the_walls_a_hypothetical_element(tmp_path):
    """The walls' variant set lives on their material, not the root: a study axis reaches it
    all the same, and each job's stage binds the walls it names (the corami's layered metal,
    or bare plaster)."""
    from lightsim.mitsuba.variant import mitsuba
    from lightsim.study.jobs import write_job_layer
    from lightsim.study.spec import load_study
    from lightsim.usd.layered import layered_bsdf
    from lightsim.usd.stage import open_stage

    study = load_study(_camerino_study(
        tmp_path, "  lighting: [night_candles]\n  walls: [corami, plaster]\n"))
    assert [job.id for job in study.jobs] == ["lighting-night_candles__walls-corami",
                                              "lighting-night_candles__walls-plaster"]
    mi = mitsuba()[0]
    kinds = []
    for job in study.jobs:
        stage = open_stage(write_job_layer(job, study.scene, tmp_path / job.id),
                           job.variants).stage
        kinds.append(layered_bsdf(mi, stage.GetPrimAtPath("/Camerino/Looks/Walls")))
    assert kinds[0]["type"] == "lightsim_coated_conductor" and kinds[1] is None


def _run(args, **kwargs):
    return subprocess.run([sys.executable, "-m", "lightsim.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=900, **kwargs)


def _rows(out: Path) -> list[dict]:
    with open(out / "table.csv") as handle:
        return list(csv.DictReader(handle))


def test_a_study_runs_on_two_workers_resumes_and_measures_the_swap(tmp_path):
    """Three jobs on a LocalCluster of two worker processes: table (CSV = Parquet), page,
    sheets; a rerun renders nothing; the beeswax-to-tallow swap scales the painting's lux by
    the abacus's intensity ratio; a changed setting renders again."""
    import pyarrow.parquet as pq

    import abacus

    study = _camerino_study(
        tmp_path, "  lighting: [night_candles, night_torches]\n"
                  "  source:\n    - {}\n    - {candle/beeswax: candle/tallow}\n",
        "baseline: {lighting: night_candles}\n"
        "render: {resolution: 48x32, spp: 32, pass_spp: 8}\n")
    out = tmp_path / "out"
    first = _run(["study", study, "--out", out, "--workers", "2"])
    assert first.returncode == 0, first.stderr
    assert "dashboard: http://" in first.stderr
    summary = json.loads((out / "study.json").read_text())
    assert summary["ran"] == 3 and summary["skipped"] == 0 and not summary["failed"]
    workers = {r["worker"] for r in summary["records"].values()}
    assert len(workers) == 2, workers          # both worker processes rendered
    rows = _rows(out)
    table = pq.read_table(out / "table.parquet").to_pylist()
    assert len(table) == len(rows) and [r["job"] for r in table] == [r["job"] for r in rows]
    assert {r["job"] for r in rows} == set(summary["records"])
    assert all(r["baseline"] for r in rows if r["lighting"] == "night_torches")
    assert all(r["vision"] == "mesopic" and 0 < float(r["mesopic_m"]) < 1 for r in rows)
    torch_de = [float(r["de2000_mean"]) for r in rows if r["lighting"] == "night_torches"]
    assert min(torch_de) > 1.0, torch_de      # torches are visibly not candles
    on_alfonso = {r["job"]: float(r["illuminance_mean_lx"]) for r in rows
                  if r["painting"].startswith("Titian")}
    ratio = (on_alfonso["lighting-night_candles__source-candle-tallow"]
             / on_alfonso["lighting-night_candles__source-as-built"])
    expected = (abacus.get("candle/tallow").luminous_intensity_cd
                / abacus.get("candle/beeswax").luminous_intensity_cd)
    assert ratio == pytest.approx(expected, rel=0.05), (ratio, expected)
    assert (out / "sheets" / "default-camera" / "sheet.png").is_file()
    _pick_two_in_a_browser(out, tmp_path)

    again = _run(["study", study, "--out", out, "--workers", "2"])
    assert again.returncode == 0, again.stderr
    summary = json.loads((out / "study.json").read_text())
    assert summary["ran"] == 0 and summary["skipped"] == 3

    victim = out / "jobs" / "lighting-night_torches__source-as-built"
    next(victim.glob("*.exr")).unlink()                  # one job's output lost
    third = _run(["study", study, "--out", out, "--workers", "2"])
    summary = json.loads((out / "study.json").read_text())
    assert third.returncode == 0 and summary["ran"] == 1 and summary["skipped"] == 2

    # inputs changed: every job is planned again (its digest no longer matches its job.json)
    from lightsim.study.run import plan_jobs
    from lightsim.study.spec import load_study

    tasks, records = plan_jobs(load_study(study), out)
    assert not tasks and len(records) == 3
    study.write_text(study.read_text().replace("spp: 32", "spp: 16"))
    tasks, records = plan_jobs(load_study(study), out)
    assert len(tasks) == 3 and not records


def _pick_two_in_a_browser(out: Path, tmp_path: Path) -> None:
    """Headless Chromium: the page shows A and B at their native size; choosing the torches
    as B shows the CIEDE2000 map against its baseline (A, the candles) and both jobs' rows."""
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import Select

    from tests.browser import headless_chromium

    browser = headless_chromium(tmp_path / "profile", "1000,900")
    try:
        browser.get((out / "index.html").as_uri())
        Select(browser.find_element(By.ID, "a")).select_by_visible_text(
            "lighting-night_candles__source-as-built")
        Select(browser.find_element(By.ID, "b")).select_by_visible_text(
            "lighting-night_torches__source-as-built")
        time.sleep(0.5)
        (tmp_path / "study_page.png").write_bytes(browser.get_screenshot_as_png())
        for name in ("img-a", "img-b", "img-de"):
            image = browser.find_element(By.ID, name)
            natural = browser.execute_script(
                "return [arguments[0].naturalWidth, arguments[0].clientWidth]", image)
            assert natural[0] == 48 and natural[1] == 48, (name, natural)
        assert browser.find_element(By.ID, "de-figure").is_displayed()
        table = browser.find_element(By.ID, "rows").text
        assert "lighting-night_torches__source-as-built" in table and "Titian" in table
        assert "mean CIEDE2000 against the baseline" in table
        Select(browser.find_element(By.ID, "b")).select_by_visible_text(
            "lighting-night_candles__source-candle-tallow")
        assert not browser.find_element(By.ID, "de-figure").is_displayed()  # no baseline pair
    finally:
        browser.quit()


def _bad_variant_scene(path: Path) -> Path:
    """A lit plane with a variant set ``lighting``: ``good`` (a beeswax candle) and ``bad``
    (a light naming an abacus entry that does not exist)."""
    from pxr import Sdf, UsdLux

    from tests.usd_builders import camera, new_stage, plane, preview_material

    stage = new_stage(path)
    material, _ = preview_material(stage, "/World/Looks/Matte")
    plane(stage, "/World/Floor", 1.0, material=material)
    camera(stage, "/World/Camera", (0.0, 1.5, 0.0), (-90.0, 0.0, 0.0))
    lighting = stage.GetPrimAtPath("/World").GetVariantSets().AddVariantSet("lighting")
    for name, source in (("good", "candle/beeswax"), ("bad", "candle/unobtainium")):
        lighting.AddVariant(name)
        lighting.SetVariantSelection(name)
        with lighting.GetVariantEditContext():
            light = UsdLux.SphereLight.Define(stage, "/World/Flame")
            UsdLux.SphereLight(light).CreateRadiusAttr(0.01)
            light.GetPrim().CreateAttribute("abacus:source", Sdf.ValueTypeNames.String).Set(
                source)
            light.AddTranslateOp().Set((0.0, 0.5, 0.0))
    lighting.SetVariantSelection("good")
    stage.Save()
    return path


def test_a_job_with_bad_input_is_reported_while_the_others_finish(tmp_path):
    scene = _bad_variant_scene(tmp_path / "plane.usda")
    study = _write(tmp_path, f"scene: {scene}\naxes:\n  lighting: [bad, good]\n" + RENDER)
    out = tmp_path / "out"
    result = _run(["study", study, "--out", out, "--workers", "2"])
    assert result.returncode == 2, result.stderr
    assert "lighting-bad" in result.stderr and "candle/unobtainium" in result.stderr
    summary = json.loads((out / "study.json").read_text())
    assert summary["failed"] == ["lighting-bad"]
    assert summary["records"]["lighting-good"]["status"] == "ok"
    assert [r["job"] for r in _rows(out)] == ["lighting-good"]
    assert "candle/unobtainium" in (out / "index.html").read_text()


def test_an_unreachable_scheduler_is_a_clear_error(tmp_path):
    study = _camerino_study(tmp_path, "  lighting: [night_candles]\n")
    t0 = time.monotonic()
    result = _run(["study", study, "--out", tmp_path / "out", "--scheduler",
                   "tcp://127.0.0.1:9"])
    assert result.returncode == 2, result.stderr
    assert "--scheduler tcp://127.0.0.1:9" in result.stderr
    assert "cannot reach the Dask scheduler" in result.stderr
    assert time.monotonic() - t0 < 60


def _start(study, out):
    return subprocess.Popen([sys.executable, "-m", "lightsim.cli", "study", str(study),
                             "--out", str(out), "--workers", "2"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for(condition, timeout=300):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if condition():
            return True
        time.sleep(0.2)
    return False


def _four_job_study(tmp_path, spp=64):
    return _camerino_study(
        tmp_path, "  lighting: [night_candles, night_torches, night_oil_lamps, museum_led]\n",
        f"render: {{resolution: 48x32, spp: {spp}, pass_spp: 8}}\n")


def test_a_worker_killed_mid_study_loses_nothing_and_duplicates_nothing(tmp_path):
    import psutil

    study, out = _four_job_study(tmp_path), tmp_path / "out"
    process = _start(study, out)
    try:
        # both workers busy: two render checkpoints written (a pass done in each)
        assert _wait_for(lambda: len(list(out.glob("jobs/*/.*.checkpoint.npz"))) >= 2), \
            process.stderr.read() if process.poll() is not None else "no checkpoints"
        children = [c for c in psutil.Process(process.pid).children(recursive=True)
                    if "multiprocessing" in " ".join(c.cmdline())
                    and "resource_tracker" not in " ".join(c.cmdline())]
        assert len(children) >= 2, [c.cmdline() for c in children]
        children[0].kill()
        stdout, stderr = process.communicate(timeout=900)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 0, stderr
    summary = json.loads((out / "study.json").read_text())
    assert summary["ran"] == 4 and not summary["failed"], summary["failed"]
    for folder in (out / "jobs").iterdir():
        assert len(list(folder.glob("*.exr"))) == 1
        assert not list(folder.glob(".staging-*")) and not list(folder.glob(".*.checkpoint*"))
        assert json.loads((folder / "job.json").read_text())["status"] == "ok"
    assert len(_rows(out)) == sum(1 + len(json.loads(next(f.glob("job__*.json")).read_text())
                                             .get("paintings", []))
                                  for f in (out / "jobs").iterdir())


def test_an_interrupted_study_resumes_from_its_finished_jobs(tmp_path):
    study, out = _four_job_study(tmp_path, spp=16), tmp_path / "out"
    process = _start(study, out)
    try:
        assert _wait_for(lambda: len(list(out.glob("jobs/*/job.json"))) >= 1), \
            process.stderr.read() if process.poll() is not None else "no job finished"
        process.send_signal(signal.SIGINT)
        process.communicate(timeout=120)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 130
    finished = {f.parent.name for f in out.glob("jobs/*/job.json")}
    assert 1 <= len(finished) <= 4
    assert not (out / "study.json").exists()       # the study's own products: not yet
    result = _run(["study", study, "--out", out, "--workers", "2"])
    assert result.returncode == 0, result.stderr
    summary = json.loads((out / "study.json").read_text())
    assert summary["skipped"] >= len(finished) and summary["ran"] + summary["skipped"] == 4
    assert set(summary["records"]) == {f.name for f in (out / "jobs").iterdir()}
    assert np.all([r["status"] == "ok" for r in summary["records"].values()])
    assert os.path.isfile(out / "table.parquet")


def test_a_time_axis_adds_the_flicker_frames_to_the_jobs_with_flames(tmp_path):
    """``time: {duration, fps}``: the candlelit job gets its animation and the lux range over
    the frames in the table; the museum LEDs (no flames) are rendered once, without frames."""
    study = _camerino_study(
        tmp_path, "  lighting: [night_candles, museum_led]\n"
                  "  time: {duration: 0.5s, fps: 4}\n",
        "render: {resolution: 48x32, spp: 4, pass_spp: 4, noise: 1%}\n")
    out = tmp_path / "out"
    result = _run(["study", study, "--out", out, "--workers", "2"])
    assert result.returncode == 0, result.stderr
    summary = json.loads((out / "study.json").read_text())
    candles = summary["records"]["lighting-night_candles"]
    # a render's warnings go to its job's record, not to the study's terminal
    assert any("noise target" in w for w in candles["warnings"])
    assert "noise target" not in result.stderr and "warning(s) in its job.json" in result.stderr
    assert candles["flicker"]["frames"] == 2 and candles["flicker"]["renders"] == 6
    assert (out / "jobs" / "lighting-night_candles" / candles["outputs"]["animation"]).is_file()
    assert "flicker" not in summary["records"]["lighting-museum_led"]
    rows = {(r["job"], r["painting"]): r for r in _rows(out)}
    alfonso = next(r for (job, painting), r in rows.items()
                   if job == "lighting-night_candles" and painting.startswith("Titian"))
    low, high = float(alfonso["flicker_lux_min"]), float(alfonso["flicker_lux_max"])
    assert 0 < low <= high and high / low < 1.2      # candles in still air: a few per cent
    assert not rows[("lighting-museum_led", "(view)")]["flicker_lux_min"]
    bad = _camerino_study(tmp_path, "  lighting: [night_candles]\n  time: {duration: 1s, "
                                    "fps: 0.5}\n")
    from lightsim.study.spec import load_study

    with pytest.raises(SceneError, match=r"study.yaml:4.*at least two frames"):
        load_study(bad)


def test_a_measured_luminaire_is_swapped_in_for_an_abacus_entry(tmp_path):
    """``{led/museum-spot-3000k: spot.ies}``: the museum's spots become the file's
    goniometric points (the LED entry's spectrum kept); a file that does not read is refused
    with its line."""
    from lightsim.study.jobs import write_job_layer
    from lightsim.study.spec import load_study
    from lightsim.usd.stage import open_stage
    from lightsim.usd.translate import translate_stage
    from tests.test_luminaires import SYMMETRIC, write_ies

    write_ies(tmp_path / "spot.ies", *SYMMETRIC["axis"])
    study = load_study(_camerino_study(
        tmp_path, "  lighting: [museum_led]\n  source:\n    - {}\n"
                  "    - {led/museum-spot-3000k: spot.ies}\n"))
    assert [job.id for job in study.jobs] == ["lighting-museum_led__source-as-built",
                                              "lighting-museum_led__source-spot"]
    swapped = study.jobs[1]
    layer = write_job_layer(swapped, study.scene, tmp_path / "job")
    lights = translate_stage(open_stage(layer, swapped.variants)).lights
    spots = [light for light in lights if "Spot" in light["prim"]]
    assert len(spots) == 2 and all(light["mitsuba"] == "goniometric" for light in spots)
    assert all(light["abacus_source"] == "led/museum-spot-3000k" for light in spots)
    write_ies(tmp_path / "typeb.ies", *SYMMETRIC["axis"], kind=2)
    with pytest.raises(SceneError, match=r"study.yaml:6.*photometric type 2"):
        load_study(_camerino_study(
            tmp_path, "  lighting: [museum_led]\n  source:\n    - {}\n"
                      "    - {led/museum-spot-3000k: typeb.ies}\n"))


def test_a_study_runs_on_a_running_scheduler_and_its_worker(tmp_path):
    """``dask scheduler`` and ``dask worker`` started as a cluster's nodes would start them;
    the study submits to the scheduler and the worker process (not the study's) renders."""
    import socket

    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    dask = Path(sys.executable).parent / "dask"
    scheduler = subprocess.Popen([str(dask), "scheduler", "--host", "127.0.0.1", "--port",
                                  str(port), "--dashboard-address", ":0"],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    worker = subprocess.Popen([str(dask), "worker", address, "--nworkers", "1", "--nthreads",
                               "1", "--no-dashboard"], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)
    try:
        study = _camerino_study(tmp_path, "  lighting: [night_candles, museum_led]\n")
        result = _run(["study", study, "--out", tmp_path / "out", "--scheduler", address])
        assert result.returncode == 0, result.stderr
        summary = json.loads((tmp_path / "out" / "study.json").read_text())
        assert summary["ran"] == 2 and not summary["failed"]
        pids = {int(r["worker"].rsplit(":", 1)[1]) for r in summary["records"].values()}
        import psutil

        assert pids <= {p.pid for p in psutil.Process(worker.pid).children(recursive=True)} | \
            {worker.pid}, pids
    finally:
        for process in (worker, scheduler):
            process.terminate()
        for process in (worker, scheduler):
            try:
                process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                process.kill()


@pytest.mark.parametrize("name, jobs", [("camerino_night.yaml", 8), ("camerino_day.yaml", 8)])
def test_the_bundled_study_files_check_and_expand(name, jobs):
    """The examples in ``studies/`` stay true to the scene: night, 3 lightings x 2 cameras and
    the tallow swap where there are beeswax candles; day, 2 skies x 4 hours."""
    from lightsim.study.spec import load_study

    study = load_study(ROOT / "studies" / name)
    assert len(study.jobs) == jobs
