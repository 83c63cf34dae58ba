"""Opening a USD stage for rendering: composition checks, variant selections, stage metrics."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lightsim.errors import SceneError

__all__ = [
    "SUPPORTED_SUFFIXES",
    "StageInfo",
    "parse_variant_selections",
    "STAGE_METADATA",
    "layer_over",
    "open_stage",
    "world_matrix",
]

SUPPORTED_SUFFIXES = (".usd", ".usda", ".usdc", ".usdz")
_DEFAULT_METERS_PER_UNIT = 0.01  # UsdGeom: an unauthored metersPerUnit means centimetres


@dataclass
class StageInfo:
    """A composed stage with the facts the translator needs.

    Attributes
    ----------
    stage : pxr.Usd.Stage
    path : pathlib.Path
        The root layer's file.
    meters_per_unit : float
        Metres per scene unit (0.01 when unauthored).
    up_axis : str
        ``"Y"`` or ``"Z"``.
    variants : dict
        Variant selections applied, ``{set name: variant name}``.
    """

    stage: object
    path: Path
    meters_per_unit: float
    up_axis: str
    variants: dict = field(default_factory=dict)

    def to_metres(self) -> np.ndarray:
        """(4, 4) row-vector matrix that converts scene units to metres."""
        return np.diag([self.meters_per_unit] * 3 + [1.0])


def parse_variant_selections(items) -> dict:
    """``["lighting=day", "shutters=open"]`` to ``{"lighting": "day", "shutters": "open"}``."""
    selections = {}
    for item in items or ():
        name, sep, value = item.partition("=")
        if not sep or not name.strip() or not value.strip():
            raise SceneError(f"--variant {item!r} must look like SET=NAME, e.g. lighting=day")
        selections[name.strip()] = value.strip()
    return selections


def _apply_variants(stage, selections: dict, path: Path) -> None:
    """Author the selections in the session layer on every prim that has the set."""
    from pxr import Usd

    if not selections:
        return
    holders = {name: [] for name in selections}
    available: dict[str, set] = {}
    with Usd.EditContext(stage, stage.GetSessionLayer()):
        # Selections can reveal nested variant sets, so look again after each pass.
        pending = dict(selections)
        for _ in range(8):
            progressed = False
            for prim in stage.Traverse(Usd.TraverseInstanceProxies()):
                sets = prim.GetVariantSets()
                for set_name in sets.GetNames():
                    vset = sets.GetVariantSet(set_name)
                    available.setdefault(set_name, set()).update(vset.GetVariantNames())
                    if set_name in pending and prim.GetPath() not in holders[set_name]:
                        wanted = pending[set_name]
                        if wanted not in vset.GetVariantNames():
                            raise SceneError(
                                f"variant set {set_name!r} has no variant {wanted!r}; choose one "
                                f"of {sorted(vset.GetVariantNames())}",
                                prim_path=str(prim.GetPath()), file=str(path),
                            )
                        vset.SetVariantSelection(wanted)
                        holders[set_name].append(prim.GetPath())
                        progressed = True
            if not progressed:
                break
    missing = [name for name, prims in holders.items() if not prims]
    if missing:
        known = ", ".join(f"{k} ({'|'.join(sorted(v))})" for k, v in sorted(available.items()))
        raise SceneError(
            f"no prim has the variant set(s) {missing}; the scene's variant sets are: "
            f"{known or 'none'}",
            file=str(path),
        )


STAGE_METADATA = ("metersPerUnit", "upAxis", "defaultPrim")
"""Stage metadata, read from the root layer only."""


def layer_over(scene: str | os.PathLike):
    """An anonymous ``Sdf.Layer`` that sublayers ``scene`` and carries its stage metadata:
    its ``over`` opinions then beat the scene's variants, and its stage is read in the scene's
    units (without ``metersPerUnit`` a layer over a scene in metres is read in centimetres, and
    its lights come out 10^4 too bright)."""
    from pxr import Sdf

    source = Sdf.Layer.FindOrOpen(str(scene))
    layer = Sdf.Layer.CreateAnonymous(".usda")
    layer.subLayerPaths.append(str(scene))
    for key in STAGE_METADATA:
        if source.pseudoRoot.HasInfo(key):
            layer.pseudoRoot.SetInfo(key, source.pseudoRoot.GetInfo(key))
    return layer


def open_stage(path: str | os.PathLike, variants: dict | None = None) -> StageInfo:
    """Open and compose a stage, apply variant selections, and check composition.

    Parameters
    ----------
    path : path-like
        ``.usd``, ``.usda``, ``.usdc`` or ``.usdz`` file. It is never modified: selections go
        to the session layer.
    variants : dict, optional
        ``{set name: variant name}`` applied to every prim that carries the set.

    Raises
    ------
    SceneError
        Missing or unreadable file, unknown variant, or a composition error (a broken reference
        or payload), naming the file and the prim.
    """
    from pxr import Tf, Usd, UsdGeom

    path = Path(path)
    if path.suffix.lower() not in SUPPORTED_SUFFIXES:
        raise SceneError(f"not a USD file; give a {', '.join(SUPPORTED_SUFFIXES)} file", file=str(path))
    if not path.is_file():
        raise SceneError("no such file", file=str(path))
    try:
        stage = Usd.Stage.Open(str(path), Usd.Stage.LoadAll)
    except Tf.ErrorException as error:
        raise SceneError(f"USD cannot open it: {error}", file=str(path)) from None
    if stage is None:
        raise SceneError("USD cannot open it", file=str(path))
    variants = dict(variants or {})
    _apply_variants(stage, variants, path)
    errors = stage.GetCompositionErrors()
    if errors:
        first = errors[0]
        site = str(first.rootSite.path) if hasattr(first, "rootSite") else None
        raise SceneError(
            f"composition failed ({len(errors)} error(s)): {first}; fix or remove the broken "
            "reference/payload",
            prim_path=site, file=str(path),
        )
    layer = stage.GetRootLayer()
    mpu = (
        float(UsdGeom.GetStageMetersPerUnit(stage))
        if UsdGeom.StageHasAuthoredMetersPerUnit(stage) else _DEFAULT_METERS_PER_UNIT
    )
    if not np.isfinite(mpu) or mpu <= 0:
        raise SceneError(f"metersPerUnit {mpu} must be positive", file=layer.realPath)
    up_axis = str(UsdGeom.GetStageUpAxis(stage))
    return StageInfo(stage=stage, path=path, meters_per_unit=mpu, up_axis=up_axis,
                     variants=variants)


def world_matrix(xform_cache, prim, info: StageInfo) -> np.ndarray:
    """(4, 4) row-vector local-to-world matrix of ``prim`` in metres (USD's convention).

    Points transform as ``p_world = [p, 1] @ M``. The unit conversion is folded in.
    """
    matrix = np.array(xform_cache.GetLocalToWorldTransform(prim), dtype=np.float64)
    if not np.all(np.isfinite(matrix)):
        raise SceneError("transform is not finite", prim_path=str(prim.GetPath()),
                         file=str(info.path))
    return matrix @ info.to_metres()
