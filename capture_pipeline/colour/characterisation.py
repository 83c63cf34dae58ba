"""Colour characterisation on a ColorChecker: linearise, white-balance, correct, by
leave-one-out.

The three phases of the reference workflow:

1. linearisation from the neutral row: a per-channel monotone curve (a cubic in the signal,
   through zero) fitted to the neutrals' reference luminance, or none (RAW data are linear, and
   a cubic through six neutrals that are not perfectly grey bends the other 18 patches: it costs
   the Nikon 5100 0.16 CIEDE2000 out of sample), chosen by leave-one-out like the correction;
2. white balance and exposure on the D4 neutral patch (``neutral 5 (.70 D)``): per-channel gains
   so that it reads its reference luminance in every channel;
3. a colour correction to the chart's reference XYZ, among colour-science's methods — Cheung et
   al. (2004) 3x3 matrix, Finlayson et al. (2015) root-polynomial (degrees 2 and 3), Vandermonde
   — chosen by their **leave-one-out** mean CIEDE2000 over the 24 patches, never by training
   error (higher-order fits overfit 24 patches).

The fitted profile is a JSON-ready dict applied to every image of a session.

References
----------
Cheung, V., Westland, S., Connah, D. and Ripamonti, C. (2004). A comparative study of the
characterisation of colour cameras by means of neural networks and polynomial transforms.
Coloration Technology, 120(1), 19-25. doi:10.1111/j.1478-4408.2004.tb00201.x
Finlayson, G. D., Mackiewicz, M. and Hurlbert, A. (2015). Color Correction Using
Root-Polynomial Regression. IEEE Transactions on Image Processing, 24(5), 1460-1470.
doi:10.1109/TIP.2015.2405336
Luo, M. R., Cui, G. and Rigg, B. (2001). The development of the CIE 2000 colour-difference
formula: CIEDE2000. Color Research & Application, 26(5), 340-350. doi:10.1002/col.1049
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["NEUTRAL_ROW", "D4_INDEX", "REFERENCE_WHITE_XY", "CORRECTION_MODELS",
           "LINEARISATIONS", "fit_linearisation", "fit_profile", "apply_profile", "delta_e2000",
           "read_profile"]

NEUTRAL_ROW = slice(18, 24)
"""Indices of the neutral patches (white 9.5 ... black 2) in ColorChecker order."""
D4_INDEX = 21
"""The D4 neutral, ``neutral 5 (.70 D)``, on which white balance and exposure are set."""
REFERENCE_WHITE_XY = np.array([0.3457, 0.3585])
"""D50 chromaticity: chart reference values (and CIELAB) are expressed under D50."""

CORRECTION_MODELS = {
    "Cheung 2004 (3x3)": {"method": "Cheung 2004", "terms": 3},
    "Finlayson 2015 root-polynomial, degree 2": {"method": "Finlayson 2015", "degree": 2},
    "Finlayson 2015 root-polynomial, degree 3": {"method": "Finlayson 2015", "degree": 3},
    "Vandermonde, degree 2": {"method": "Vandermonde", "degree": 2},
}
"""Candidate corrections: name -> colour.characterisation keyword arguments."""


def delta_e2000(xyz_a: np.ndarray, xyz_b: np.ndarray) -> np.ndarray:
    """CIEDE2000 between XYZ values (Y = 1 white) in CIELAB under D50."""
    import colour

    lab_a = colour.XYZ_to_Lab(xyz_a, REFERENCE_WHITE_XY)
    lab_b = colour.XYZ_to_Lab(xyz_b, REFERENCE_WHITE_XY)
    return colour.delta_E(lab_a, lab_b, method="CIE 2000")


def fit_linearisation(neutral_rgb: np.ndarray, neutral_y: np.ndarray) -> np.ndarray:
    """(3, 3) coefficients of ``y = a x + b x^2 + c x^3`` per channel (least squares through
    zero) mapping the neutrals' camera values to their reference luminance."""
    coefficients = np.zeros((3, 3))
    for channel in range(3):
        x = neutral_rgb[:, channel]
        design = np.stack([x, x**2, x**3], axis=1)
        solution, *_ = np.linalg.lstsq(design, neutral_y, rcond=None)
        # Keep the curve monotone over the range: fall back to a straight line otherwise.
        grid = np.linspace(0, x.max(), 64)
        if np.any(np.diff(np.stack([grid, grid**2, grid**3], axis=1) @ solution) < 0):
            solution = np.array([float(np.dot(x, neutral_y) / np.dot(x, x)), 0.0, 0.0])
        coefficients[channel] = solution
    return coefficients


