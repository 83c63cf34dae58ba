"""Measured luminaires: IES LM-63 and EULUMDAT intensity distributions, and spectral power
distributions (CSV, IES TM-27 XML), read into abacus entries.

A manufacturer describes a luminaire by its luminous intensity (cd) on a grid of directions in
the type C photometric frame (IES LM-63; EULUMDAT): the vertical angle gamma from the nadir
(0 deg straight down the luminaire's axis, 180 deg straight up) and the horizontal angle C of
the half-plane, from C = 0 along the luminaire's length, counter-clockwise seen from above.
The files store only the planes their symmetry needs; :func:`read_luminaire` expands them to
the full sphere and resamples them on a regular grid (``GAMMA_STEP_DEG`` x ``C_STEP_DEG``,
bilinear between the file's angles, so the file's own values are kept exactly where its angles
fall on the grid), which the renderer looks up bilinearly. The luminaire's flux is the integral
of that distribution, ``Phi = int I(gamma, C) sin(gamma) dgamma dC``.

IES LM-63 (1995, 2002): keywords, ``TILT=NONE`` (or ``INCLUDE``, whose tilt table is read and
not applied: it matters only for a lamp tilted from its measured position), then number of
lamps, lumens per lamp, candela multiplier, numbers of vertical and horizontal angles,
photometric type (1 = C; types A and B, for floodlights and vehicle lamps, are refused), units,
dimensions, ballast factor, ballast-lamp factor (1995; "future use" in 2002), input watts, the
angles and the candela values, one horizontal angle after another. Candela = value x multiplier
x ballast factor x ballast-lamp factor. Horizontal symmetry from the last angle: 0 (about the
axis), 90 (quadrants), 180 (the C0-C180 plane), 90 to 270 (the C90-C270 plane), 360 (none).

EULUMDAT (``.ldt``, Stockmar 1990): fixed lines; symmetry ``Isym`` 0 (none), 1 (about the
axis), 2 (C0-C180 plane), 3 (C90-C270 plane), 4 (both); intensities in cd per 1000 lm of the
lamps, so candela = value x conversion factor x lamp flux / 1000.

A spectrum is a CSV of ``wavelength_nm, value`` rows (a header line allowed) or an IES TM-27
XML document (``SpectralDistribution/SpectralData`` elements with a ``wavelength`` attribute).

References
----------
IES (2002). IES LM-63-02, Standard File Format for the Electronic Transfer of Photometric Data
and Related Information. Illuminating Engineering Society of North America.
Stockmar, A. W. (1990). EULUMDAT: ein Leuchtendatenformat für den europäischen
Beleuchtungsplaner. Tagungsband Licht '90, 641-644.
IES (2014). IES TM-27-14, IES Standard Format for the Electronic Transfer of Spectral Data.
Illuminating Engineering Society.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["GAMMA_STEP_DEG", "C_STEP_DEG", "IntensityDistribution", "READERS",
           "read_luminaire", "read_ies", "read_eulumdat", "read_spd", "luminaire_source"]

GAMMA_STEP_DEG = 0.5
C_STEP_DEG = 0.5


@dataclass
class IntensityDistribution:
    """A luminaire's luminous intensity over the sphere, type C frame.

    Attributes
    ----------
    gamma_deg : (n_gamma,) float
        Vertical angles from the nadir, 0 ... 180, regular (``GAMMA_STEP_DEG``).
    c_deg : (n_c,) float
        Horizontal angles 0 ... 360 (both ends), regular (``C_STEP_DEG``).
    candela : (n_c, n_gamma) float
        Luminous intensity, cd.
    lamp_lumens : float or None
        The lamps' flux the file states (lm), None for absolute photometry.
    name : str
    metadata : dict
        The file's keywords or header lines (manufacturer, catalogue number...).
    """

    gamma_deg: np.ndarray
    c_deg: np.ndarray
    candela: np.ndarray
    lamp_lumens: float | None
    name: str
    metadata: dict = field(default_factory=dict)

    def flux_lm(self) -> float:
        """Luminous flux, the integral of the intensity over the sphere (lm)."""
        g, c = np.radians(self.gamma_deg), np.radians(self.c_deg)
        over_gamma = np.trapezoid(self.candela * np.sin(g)[None, :], g, axis=1)
        return float(np.trapezoid(over_gamma, c))

    def intensity(self, gamma_deg, c_deg) -> np.ndarray:
        """Bilinear intensity (cd) at the given angles (the renderer's lookup)."""
        gi = np.clip(np.asarray(gamma_deg, float) / GAMMA_STEP_DEG, 0, len(self.gamma_deg) - 1)
        ci = np.mod(np.asarray(c_deg, float), 360.0) / C_STEP_DEG
        g0 = np.minimum(gi.astype(int), len(self.gamma_deg) - 2)
        c0 = np.minimum(ci.astype(int), len(self.c_deg) - 2)
        tg, tc = gi - g0, ci - c0
        table = self.candela
        return ((1 - tc) * ((1 - tg) * table[c0, g0] + tg * table[c0, g0 + 1])
                + tc * ((1 - tg) * table[c0 + 1, g0] + tg * table[c0 + 1, g0 + 1]))

    def summary(self) -> dict:
        """Flux, peak intensity and its direction, beam (50 %) and field (10 %) angles of the
        C0 plane's downward half."""
        peak = np.unravel_index(np.argmax(self.candela), self.candela.shape)
        down = self.candela[0, self.gamma_deg <= 90]
        angles = {}
        for label, level in (("beam_angle_deg", 0.5), ("field_angle_deg", 0.1)):
            inside = np.nonzero(down >= level * down.max())[0] if down.max() > 0 else []
            angles[label] = float(2 * self.gamma_deg[inside[-1]]) if len(inside) else None
        return {"name": self.name, "flux_lm": self.flux_lm(), "lamp_lumens": self.lamp_lumens,
                "peak_cd": float(self.candela[peak]),
                "peak_at": {"gamma_deg": float(self.gamma_deg[peak[1]]),
                            "c_deg": float(self.c_deg[peak[0]])}, **angles}


def _full_planes(c_deg: np.ndarray, planes: np.ndarray, path: Path):
    """Horizontal angles and planes (n_c, n_gamma) over 0 ... 360 from a file's symmetric
    subset."""
    c = np.asarray(c_deg, float)
    if len(c) == 1:
        return np.array([0.0, 360.0]), np.vstack([planes, planes])
    first, last = c[0], c[-1]
    if first == 0 and last == 90:          # quadrants
        c1 = np.concatenate([c, 180 - c[::-1][1:]])
        p1 = np.vstack([planes, planes[::-1][1:]])
        return np.concatenate([c1, 360 - c1[::-1][1:]]), np.vstack([p1, p1[::-1][1:]])
    if first == 0 and last == 180:         # the C0-C180 plane
        return np.concatenate([c, 360 - c[::-1][1:]]), np.vstack([planes, planes[::-1][1:]])
    if first == 90 and last == 270:        # the C90-C270 plane: I(C) = I(180 - C)
        low, high = (c > 90) & (c <= 180), (c >= 180) & (c < 270)
        angles = np.concatenate([180 - c[low][::-1], c, 540 - c[high][::-1]])
        rows = np.vstack([planes[low][::-1], planes, planes[high][::-1]])
        return angles, rows
    if first == 0 and last == 360:
        return c, planes
    raise ValueError(f"{path}: horizontal angles {first:g} ... {last:g} are none of the "
                     "symmetries of type C photometry (0; 0-90; 0-180; 90-270; 0-360)")


def _resampled(gamma: np.ndarray, c: np.ndarray, planes: np.ndarray) -> tuple:
    """The table bilinearly resampled on the regular grid; zero outside the file's gammas."""
    grid_g = np.arange(0.0, 180.0 + GAMMA_STEP_DEG / 2, GAMMA_STEP_DEG)
    grid_c = np.arange(0.0, 360.0 + C_STEP_DEG / 2, C_STEP_DEG)
    along_gamma = np.array([np.interp(grid_g, gamma, row, left=0.0, right=0.0)
                            for row in planes])
    inside = (grid_g >= gamma[0] - 1e-9) & (grid_g <= gamma[-1] + 1e-9)
    along_gamma[:, ~inside] = 0.0
    table = np.array([np.interp(grid_c, c, along_gamma[:, k]) for k in range(len(grid_g))]).T
    return grid_g, grid_c, table


def _numbers(tokens: list[str], count: int, what: str, path: Path) -> np.ndarray:
    if len(tokens) < count:
        raise ValueError(f"{path}: the file ends before its {what} ({count} numbers wanted, "
                         f"{len(tokens)} left)")
    try:
        values = np.array([float(t) for t in tokens[:count]])
    except ValueError as error:
        raise ValueError(f"{path}: {what}: {error}") from None
    del tokens[:count]
    if not np.all(np.isfinite(values)):
        raise ValueError(f"{path}: {what} are not all finite numbers")
    return values


def read_ies(path) -> IntensityDistribution:
    """Read an IES LM-63 file (see the module's docstring); ValueError names what is wrong."""
    path = Path(path)
    lines = path.read_text(errors="replace").splitlines()
    metadata, index = {}, 0
    if lines and lines[0].upper().startswith("IESNA"):
        metadata["format"] = lines[0].strip()
        index = 1
    while index < len(lines) and not lines[index].upper().startswith("TILT="):
        match = re.match(r"\s*\[(\w+)\]\s*(.*)", lines[index])
        if match:
            metadata[match.group(1).upper()] = match.group(2).strip()
        index += 1
    if index == len(lines):
        raise ValueError(f"{path}: no TILT= line; not an IES LM-63 file")
    tilt = lines[index].split("=", 1)[1].strip().upper()
    tokens = " ".join(lines[index + 1:]).split()
    if tilt == "INCLUDE":
        _numbers(tokens, 1, "lamp-to-luminaire geometry", path)
        pairs = int(_numbers(tokens, 1, "number of tilt angles", path)[0])
        _numbers(tokens, 2 * pairs, "tilt angles and factors", path)
    elif tilt != "NONE":
        raise ValueError(f"{path}: TILT={tilt} names a separate tilt file; put its table in "
                         "the file (TILT=INCLUDE) or remove it (TILT=NONE)")
    (lamps, lumens, multiplier, n_v, n_h, kind, _units, _w, _l, _h) = _numbers(
        tokens, 10, "photometric header", path)
    ballast, ballast_lamp, _watts = _numbers(tokens, 3, "ballast and power line", path)
    if int(kind) != 1:
        raise ValueError(f"{path}: photometric type {int(kind)} ({'B' if kind == 2 else 'A'}); "
                         "only type C (1), the one of interior luminaires, is read")
    n_v, n_h = int(n_v), int(n_h)
    if n_v < 2 or n_h < 1:
        raise ValueError(f"{path}: {n_v} vertical and {n_h} horizontal angles; at least 2 and 1")
    gamma = _numbers(tokens, n_v, "vertical angles", path)
    c = _numbers(tokens, n_h, "horizontal angles", path)
    values = _numbers(tokens, n_v * n_h, "candela values", path).reshape(n_h, n_v)
    if np.any(np.diff(gamma) <= 0) or np.any(np.diff(c) < 0) or gamma[0] < 0 or gamma[-1] > 180:
        raise ValueError(f"{path}: the angles must increase within 0 ... 180 (vertical) and "
                         "0 ... 360 (horizontal)")
    factor = multiplier * ballast * (ballast_lamp if ballast_lamp > 0 else 1.0)
    c_full, planes = _full_planes(c, values * factor, path)
    grid_g, grid_c, table = _resampled(gamma, c_full, planes)
    name = metadata.get("LUMINAIRE") or metadata.get("LUMCAT") or path.stem
    return IntensityDistribution(grid_g, grid_c, table,
                                 float(lamps * lumens) if lumens > 0 else None, name, metadata)


def read_eulumdat(path) -> IntensityDistribution:
    """Read an EULUMDAT file (see the module's docstring); ValueError names what is wrong."""
    path = Path(path)
    lines = [line.strip() for line in path.read_text(errors="replace").splitlines()]

    def number(k, what):
        try:
            return float(lines[k].replace(",", "."))
        except (IndexError, ValueError):
            raise ValueError(f"{path}: line {k + 1} ({what}) is not a number") from None

    isym, mc, ng = int(number(2, "Isym")), int(number(3, "Mc")), int(number(5, "Ng"))
    if isym not in (0, 1, 2, 3, 4):
        raise ValueError(f"{path}: line 3: Isym {isym} is not 0 ... 4")
    if mc < 1 or ng < 2:
        raise ValueError(f"{path}: {mc} C planes and {ng} gamma angles; at least 1 and 2")
    conversion = number(23, "conversion factor")
    sets = int(number(25, "number of lamp sets"))
    k = 26
    flux = sum(abs(number(k + 2 * sets + s, "lamp flux")) for s in range(sets))
    k += 6 * sets + 10                      # lamp sets, then the ten direct ratios
    c = np.array([number(k + i, "C angle") for i in range(mc)])
    k += mc
    gamma = np.array([number(k + i, "gamma angle") for i in range(ng)])
    k += ng
    first, count = {0: (0, mc), 1: (0, 1), 2: (0, mc // 2 + 1), 3: (3 * mc // 4, mc // 2 + 1),
                    4: (0, mc // 4 + 1)}[isym]
    values = np.array([number(k + i, "intensity") for i in range(count * ng)]).reshape(count, ng)
    stored = np.array([c[(first + i) % mc] for i in range(count)])
    if isym == 3:
        stored = np.where(stored >= 270, stored - 360, stored)     # 270 ... 90 as -90 ... 90
        stored, values = 180 - stored[::-1], values[::-1]          # mirrored to 90 ... 270
    candela = values * conversion * flux / 1000.0
    if isym == 0:
        c_full, planes = np.concatenate([stored, [360.0]]), np.vstack([candela, candela[:1]])
    else:
        c_full, planes = _full_planes(stored, candela, path)
    grid_g, grid_c, table = _resampled(gamma, c_full, planes)
    metadata = {"manufacturer": lines[0], "luminaire": lines[8], "number": lines[9]}
    return IntensityDistribution(grid_g, grid_c, table, flux or None,
                                 lines[8] or path.stem, metadata)


READERS = {".ies": read_ies, ".ldt": read_eulumdat}
"""Luminaire file suffix: its reader."""


def read_luminaire(path) -> IntensityDistribution:
    """Read an ``.ies`` or ``.ldt`` file by its suffix."""
    path = Path(path)
    reader = READERS.get(path.suffix.lower())
    if reader is None:
        raise ValueError(f"{path}: not a luminaire file; give {' or '.join(READERS)}")
    try:
        return reader(path)
    except OSError as error:
        raise ValueError(f"{path}: cannot read it ({error.strerror})") from None


def read_spd(path):
    """A spectral power distribution from a CSV (``wavelength_nm, value``) or an IES TM-27 XML
    file, as a ``colour.SpectralDistribution`` (relative)."""
    import colour

    path = Path(path)
    try:
        text = path.read_text(errors="replace")
    except OSError as error:
        raise ValueError(f"{path}: cannot read it ({error.strerror})") from None
    if path.suffix.lower() == ".xml":
        import xml.etree.ElementTree as ElementTree

        try:
            root = ElementTree.fromstring(text)
        except ElementTree.ParseError as error:
            raise ValueError(f"{path}: not valid XML ({error})") from None
        pairs = [(float(e.get("wavelength")), float(e.text)) for e in root.iter()
                 if e.tag.rsplit("}", 1)[-1] == "SpectralData" and e.get("wavelength")]
    else:
        pairs = []
        for number, line in enumerate(text.splitlines(), 1):
            cells = [c.strip() for c in line.replace(";", ",").split(",") if c.strip()]
            if len(cells) < 2:
                continue
            try:
                pairs.append((float(cells[0]), float(cells[1])))
            except ValueError:
                if pairs:
                    raise ValueError(f"{path}:{number}: {line!r} is not wavelength, value")
    if len(pairs) < 3:
        raise ValueError(f"{path}: fewer than 3 (wavelength, value) pairs")
    wavelengths, values = np.array(pairs).T
    if np.any(np.diff(wavelengths) <= 0) or np.any(values < 0) or values.max() <= 0:
        raise ValueError(f"{path}: wavelengths must increase and values be >= 0, not all 0")
    return colour.SpectralDistribution(dict(zip(wavelengths, values)), name=path.stem)


def luminaire_source(luminaire_path, spd_path=None, cct_K: float = 3000.0):
    """An abacus :class:`~abacus.source.Source` of a measured luminaire: its flux the
    distribution's integral, its spectrum the SPD file's (a blackbody of ``cct_K`` without
    one), the distribution in ``parameters["distribution"]``."""
    import colour

    from abacus.source import Source

    distribution = read_luminaire(luminaire_path)
    if spd_path is not None:
        spd, spectrum_note = read_spd(spd_path), f"spectrum from {Path(spd_path).name}"
    else:
        spd = colour.sd_blackbody(cct_K, colour.SpectralShape(360, 830, 1))
        spectrum_note = f"no spectrum given: a {cct_K:g} K blackbody (assumed)"
    return Source(name=f"luminaire/{Path(luminaire_path).stem}", kind="luminaire", spd=spd,
                  luminous_flux_lm=distribution.flux_lm(), measured=spd_path is not None,
                  assumed=() if spd_path is not None else ("spd",),
                  provenance=f"intensity distribution from {Path(luminaire_path).name} "
                             f"({distribution.name}); {spectrum_note}",
                  parameters={"distribution": distribution})


