"""The ``uamlit`` command line.

Exit codes: 0 success; 2 bad input (unparsable or out-of-range arguments, unusable data, a point inside
an obstacle); 3 the solver did not converge (``dnc``); 4 a trajectory failed verification; 5 a download
or other external failure. On any error nothing is written to ``--out``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Sequence

EXIT_OK, EXIT_INPUT, EXIT_DNC, EXIT_VERIFY, EXIT_EXTERNAL = 0, 2, 3, 4, 5


class CliError(Exception):
    def __init__(self, message: str, code: int = EXIT_INPUT):
        super().__init__(message)
        self.code = code


def _latlon(text: str) -> tuple[float, float]:
    from uamlit.geo import parse_latlon

    try:
        return parse_latlon(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _add_scenario_args(p: argparse.ArgumentParser) -> None:
    from uamlit.params import CorridorOptions
    from uamlit.scenarios import Scenario

    jfk = Scenario(0.0, 0.0, 0.0)
    p.add_argument("--origin", type=_latlon, required=True, metavar="LAT,LON", help="origin, degrees")
    p.add_argument("--origin-elev", type=float, default=jfk.origin_elev_m, metavar="M",
                   help="origin ground elevation, m AMSL (default %(default)s)")
    p.add_argument("--dest", type=_latlon, default=(jfk.dest_lat, jfk.dest_lon), metavar="LAT,LON",
                   help="destination, degrees (default: the JFK point of data/scenarios.csv)")
    p.add_argument("--dest-elev", type=float, default=jfk.dest_elev_m, metavar="M",
                   help="destination elevation, m AMSL (default %(default)s)")
    p.add_argument("--altitude", type=float, required=True, metavar="M", help="cruise altitude, m AMSL")
    p.add_argument("--buildings", type=Path, default=None, metavar="PATH",
                   help="building file (default: $UAMLIT_BUILDINGS)")
    p.add_argument("--half-width", type=float, default=CorridorOptions().half_width_m, metavar="M",
                   help="corridor half-width, m (default %(default)s)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="uamlit", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    plan = sub.add_parser("plan", help="plan one flight and write summary.json and obstacles.geojson")
    _add_scenario_args(plan)
    plan.add_argument("--method", choices=("bl1",), default="bl1", help="planning method")
    plan.set_defaults(func=cmd_plan)

    data = sub.add_parser("data", help="building data")
    dsub = data.add_subparsers(dest="data_command", required=True)
    dl = dsub.add_parser("download", help="download tall NYC Open Data building footprints")
    dl.add_argument("--out", type=Path, required=True, metavar="PATH", help="GeoJSON file to write")
    dl.add_argument("--base-url", default=None, help="Socrata host (default: NYC Open Data)")
    dl.add_argument("--dataset", default=None, help="dataset id (default: Building Footprints)")
    dl.add_argument("--min-top-m", type=float, default=None, metavar="M",
                    help="keep footprints whose top AMSL is at least this (default: h_min - L_v)")
    dl.add_argument("--cache-dir", type=Path, default=None, metavar="DIR", help="cache folder")
    dl.add_argument("--force", action="store_true", help="ignore the cache")
    dl.set_defaults(func=cmd_download)

    info = dsub.add_parser("info", help="load a building file and report what the loader found")
    info.add_argument("--buildings", type=Path, default=None, metavar="PATH")
    info.set_defaults(func=cmd_data_info)

    book = sub.add_parser("book", help="execute the chapter notebooks with papermill and build the book")
    book.add_argument("--origin", type=_latlon, default=None, metavar="LAT,LON")
    book.add_argument("--altitude", type=float, default=None, metavar="M")
    book.add_argument("--buildings", type=Path, default=None, metavar="PATH")
    book.add_argument("--no-html", action="store_true", help="only execute the notebooks")
    book.set_defaults(func=cmd_book)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or EXIT_OK)
    except CliError as exc:
        print(f"uamlit: error: {exc}", file=sys.stderr)
        return exc.code
    except (ValueError, FileNotFoundError) as exc:
        print(f"uamlit: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("uamlit: interrupted", file=sys.stderr)
        return 130


def _scenario_from_args(args: argparse.Namespace):
    from uamlit.scenarios import Scenario

    return Scenario(
        origin_lat=args.origin[0], origin_lon=args.origin[1], altitude_m=args.altitude,
        origin_elev_m=args.origin_elev, dest_lat=args.dest[0], dest_lon=args.dest[1],
        dest_elev_m=args.dest_elev,
    )


def _params_from_args(args: argparse.Namespace):
    from dataclasses import replace

    from uamlit.params import Params

    p = Params()
    return replace(p, corridor=replace(p.corridor, half_width_m=args.half_width))


def _progress(msg: str) -> None:
    print(f"[uamlit] {msg}", file=sys.stderr, flush=True)


def cmd_plan(args: argparse.Namespace) -> int:
    from uamlit.buildings import load_buildings
    from uamlit.io import atomic_write_text, staged_dir
    from uamlit.pipeline import prepare, run_bl1

    t0 = time.perf_counter()
    scenario = _scenario_from_args(args)
    params = _params_from_args(args)
    params.limits.check_altitude(scenario.altitude_m)
    scenario.validate()
    _progress("loading buildings")
    data = load_buildings(args.buildings)
    _progress("obstacles at cruise altitude")
    prepared = prepare(scenario, data, params)
    result = run_bl1(prepared)
    summary = {
        "method": args.method,
        "status": "ok",
        "flight_time_s": round(result.flight_time_s, 3),
        "runtime_s": round(time.perf_counter() - t0, 3),
        "n_obstacles": prepared.obstacles.count,
        "distance_km": round(result.distance_m / 1000.0, 4),
        "origin": {"lat": scenario.origin_lat, "lon": scenario.origin_lon, "elev_m": scenario.origin_elev_m},
        "dest": {"lat": scenario.dest_lat, "lon": scenario.dest_lon, "elev_m": scenario.dest_elev_m},
        "altitude_m": scenario.altitude_m,
        "half_width_m": prepared.corridor.half_width_m,
        "buildings": str(data.path),
        "phases_s": {"ascent": result.ascent_s, "cruise": result.cruise_s, "descent": result.descent_s},
    }
    with staged_dir(args.out) as tmp:
        atomic_write_text(tmp / "obstacles.geojson", obstacles_geojson(prepared.obstacles))
        atomic_write_text(tmp / "summary.json", json.dumps(summary, indent=2))
    _progress(f"{args.method}: {summary['flight_time_s']:.1f} s, {summary['n_obstacles']} obstacles -> {args.out}")
    print(json.dumps(summary, indent=2))
    return EXIT_OK


def obstacles_geojson(obstacles) -> str:
    """The buffered obstacles as a GeoJSON FeatureCollection in EPSG:4326 (id, top_amsl_m, source)."""
    return obstacles.to_lonlat()[["id", "top_amsl_m", "source", "geometry"]].to_json(drop_id=True)


def cmd_data_info(args: argparse.Namespace) -> int:
    from uamlit.buildings import load_buildings

    print(load_buildings(args.buildings).report())
    return EXIT_OK


def cmd_download(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from uamlit import download

    opts = download.DownloadOptions()
    changes = {k: v for k, v in (("base_url", args.base_url), ("dataset", args.dataset),
                                 ("min_top_m", args.min_top_m), ("cache_dir", args.cache_dir)) if v is not None}
    opts = replace(opts, **changes)
    try:
        res = download.download_tall_footprints(args.out, opts, force=args.force, progress=_progress)
    except download.DownloadError as exc:
        raise CliError(str(exc), EXIT_EXTERNAL) from exc
    _progress(f"{res.n_features} footprints in {res.n_pages} page(s){' (cache)' if res.from_cache else ''} -> {res.path}")
    return EXIT_OK


def cmd_book(args: argparse.Namespace) -> int:
    from uamlit.book import BookOptions, build_book

    opts = BookOptions()
    if args.origin is not None or args.altitude is not None or args.buildings is not None:
        from dataclasses import replace

        opts = replace(opts, origin=args.origin or opts.origin, altitude_m=args.altitude or opts.altitude_m,
                       buildings=str(args.buildings) if args.buildings else opts.buildings)
    build_book(opts, html=not args.no_html, progress=_progress)
    return EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
