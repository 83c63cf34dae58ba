"""A study file: the scene, the axes of its hypotheses, the baseline and the render settings,
checked against the scene and expanded into jobs.

A study is every combination of its axes' values::

    scene: ../scenes/camerino.usda        # relative to the study file
    axes:
      lighting: [night_candles, night_torches, night_oil_lamps]   # a variant set of the scene
      camera: [/Camerino/Cameras/Room]    # camera prims
      date: [1572-06-15]                  # for the lights of sun, sky and Moon
      hour: ["09:00", "12:00"]            # local time, or Italian hours ("13 hore")
      source:                             # abacus entries swapped in, one mapping a value
        - {}
        - {candle/beeswax: candle/tallow}
        - {led/museum-spot-3000k: spots/erco.ies}   # a measured luminaire (.ies, .ldt)
      time: {duration: 4s, fps: 12}       # each job with flames: its flicker as frames too
    baseline: {lighting: night_candles}   # CIEDE2000 of every job against its baseline's
    render: {resolution: 160x107, spp: 64, noise: 5%, time_budget: 30s, seed: 0}

Every value is checked before any job starts (an unknown variant, camera, abacus entry, date or
hour is a :class:`~lightsim.errors.SceneError` naming the study file's line). An axis that does
not change a job's scene (an hour under a candlelit variant, which has no sun) is dropped from
that job, so the same scene is never rendered twice.
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass, field
from pathlib import Path

from lightsim.errors import SceneError

__all__ = ["Job", "Study", "load_study", "RESERVED_AXES"]

RESERVED_AXES = ("camera", "date", "hour", "source", "time")
"""Axes that are not variant sets: camera prim, the sky's date and hour, abacus swaps, and the
frames of the flames' flicker (``time``: not more jobs, but frames within each job that has
flames, :mod:`lightsim.flicker`)."""

RENDER_KEYS = {"resolution", "spp", "noise", "time_budget", "seed", "pass_spp", "max_depth",
               "rr_threshold", "quality"}


@dataclass
class Job:
    """One render of a study.

    Attributes
    ----------
    values : dict
        ``{axis: value}`` of the axes that change this job's scene (labels: a variant name, a
        camera prim path, a date, an hour, a swap such as ``candle/tallow``).
    variants : dict
        Variant selections ``{set: name}``.
    camera : str or None
        Camera prim path.
    overrides : dict
        ``{prim path: {attribute: value}}`` authored in the job's layer.
    """

    values: dict
    variants: dict
    camera: str | None
    overrides: dict = field(default_factory=dict)

    @property
    def id(self) -> str:
        """A folder name made of the axes' values, e.g. ``lighting-night_candles__hour-0900``."""
        parts = []
        for axis, value in self.values.items():
            text = value.rsplit("/", 1)[-1] if axis == "camera" else str(value)
            parts.append(f"{axis}-{re.sub(r'[^A-Za-z0-9_.-]+', '', text.replace('/', '-'))}")
        return "__".join(parts) or "scene"


@dataclass
class Study:
    """A parsed, checked study: ``jobs`` in the order of the axes' combinations."""

    path: Path
    scene: Path
    axes: dict
    baseline: dict
    render: dict
    jobs: list
    lines: dict
    time: dict | None = None

    def baseline_of(self, job: Job) -> Job | None:
        """The job with the baseline's values and ``job``'s other values (None without a
        baseline, or for a baseline job itself)."""
        if not self.baseline:
            return None
        wanted = {**job.values, **{k: v for k, v in self.baseline.items() if k in job.values}}
        if wanted == job.values:
            return None
        for other in self.jobs:
            if other.values == wanted:
                return other
        return None


def _nodes_with_lines(node, path=(), lines=None):
    """A composed YAML node as Python values, and ``{key path: 1-based line}``."""
    import yaml

    lines = {} if lines is None else lines
    lines[path] = node.start_mark.line + 1
    if isinstance(node, yaml.MappingNode):
        result = {}
        for key, value in node.value:
            name = str(key.value)
            result[name] = _nodes_with_lines(value, path + (name,), lines)[0]
        return result, lines
    if isinstance(node, yaml.SequenceNode):
        return [_nodes_with_lines(v, path + (i,), lines)[0]
                for i, v in enumerate(node.value)], lines
    if path[:2] in (("axes", "date"), ("axes", "hour")):
        return node.value, lines        # as written: YAML 1.1 reads 09:00 as 540
    return yaml.safe_load(yaml.serialize(node)), lines


class _Checker:
    def __init__(self, path: Path, lines: dict):
        self.path, self.lines = path, lines

    def fail(self, key_path, message: str):
        line = self.lines.get(tuple(key_path))
        where = f"{self.path}:{line}" if line else str(self.path)
        raise SceneError(f"{'.'.join(str(k) for k in key_path) or 'study'}: {message}",
                         file=where)


LUMINAIRE_SUFFIXES = (".ies", ".ldt")