def _identity(neutral_rgb: np.ndarray, neutral_y: np.ndarray) -> np.ndarray:
    return np.array([[1.0, 0.0, 0.0]] * 3)


LINEARISATIONS = {"none": _identity, "neutral-row cubic": fit_linearisation}
"""Linearisation name -> ``fit(neutral_rgb (6, 3), neutral_y (6,)) -> (3, 3) coefficients``."""


def _linearise(rgb: np.ndarray, coefficients: np.ndarray) -> np.ndarray:
    x = np.asarray(rgb, dtype=np.float64)
    return x * coefficients[:, 0] + x**2 * coefficients[:, 1] + x**3 * coefficients[:, 2]


def _correct(rgb, training_rgb, training_xyz, model: dict):
    import colour

    kwargs = {k: v for k, v in model.items() if k != "method"}
    return colour.characterisation.colour_correction(rgb, training_rgb, training_xyz,
                                                     method=model["method"], **kwargs)


def _evaluate_models(balanced: np.ndarray, reference_xyz: np.ndarray) -> dict:
    """Training statistics and leave-one-out mean CIEDE2000 of every correction model."""
    models = {}
    for name, model in CORRECTION_MODELS.items():
        corrected = _correct(balanced, balanced, reference_xyz, model)
        training = delta_e2000(corrected, reference_xyz)
        loo = []
        for k in range(24):
            keep = np.arange(24) != k
            predicted = _correct(balanced[k:k + 1], balanced[keep], reference_xyz[keep], model)
            loo.append(float(delta_e2000(predicted, reference_xyz[k:k + 1])[0]))
        models[name] = {"mean": float(training.mean()), "median": float(np.median(training)),
                        "p95": float(np.percentile(training, 95)), "max": float(training.max()),
                        "loo_mean": float(np.mean(loo))}
    return models


