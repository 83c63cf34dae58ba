"""The viewer's tone mapping: ``lightsim tonemap``'s photopic model as one 3x3 matrix and the
display encoding, for a post-process pass in the browser.

The photopic model (CAT16 to the adapting white with CIECAM16's degree of adaptation, then
Ward's (1994) contrast-preserving scale to the display) is linear in the scene's colour, so for
one adaptation it is a matrix from the render's linear Rec.709 radiance (cd/m^2) to display-
relative Rec.709 (1 = the display's peak); the pass then applies the same highlight shoulder,
hue-keeping peak scaling and sRGB encoding as :func:`lightsim.perception.display.encode_display`.
The adaptation is measured as ``lightsim tonemap`` measures it, on a small path-traced render of
the viewer's camera. The mesopic and scotopic models add the rods' signal, which needs the
scotopic luminance of every pixel: the viewer does not have it, and shows night scenes with the
photopic model at the night's adapting luminance (the validation loop measures what that
costs).
"""

from __future__ import annotations

import numpy as np

__all__ = ["ADAPTATION_RENDER", "display_parameters"]

ADAPTATION_RENDER = {"width": 96, "spp": 16}
"""Size and samples of the render the adaptation is measured on."""


def display_parameters(scene_path, variants, camera) -> dict:
    """``{"matrix": 3x3 row-major, "shoulder_white", "adaptation_cd_m2", "degree", "model"}``
    of the viewer's display pass for one lighting hypothesis."""
    import colour

    from lightsim.exr import xyz_to_rec709
    from lightsim.perception.display import SHOULDER_WHITE
    from lightsim.perception.models import estimate_adaptation, photopic
    from lightsim.render import RenderSettings, render_channels
    from lightsim.usd.stage import open_stage
    from lightsim.usd.translate import translate_stage

    translation = translate_stage(open_stage(scene_path, variants), camera)
    width = ADAPTATION_RENDER["width"]
    height = max(1, int(round(width / translation.camera.aspect)))
    channels, _ = render_channels(scene_path, variants, camera, RenderSettings(
        spp=ADAPTATION_RENDER["spp"], pass_spp=ADAPTATION_RENDER["spp"],
        resolution=(width, height)), vision=True)
    adaptation = estimate_adaptation(channels[..., :3].astype(np.float64),
                                     channels[..., 3].astype(np.float64))
    to_xyz = np.asarray(colour.RGB_COLOURSPACES["sRGB"].matrix_RGB_to_XYZ)
    columns = []
    for axis in range(3):
        xyz = to_xyz[:, axis][None, None, :]
        shown, parameters = photopic(xyz, np.zeros((1, 1)), adaptation)
        columns.append(xyz_to_rec709(shown)[0, 0])
    return {"matrix": [[float(v) for v in row] for row in np.array(columns).T],
            "shoulder_white": SHOULDER_WHITE,
            "adaptation_cd_m2": float(adaptation.photopic_cd_m2),
            "degree": float(parameters["degree_of_adaptation"]), "model": "photopic"}
