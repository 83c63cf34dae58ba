"""``lightsim compare``: sheet, CIEDE2000 maps, summaries, and the HTML page in a real browser."""

import csv
import json

import pytest

from lightsim.cli import main
from lightsim.render import RenderSettings, render_scene
from scenes.camerino import DEFAULT_SCENE


@pytest.fixture(scope="module")
def camerino_renders(tmp_path_factory):
    out = tmp_path_factory.mktemp("renders")
    settings = RenderSettings(spp=8, resolution=(96, 64))
    return [render_scene(DEFAULT_SCENE, out, {"lighting": v}, settings=settings).exr
            for v in ("day", "night_candles", "night_torches")]


def test_compare_writes_sheet_maps_and_summaries(camerino_renders, tmp_path):
    """Colour differences only under the same kind of light: torches against candles, not day
    against night."""
    out = tmp_path / "cmp"
    assert main(["compare", *map(str, camerino_renders), "--labels", "day", "candles",
                 "torches", "--out", str(out)]) == 0
    for name in ("sheet.png", "index.html", "summary.json", "summary.csv", "visitor_0.png"):
        assert (out / name).is_file()
    summary = json.loads((out / "summary.json").read_text())
    day, night, torches = summary["hypotheses"]
    assert (day["group"], night["group"], torches["group"]) == (
        "daylight", "artificial light", "artificial light")
    assert summary["references"] == {"daylight": "day", "artificial light": "candles"}
    assert day["de2000_mean"] is None and night["de2000_mean"] is None
    assert torches["compared_with"] == "candles" and 0.5 < torches["de2000_mean"] < 60.0
    assert night["model"] == "mesopic" and day["model"] == "photopic"
    assert all(row["denoised"] for row in summary["hypotheses"])
    assert night["luminance_mean_cd_m2"] < day["luminance_mean_cd_m2"]
    alfonso = [p for p in summary["paintings"] if "Alfonso" in p["painting"]]
    assert len(alfonso) == 3  # the portrait, in every hypothesis
    lux = {p["hypothesis"]: p["illuminance_mean_lx"] for p in alfonso}
    assert lux["candles"] < lux["day"]
    with open(out / "summary.csv") as handle:
        assert [row["hypothesis"] for row in csv.DictReader(handle)] == ["day", "candles",
                                                                         "torches"]
    assert main(["compare", *map(str, camerino_renders), "--out", str(out)]) == 2  # exists


def test_compare_refuses_bad_inputs(camerino_renders, tmp_path, capsys):
    assert main(["compare", str(camerino_renders[0]), "--out", str(tmp_path / "a")]) == 2
    assert main(["compare", *map(str, camerino_renders[:2]), "--labels", "one",
                 "--out", str(tmp_path / "b")]) == 2
    assert main(["compare", str(camerino_renders[0]), str(tmp_path / "missing.exr"),
                 "--out", str(tmp_path / "c")]) == 2


def test_index_html_slider_moves_in_a_real_browser(camerino_renders, tmp_path):
    """Headless Chromium (Debian's, through its chromedriver): the page loads, every visitor
    image is shown at its native size, the headings are plain words, and the A/B slider is
    dragged by a simulated user: the top image's clip and the rendered pixels change."""
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    from tests.browser import headless_chromium

    out = tmp_path / "page"
    assert main(["compare", *map(str, camerino_renders), "--labels", "day", "candles",
                 "torches", "--out", str(out)]) == 0
    browser = headless_chromium(tmp_path / "profile")
    try:
        browser.get((out / "index.html").as_uri())
        (tmp_path / "page.png").write_bytes(browser.get_screenshot_as_png())
        for image in browser.find_elements(By.TAG_NAME, "img"):
            natural = browser.execute_script(
                "return [arguments[0].naturalWidth, arguments[0].clientWidth]", image)
            assert natural[0] > 0 and natural[0] == natural[1], image.get_attribute("alt")
        headings = [th.text for th in browser.find_elements(By.TAG_NAME, "th")]
        assert "Mean colour difference (ΔE00)" in headings
        assert not [h for h in headings if "_" in h], headings
        top = browser.find_element(By.ID, "top")
        browser.execute_script("arguments[0].scrollIntoView()", browser.find_element(By.ID, "ab"))
        slider = browser.find_element(By.ID, "slider")
        before_clip = browser.execute_script("return getComputedStyle(arguments[0]).clipPath",
                                             top)
        before = browser.get_screenshot_as_png()
        ActionChains(browser).click_and_hold(slider).move_by_offset(
            -slider.size["width"] // 3, 0).release().perform()
        after_clip = browser.execute_script("return getComputedStyle(arguments[0]).clipPath",
                                            top)
        after = browser.get_screenshot_as_png()
        (tmp_path / "before.png").write_bytes(before)
        (tmp_path / "after.png").write_bytes(after)
        assert int(slider.get_attribute("value")) < 40
        assert before_clip != after_clip
        assert before != after
        assert "candles" in browser.find_element(By.TAG_NAME, "table").text
        assert "CIEDE2000" in browser.find_element(By.TAG_NAME, "body").text
    finally:
        browser.quit()
