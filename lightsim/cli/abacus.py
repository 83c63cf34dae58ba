"""``lightsim abacus ...``: the light-source catalogue."""

from __future__ import annotations

from pathlib import Path

from lightsim.cli.arguments import number, print_record, source, write_or_print
from lightsim.errors import SceneError

__all__ = ["add_commands"]


def _abacus_list(args) -> int:
    import abacus
    from abacus.report import TABLE_HEADER, table_row

    rows = [TABLE_HEADER] + [table_row(abacus.get(name)) for name in abacus.names()]
    widths = [max(len(row[i]) for row in rows) for i in range(len(TABLE_HEADER))]
    for row in rows:
        print("  ".join(cell.ljust(width) for cell, width in zip(row, widths)).rstrip())
    for base, entry in abacus.PARAMETRIC.items():
        low, high = entry["range"]
        print(f"{base}@VALUE: {entry['parameter']} {low:g}-{high:g} {entry['unit']}")
    return 0


def _abacus_show(args) -> int:
    record = source(args.name).to_json()
    print_record(record, args.json, sort_keys=True)
    return 0


def _abacus_plot(args) -> int:
    import matplotlib.pyplot as plt

    from abacus.report import plot_spds
    from lightsim.output import OutputSet

    sources = [source(name) for name in args.names]
    with OutputSet.for_files([args.out], args.force) as stage:
        figure = plot_spds(sources)
        figure.savefig(stage / Path(args.out).name, format="png")
        plt.close(figure)
    print(args.out)
    return 0


def _abacus_export(args) -> int:
    from abacus.report import spd_csv

    write_or_print(spd_csv(source(args.name)), args.out, args.force)
    return 0


def _abacus_sun(args) -> int:
    from abacus.historical_time import resolve_instant, sunset_hhmm
    from abacus.moonlight import (illuminated_fraction, moon_illuminance_lx, moon_position,
                                  phase_angle_deg)
    from abacus.solar_position import sun_position

    try:
        instant = resolve_instant(args.date, args.time, args.latitude, args.longitude,
                                  args.calendar, args.italian_epoch)
    except ValueError as error:
        raise SceneError(f"{error}; see lightsim abacus sun --help") from None
    elevation, azimuth = sun_position(instant.julian_day_ut, args.latitude, args.longitude)
    moon_elevation, moon_azimuth, distance = moon_position(instant.julian_day_ut, args.latitude,
                                                           args.longitude)
    phase = phase_angle_deg(instant.julian_day_ut)
    moonlight = moon_illuminance_lx(phase, moon_elevation, distance)
    record = {"note": instant.note, "calendar": instant.calendar,
              "local_date": "%04d-%02d-%02d" % instant.local_date,
              "local_mean_time": sunset_hhmm(instant.local_hours),
              "gregorian_date": "%04d-%02d-%02d" % instant.gregorian_date,
              "julian_day_ut": round(instant.julian_day_ut, 6),
              "sun_elevation_deg": round(elevation, 3), "sun_azimuth_deg": round(azimuth, 3),
              "moon_elevation_deg": round(moon_elevation, 3),
              "moon_azimuth_deg": round(moon_azimuth, 3),
              "moon_illuminated_fraction": round(illuminated_fraction(phase), 3),
              "moonlight_normal_lx": round(moonlight, 5)}
    print_record(record, args.json)
    return 0