def _luminaire_file(path: Path, where, check: _Checker) -> Path:
    """A luminaire file swapped in for an abacus entry, read once to check it."""
    from abacus.luminaires import read_luminaire

    try:
        read_luminaire(path)
    except ValueError as error:
        check.fail(where, str(error))
    return path.resolve()


def _render_settings(raw: dict, check: _Checker) -> dict:
    from lightsim.ranges import fraction, resolution, seconds

    parsers = {"resolution": resolution, "noise": fraction, "time_budget": seconds}
    from lightsim.render import QUALITY_PRESETS

    settings = {}
    if "quality" in raw:
        if raw["quality"] not in QUALITY_PRESETS:
            check.fail(("render", "quality"), f"{raw['quality']!r}: use one of "
                       f"{', '.join(QUALITY_PRESETS)}")
        settings.update(QUALITY_PRESETS[raw["quality"]])
    for key, value in raw.items():
        if key == "quality":
            continue
        if key not in RENDER_KEYS:
            check.fail(("render", key), f"unknown render setting; use {', '.join(sorted(RENDER_KEYS))}")
        try:
            if key in parsers:
                settings[key] = parsers[key](str(value))
            elif key == "rr_threshold":
                settings[key] = float(value)
            else:
                settings[key] = int(value)
        except (TypeError, ValueError) as error:
            check.fail(("render", key), str(error))
    for key in ("spp", "pass_spp"):
        if key in settings and settings[key] < 1:
            check.fail(("render", key), f"{settings[key]} must be at least 1")
    return settings


def _sky_prims(stage) -> list:
    """Light prims whose abacus entry is computed from a date and hour (sun, sky, Moon)."""
    import abacus

    found = []
    for prim in stage.Traverse():
        attr = prim.GetAttribute("abacus:source")
        name = attr.Get() if attr and attr.HasAuthoredValue() else None
        if name and name in abacus.names() and abacus.get(name).sky_model is not None:
            found.append(prim)
    return found


def _source_prims(stage) -> dict:
    """``{abacus entry: [prim paths]}`` of the stage's light prims."""
    found: dict = {}
    for prim in stage.Traverse():
        attr = prim.GetAttribute("abacus:source")
        if attr and attr.HasAuthoredValue():
            found.setdefault(attr.Get(), []).append(str(prim.GetPath()))
    return found


def load_study(path) -> Study:
    """Read, check and expand a study file (see the module's docstring).

    Raises
    ------
    SceneError
        A missing or unreadable file, an unknown key, variant set, variant, camera, abacus
        entry, date or hour, naming the study file's line.
    """
    import yaml

    import abacus
    from abacus.daylight import SKY_DEFAULTS, instant_for
    from lightsim.usd.stage import open_stage

    path = Path(path)
    try:
        text = path.read_text()
    except OSError as error:
        raise SceneError(f"cannot read the study file ({error.strerror})", file=str(path))
    try:
        node = yaml.compose(text)
    except yaml.YAMLError as error:
        raise SceneError(f"not valid YAML: {error}", file=str(path)) from None
    if node is None or not isinstance(node, yaml.MappingNode):
        raise SceneError("a study file is a mapping with scene, axes, baseline and render",
                         file=str(path))
    raw, lines = _nodes_with_lines(node)
    check = _Checker(path, lines)
    for key in raw:
        if key not in ("scene", "axes", "baseline", "render"):
            check.fail((key,), "unknown key; a study has scene, axes, baseline and render")
    if "scene" not in raw:
        check.fail((), "no scene: name the USD stage the study renders")
    scene = (path.parent / str(raw["scene"])).resolve()
    try:
        info = open_stage(scene)
    except SceneError as error:
        check.fail(("scene",), str(error))
    axes = raw.get("axes") or {}
    if not isinstance(axes, dict):
        check.fail(("axes",), "axes is a mapping of axis: [values]")
    axes = dict(axes)
    time = _time_axis(axes.pop("time"), check) if "time" in axes else None
    # Any prim's variant sets (the walls' on their material, the lighting on the root), as
    # open_stage selects them wherever they are.
    variant_sets: dict[str, list] = {}
    for prim in info.stage.Traverse():
        for name in prim.GetVariantSets().GetNames():
            names = prim.GetVariantSets().GetVariantSet(name).GetVariantNames()
            variant_sets.setdefault(name, [])
            variant_sets[name] += [n for n in names if n not in variant_sets[name]]
    cameras = [str(p.GetPath()) for p in info.stage.Traverse() if p.GetTypeName() == "Camera"]
    for axis, values in axes.items():
        if not isinstance(values, list) or not values:
            check.fail(("axes", axis), "give a list of at least one value")
        if len(set(map(repr, values))) != len(values):
            check.fail(("axes", axis), "a value is listed twice")
        for i, value in enumerate(values):
            where = ("axes", axis, i)
            if axis == "camera":
                if value not in cameras:
                    check.fail(where, f"no camera {value!r}; the scene has {', '.join(cameras)}")
            elif axis == "source":
                if not isinstance(value, dict):
                    check.fail(where, "a source value maps abacus entries: {from: to}")
                for old, new in list(value.items()):
                    if str(new).lower().endswith(LUMINAIRE_SUFFIXES):
                        value[old] = _luminaire_file(path.parent / str(new), where, check)
                    for name in (old,) if isinstance(value[old], Path) else (old, new):
                        if name not in abacus.names():
                            check.fail(where, f"no abacus entry {name!r}; `lightsim abacus "
                                              "list` shows them")
            elif axis in ("date", "hour"):
                params = dict(SKY_DEFAULTS, **{"date" if axis == "date" else "time": str(value)})
                try:
                    instant_for(params)
                except ValueError as error:
                    check.fail(where, f"{value!r} is not a {axis} the abacus reads ({error})")
            elif axis in variant_sets:
                if value not in variant_sets[axis]:
                    check.fail(where, f"no variant {value!r} in the set {axis!r}; it has "
                                      f"{', '.join(variant_sets[axis])}")
            else:
                check.fail(("axes", axis), f"not a variant set of {scene.name} "
                           f"({', '.join(variant_sets) or 'it has none'}) nor one of "
                           f"{', '.join(RESERVED_AXES)}")
    baseline = raw.get("baseline") or {}
    if not isinstance(baseline, dict):
        check.fail(("baseline",), "baseline maps axes to values, e.g. {lighting: night_candles}")
    for axis, value in baseline.items():
        if axis not in axes or value not in axes[axis]:
            check.fail(("baseline", axis), f"{value!r} is not a value of the axis {axis!r}")
    render = _render_settings(raw.get("render") or {}, check)
    jobs = _expand(axes, scene, check)
    return Study(path, scene, axes, baseline, render, jobs, lines, time)