def fit_profile(chart_rgb: np.ndarray, reference_xyz: np.ndarray) -> tuple[dict, dict]:
    """Fit the three phases on 24 patches.

    Parameters
    ----------
    chart_rgb : (24, 3) float
        Camera RGB of the patches (linear sensor values, any scale).
    reference_xyz : (24, 3) float
        The chart's reference XYZ under D50 (white Y = 1).

    Returns
    -------
    profile : dict
        JSON-ready: linearisation coefficients, white-balance gains, the chosen model and its
        training patches (the correction is re-fitted from them when applied).
    report : dict
        Per model (after the chosen linearisation): training mean/median/p95/max CIEDE2000 and
        leave-one-out mean; the best leave-one-out mean of each linearisation; per patch of the
        chosen model: reference and corrected Lab and the difference.
    """
    import colour

    chart_rgb = np.asarray(chart_rgb, dtype=np.float64)
    reference_xyz = np.asarray(reference_xyz, dtype=np.float64)
    if chart_rgb.shape != (24, 3) or reference_xyz.shape != (24, 3):
        raise ValueError("a ColorChecker Classic has 24 patches: give (24, 3) arrays")
    candidates = {}
    for linearisation, fit in LINEARISATIONS.items():
        coefficients = fit(chart_rgb[NEUTRAL_ROW], reference_xyz[NEUTRAL_ROW, 1])
        linear = _linearise(chart_rgb, coefficients)
        gains = reference_xyz[D4_INDEX, 1] / np.maximum(linear[D4_INDEX], 1e-12)
        candidates[linearisation] = (coefficients, gains, _evaluate_models(linear * gains,
                                                                           reference_xyz))
    linearisation, chosen = min(
        ((lin, name) for lin, (_, _, models) in candidates.items() for name in models),
        key=lambda pair: candidates[pair[0]][2][pair[1]]["loo_mean"])
    coefficients, gains, models = candidates[linearisation]
    balanced = _linearise(chart_rgb, coefficients) * gains
    corrected = _correct(balanced, balanced, reference_xyz, CORRECTION_MODELS[chosen])
    lab_reference = colour.XYZ_to_Lab(reference_xyz, REFERENCE_WHITE_XY)
    lab_corrected = colour.XYZ_to_Lab(corrected, REFERENCE_WHITE_XY)
    patches = [{"index": k, "reference_lab": lab_reference[k].tolist(),
                "corrected_lab": lab_corrected[k].tolist(),
                "delta_e2000": float(delta_e2000(corrected[k], reference_xyz[k]))}
               for k in range(24)]
    profile = {"linearisation": coefficients.tolist(), "linearisation_method": linearisation,
               "white_balance_gains": gains.tolist(), "model": chosen,
               "training_rgb": balanced.tolist(),
               "training_xyz": reference_xyz.tolist(), "reference_white_xy":
               REFERENCE_WHITE_XY.tolist()}
    report = {"delta_e2000": models, "chosen": chosen, "linearisation": linearisation,
              "loo_mean_by_linearisation": {
                  lin: min(m["loo_mean"] for m in entry[2].values())
                  for lin, entry in candidates.items()},
              "patches": patches}
    return profile, report


def read_profile(path) -> dict:
    """A profile written by :func:`fit_profile` (``colour calibrate``), checked key by key.

    Raises
    ------
    ValueError
        An unreadable file, or a key missing or of the wrong shape (named, with the file).
    """
    import json

    path = Path(path)
    try:
        profile = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ValueError(f"{path}: not a readable profile ({error}); make one with lightsim "
                         "capture colour calibrate") from None
    if not isinstance(profile, dict):
        raise ValueError(f"{path}: a profile is a JSON object; make one with lightsim capture "
                         "colour calibrate")
    if profile.get("model") not in CORRECTION_MODELS:
        raise ValueError(f"{path}: 'model' is {profile.get('model')!r}, not one of "
                         f"{sorted(CORRECTION_MODELS)}")
    shapes = {"linearisation": None, "white_balance_gains": (3,), "training_rgb": (None, 3),
              "training_xyz": (None, 3)}
    for key, shape in shapes.items():
        try:
            value = np.asarray(profile[key], dtype=np.float64)
        except (KeyError, TypeError, ValueError):
            raise ValueError(f"{path}: the profile has no numeric {key!r}; make it again with "
                             "lightsim capture colour calibrate") from None
        good = np.isfinite(value).all() and (shape is None or (
            value.ndim == len(shape) and all(n is None or n == m
                                             for n, m in zip(shape, value.shape))))
        if not good:
            raise ValueError(f"{path}: {key!r} has shape {value.shape} or non-finite values")
    if len(profile["training_rgb"]) != len(profile["training_xyz"]):
        raise ValueError(f"{path}: training_rgb and training_xyz differ in length")
    return profile


def apply_profile(rgb: np.ndarray, profile: dict) -> np.ndarray:
    """(..., 3) XYZ (D50, white Y = 1) of camera RGB through a fitted profile."""
    linear = _linearise(rgb, np.asarray(profile["linearisation"]))
    balanced = linear * np.asarray(profile["white_balance_gains"])
    shape = balanced.shape
    corrected = _correct(balanced.reshape(-1, 3), np.asarray(profile["training_rgb"]),
                         np.asarray(profile["training_xyz"]), CORRECTION_MODELS[profile["model"]])
    return corrected.reshape(shape)