def _abacus_luminaire(args) -> int:
    from abacus.luminaires import luminaire_source
    from lightsim.cli.arguments import input_errors
    from lightsim.output import OutputSet

    output = OutputSet.for_files([args.plot], args.force) if args.plot else None
    with input_errors():
        entry = luminaire_source(args.file, args.spd)
    distribution = entry.parameters["distribution"]
    record = {**distribution.summary(), "provenance": entry.provenance,
              **{k: v for k, v in entry.colorimetry().items() if k in ("cct_K", "duv")}}
    print_record(record, args.json, sort_keys=True)
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        import numpy as np

        gamma = np.radians(distribution.gamma_deg)
        fig = plt.figure(figsize=(5.5, 5.5), dpi=100)
        axes = fig.add_subplot(projection="polar")
        axes.set_theta_zero_location("S")
        for c, style in ((0.0, "-"), (90.0, "--")):
            ahead = distribution.intensity(distribution.gamma_deg, np.full_like(gamma, c))
            behind = distribution.intensity(distribution.gamma_deg,
                                            np.full_like(gamma, c + 180.0))
            axes.plot(np.concatenate([-gamma[::-1], gamma]),
                      np.concatenate([behind[::-1], ahead]), style,
                      label=f"C{c:g}-C{c + 180:g}")
        axes.set_title(f"{distribution.name}: luminous intensity (cd)", fontsize=10)
        axes.legend(loc="upper right", fontsize=8)
        with output as stage:
            fig.savefig(stage / Path(args.plot).name, format="png")
        plt.close(fig)
        print(args.plot)
    return 0


def add_commands(commands) -> None:
    abacus_cmd = commands.add_parser("abacus", help="light-source catalogue").add_subparsers(
        dest="abacus_command", required=True)
    abacus_cmd.add_parser("list", help="the entries with their colorimetry").set_defaults(
        func=_abacus_list)
    show = abacus_cmd.add_parser("show", help="one entry, its colorimetry and provenance")
    show.add_argument("name")
    show.add_argument("--json", action="store_true")
    show.set_defaults(func=_abacus_show)
    plot = abacus_cmd.add_parser("plot", help="relative SPDs with V and V' overlaid")
    plot.add_argument("names", nargs="+")
    plot.add_argument("--out", required=True, help="PNG file")
    plot.add_argument("--force", action="store_true", help="replace an existing file")
    plot.set_defaults(func=_abacus_plot)
    export = abacus_cmd.add_parser("export", help="an entry's SPD as CSV")
    export.add_argument("name")
    export.add_argument("--csv", action="store_true", help="CSV (the only format)")
    export.add_argument("--out", help="file (default: standard output)")
    export.add_argument("--force", action="store_true", help="replace an existing file")
    export.set_defaults(func=_abacus_export)
    luminaire = abacus_cmd.add_parser(
        "luminaire", help="a measured luminaire (IES LM-63 .ies, EULUMDAT .ldt): flux, peak, "
                          "beam; its polar diagram")
    luminaire.add_argument("file", help=".ies or .ldt file")
    luminaire.add_argument("--spd", help="spectrum: CSV (wavelength_nm, value) or IES TM-27 XML")
    luminaire.add_argument("--plot", metavar="PNG", help="write the polar intensity diagram")
    luminaire.add_argument("--json", action="store_true")
    luminaire.add_argument("--force", action="store_true", help="replace an existing plot")
    luminaire.set_defaults(func=_abacus_luminaire)
    sun = abacus_cmd.add_parser("sun", help="sun and moon for a historical date and hour")
    sun.add_argument("--date", required=True, help="YYYY-MM-DD")
    sun.add_argument("--time", required=True,
                     help="local mean time HH:MM, or an Italian hour: '2 italian', "
                          "'ore 2 di notte', 'second hour of the night'")
    sun.add_argument("--italian-epoch", default="ave-maria", choices=["ave-maria", "sunset"],
                     help="Italian hour 0: the evening Ave Maria (clocks and bells, half an "
                          "hour after sunset) or sunset (sundials)")
    sun.add_argument("--calendar", default="auto", choices=["auto", "julian", "gregorian"],
                     help="auto: Julian before 15 October 1582")
    sun.add_argument("--latitude", type=number(-90, 90), default=41.963, help="deg N (Tivoli)")
    sun.add_argument("--longitude", type=number(-180, 360), default=12.796, help="deg E (Tivoli)")
    sun.add_argument("--json", action="store_true")
    sun.set_defaults(func=_abacus_sun)
