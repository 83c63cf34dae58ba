"""Presenting abacus entries: a table row, a CSV export and a plot of relative SPDs with the
photopic V(lambda) and scotopic V'(lambda) curves."""

from __future__ import annotations

import io

__all__ = ["table_row", "TABLE_HEADER", "spd_csv", "plot_spds"]

TABLE_HEADER = ("name", "kind", "CCT K", "Ra", "S/P", "photometric", "spectrum", "assumed")


def table_row(source) -> tuple[str, ...]:
    """One row of ``lightsim abacus list``."""
    derived = source.colorimetry()
    quantity, value = source.photometric() if (
        source.luminous_intensity_cd or source.luminous_flux_lm or source.illuminance_lx
    ) else ("model", None)
    unit = {"luminous_intensity_cd": "cd", "luminous_flux_lm": "lm", "illuminance_lx": "lx"}
    photometric = f"{value:g} {unit[quantity]}" if value is not None else "sky model"
    return (source.name, source.kind, f"{derived['cct_K']:.0f}", f"{derived['cri_ra']:.0f}",
            f"{derived['sp_ratio']:.2f}", photometric,
            "measured" if source.measured else "modelled",
            ", ".join(source.assumed) if source.assumed else "-")


def spd_csv(source) -> str:
    """``wavelength_nm,relative_power`` rows, 360-830 nm in 1 nm steps, peak 1."""
    from abacus.colorimetry import WAVELENGTHS_NM, on_grid

    values = on_grid(source.spd, "edge")
    values = values / values.max()
    out = io.StringIO()
    out.write(f"# {source.name}: relative spectral power; {source.provenance}\n")
    out.write("wavelength_nm,relative_power\n")
    for wavelength, value in zip(WAVELENGTHS_NM, values):
        out.write(f"{wavelength:.0f},{value:.6g}\n")
    return out.getvalue()


def plot_spds(sources):
    """A matplotlib figure of relative SPDs (each peak 1) with V(lambda) and V'(lambda)
    overlaid; the caller saves it (``figure.savefig(path)``) and closes it."""
    import colour
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from abacus.colorimetry import WAVELENGTHS_NM, on_grid

    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=120)
    for source in sources:
        values = on_grid(source.spd, "edge")
        ax.plot(WAVELENGTHS_NM, values / values.max(), lw=2, label=source.name)
    photopic = colour.colorimetry.SDS_LEFS_PHOTOPIC["CIE 1924 Photopic Standard Observer"]
    scotopic = colour.colorimetry.SDS_LEFS_SCOTOPIC["CIE 1951 Scotopic Standard Observer"]
    ax.plot(photopic.wavelengths, photopic.values, "k--", lw=1, label="V(λ) photopic")
    ax.plot(scotopic.wavelengths, scotopic.values, "k:", lw=1, label="V′(λ) scotopic")
    ax.set_xlim(360, 830)
    ax.set_ylim(0, 1.05)
    ax.set_xlabel("wavelength (nm)")
    ax.set_ylabel("relative spectral power")
    ax.legend(fontsize=8, loc="upper left")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig
