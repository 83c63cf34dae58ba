"""The viewer's tone mapping: ``lightsim tonemap``'s visitor models as one linear map and the
display encoding, for a post-process pass in the browser.

For one adaptation state every model of :mod:`lightsim.perception.models` is linear in the
render's colour and in its scotopic luminance: the photopic model (CAT16 to the adapting white
with CIECAM16's degree of adaptation, then Ward's (1994) scale) is a 3 x 3 matrix on XYZ; the
mesopic model adds the rods' signal through the opponent pathways with the gains of the
adapting field (Kirk and O'Brien 2011, linear in rod excitation as Cao et al. 2008 measured)
and discounts it, which is a fourth column on the scotopic luminance; the scotopic model is
that column alone. So the display pass takes the viewer's float target (linear Rec.709
radiance in cd/m^2, scotopic luminance in alpha: :mod:`lightsim.view.scotopic`) through a 3 x 3
matrix and a column to display-relative Rec.709 (1 = the display's peak), then applies the same
highlight shoulder, hue-keeping peak scaling and sRGB encoding as
:func:`lightsim.perception.display.encode_display`. The adaptation, and with it the model
(``auto``: photopic from 5 cd/m^2, scotopic below 0.005), is measured as ``lightsim tonemap``
measures it, on a small path-traced render of the viewer's camera, the adapting white being
the colour of the light on the paintings it sees (the render's ``illuminant_xy``; the grey
world of the view where it sees none).
"""

from __future__ import annotations

import numpy as np

__all__ = ["ADAPTATION_RENDER", "display_map", "display_parameters"]

ADAPTATION_RENDER = {"width": 96, "spp": 16}
"""Size and samples of the render the adaptation is measured on."""


def display_map(adaptation, model: str) -> tuple[np.ndarray, np.ndarray, dict]:
    """((3, 3) matrix, (3,) rod column, the model's parameters): display-relative Rec.709 =
    matrix @ (linear Rec.709 cd/m^2) + column * (scotopic cd/m^2) under ``model`` for
    ``adaptation`` (:class:`lightsim.perception.models.Adaptation`)."""
    import colour

    from lightsim.exr import xyz_to_rec709
    from lightsim.perception.models import MODELS

    to_xyz = np.asarray(colour.RGB_COLOURSPACES["sRGB"].matrix_RGB_to_XYZ)
    # the four basis inputs: a unit of each primary without rods, then rods alone
    xyz = np.vstack([to_xyz.T, np.zeros(3)])[None]
    scotopic = np.array([[0.0, 0.0, 0.0, 1.0]])
    shown, parameters = MODELS[model](xyz, scotopic, adaptation)
    base, _ = MODELS[model](np.zeros((1, 1, 3)), np.zeros((1, 1)), adaptation)
    columns = xyz_to_rec709(shown - base)[0]           # (4, 3)
    return columns[:3].T, columns[3], parameters


def display_parameters(scene_path, variants, camera, model: str = "auto") -> dict:
    """``{"matrix": 3x3 row-major, "rods": (3,), "shoulder_white", "adaptation_cd_m2",
    "scotopic_adaptation_cd_m2", "model", ...}`` of the viewer's display pass for one lighting
    hypothesis (``model``: auto or one of ``lightsim tonemap``'s)."""
    from lightsim.paintings import painting_ids, painting_illuminance
    from lightsim.perception.display import SHOULDER_WHITE
    from lightsim.perception.models import choose_model, estimate_adaptation
    from lightsim.render import RenderSettings, render_channels
    from lightsim.usd.stage import open_stage
    from lightsim.usd.translate import translate_stage

    info = open_stage(scene_path, variants)
    translation = translate_stage(info, camera)
    width = ADAPTATION_RENDER["width"]
    height = max(1, int(round(width / translation.camera.aspect)))
    settings = RenderSettings(spp=ADAPTATION_RENDER["spp"], pass_spp=ADAPTATION_RENDER["spp"],
                              resolution=(width, height))
    channels, _ = render_channels(scene_path, variants, camera, settings, vision=True)
    # the adapting white of lightsim tonemap: the light on the paintings, where any are seen
    ids, listing = painting_ids(info, translation, width, height)
    white = painting_illuminance(scene_path, variants, camera, settings, ids,
                                 spp=ADAPTATION_RENDER["spp"])[1] if listing else None
    adaptation = estimate_adaptation(channels[..., :3].astype(np.float64),
                                     channels[..., 3].astype(np.float64), white_xy=white)
    name = choose_model(adaptation) if model == "auto" else model
    matrix, rods, parameters = display_map(adaptation, name)
    return {"matrix": [[float(v) for v in row] for row in matrix],
            "rods": [float(v) for v in rods], "shoulder_white": SHOULDER_WHITE,
            "adaptation_cd_m2": float(adaptation.photopic_cd_m2),
            "scotopic_adaptation_cd_m2": float(adaptation.scotopic_cd_m2),
            "white_xy": [float(c) for c in adaptation.white_xy], "model": name,
            **{k: float(v) for k, v in parameters.items() if k in ("m", "rod_share")}}