def _time_axis(value, check: _Checker) -> dict:
    """``{duration: 4s, fps: 12, seed: 0}`` -> ``{"duration_s", "fps", "seed"}``."""
    from lightsim.ranges import seconds

    if not isinstance(value, dict) or "duration" not in value:
        check.fail(("axes", "time"), "time is a mapping such as {duration: 4s, fps: 12}")
    for key in value:
        if key not in ("duration", "fps", "seed"):
            check.fail(("axes", "time", key), "unknown; time has duration, fps and seed")
    try:
        duration = seconds(str(value["duration"]))
        fps = float(value.get("fps", 12))
        seed = int(value.get("seed", 0))
    except (TypeError, ValueError) as error:
        check.fail(("axes", "time"), str(error))
    if not 0 < fps <= 240 or duration * fps < 2:
        check.fail(("axes", "time"), f"{fps:g} frames a second for {duration:g} s: give 0 < "
                                     "fps <= 240 and at least two frames")
    return {"duration_s": duration, "fps": fps, "seed": seed}


def _label(axis: str, value) -> str:
    if axis == "source":
        return "+".join(v.stem if isinstance(v, Path) else v for v in value.values()) \
            if value else "as-built"
    return str(value)


def _expand(axes: dict, scene: Path, check: _Checker) -> list:
    """Every combination of the axes, with the axes that change nothing for it dropped and
    combinations that render the same scene as an earlier one left out."""
    from lightsim.usd.stage import open_stage

    names = list(axes)
    variant_axes = [a for a in names if a not in RESERVED_AXES]
    composed: dict = {}
    jobs, seen = [], set()
    used_swaps: set = set()
    for combination in itertools.product(*(axes[a] for a in names)):
        chosen = dict(zip(names, combination))
        variants = {a: chosen[a] for a in variant_axes}
        key = tuple(sorted(variants.items()))
        if key not in composed:
            stage = open_stage(scene, variants).stage
            composed[key] = ([str(p.GetPath()) for p in _sky_prims(stage)],
                             _source_prims(stage))
        skies, sources = composed[key]
        overrides: dict = {}
        values = {a: chosen[a] for a in variant_axes}
        if "camera" in chosen:
            values["camera"] = chosen["camera"]
        for axis, attribute in (("date", "abacus:date"), ("hour", "abacus:time")):
            if axis in chosen and skies:
                values[axis] = str(chosen[axis])
                for prim in skies:
                    overrides.setdefault(prim, {})[attribute] = str(chosen[axis])
        if "source" in chosen:
            swap = {old: new for old, new in chosen["source"].items() if old in sources}
            used_swaps.update(swap)
            for old, new in swap.items():
                for prim in sources[old]:       # a luminaire keeps the entry's spectrum
                    attribute = ("inputs:shaping:ies:file" if isinstance(new, Path)
                                 else "abacus:source")
                    overrides.setdefault(prim, {})[attribute] = str(new)
            values["source"] = _label("source", swap)
        signature = (tuple(sorted(variants.items())), chosen.get("camera"),
                     tuple(sorted((p, tuple(sorted(a.items()))) for p, a in overrides.items())))
        if signature in seen:
            continue
        seen.add(signature)
        jobs.append(Job(values, variants, chosen.get("camera"), overrides))
    for i, value in enumerate(axes.get("source", [])):
        for old in value:
            if old not in used_swaps:
                check.fail(("axes", "source", i), f"no light of the scene is {old!r} under any "
                           "of the study's variants; nothing would be swapped")
    return jobs
