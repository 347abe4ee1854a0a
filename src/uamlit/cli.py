"""The ``uamlit`` command line.

Exit codes: 0 success; 2 bad input (unparsable or out-of-range arguments, unusable data, a point inside
an obstacle); 3 the solver did not converge (``dnc``); 4 a trajectory failed verification; 5 a download
or other external failure; 6 a solve was stopped by the wall-time safety net (``timeout``). On any error nothing is written to ``--out``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Sequence

EXIT_OK, EXIT_INPUT, EXIT_DNC, EXIT_VERIFY, EXIT_EXTERNAL, EXIT_TIMEOUT = 0, 2, 3, 4, 5, 6


class CliError(Exception):
    def __init__(self, message: str, code: int = EXIT_INPUT):
        super().__init__(message)
        self.code = code


#: Options whose value is a point: ``--origin -74.0,40.7`` is joined to ``--origin=-74.0,40.7`` before
#: argparse sees it (argparse would read a value that starts with ``-`` and holds a comma as an option).
POINT_OPTIONS = ("--origin", "--dest")
BUILDINGS_HELP = "building file (default: $UAMLIT_BUILDINGS, else the embedded data/buildings/nyc_tall_buildings.parquet)"


def _join_negative_values(argv: Sequence[str]) -> list[str]:
    out, args = [], list(argv)
    i = 0
    while i < len(args):
        if args[i] in POINT_OPTIONS and i + 1 < len(args) and len(args[i + 1]) > 1 and args[i + 1][0] == "-" \
                and (args[i + 1][1].isdigit() or args[i + 1][1] == "."):
            out.append(f"{args[i]}={args[i + 1]}")
            i += 2
            continue
        out.append(args[i])
        i += 1
    return out


def _point(text: str):
    """``LAT,LON`` or a place of data/places.csv (:func:`uamlit.data.places.resolve_point`)."""
    from uamlit.data.places import resolve_point

    try:
        return resolve_point(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _departure(text: str):
    from uamlit.report.exports import parse_departure

    try:
        return parse_departure(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _add_departure_arg(p: argparse.ArgumentParser) -> None:
    from uamlit.report.exports import DEFAULT_DEPARTURE, iso_utc

    p.add_argument("--departure", type=_departure, default=DEFAULT_DEPARTURE, metavar="ISO",
                   help="departure time of the time-stamped outputs, ISO 8601 (no offset = UTC; default: the "
                        f"fixed epoch {iso_utc(DEFAULT_DEPARTURE)}, so outputs are deterministic)")


def _add_scenario_args(p: argparse.ArgumentParser, required: bool = True) -> None:
    from uamlit.params import CorridorOptions

    point = "LAT,LON|PLACE"
    places = "LAT,LON in degrees, or a place of data/places.csv such as downtown-heliport or jfk"
    p.add_argument("--origin", type=_point, required=required, default=None, metavar=point, help=f"origin: {places}")
    p.add_argument("--origin-elev", type=float, default=None, metavar="M",
                   help="origin ground elevation, m AMSL (default: the place's elevation, else 0)")
    p.add_argument("--dest", type=_point, default=None, metavar=point,
                   help="destination, as --origin (default: jfk, the destination of data/scenarios.csv)")
    p.add_argument("--dest-elev", type=float, default=None, metavar="M",
                   help="destination elevation, m AMSL (default: the place's elevation, else 0)")
    p.add_argument("--altitude", type=float, required=required, default=None, metavar="M",
                   help="cruise altitude, m AMSL")
    p.add_argument("--buildings", type=Path, default=None, metavar="PATH", help=BUILDINGS_HELP)
    p.add_argument("--half-width", type=float, default=CorridorOptions().half_width_m, metavar="M",
                   help="corridor half-width, m (default %(default)s)")
    p.add_argument("--out", type=Path, required=required, default=None, metavar="DIR", help="output folder")


def _n_cr_list(text: str) -> tuple[int, ...]:
    try:
        values = tuple(int(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"cannot parse {text!r}: expected a comma-separated list of integers") from None
    if not values or any(v < 2 or v > 400 for v in values):
        raise argparse.ArgumentTypeError(f"--n-cr values must lie in 2..400, got {text!r}")
    return values


def _add_plan_args(p: argparse.ArgumentParser) -> None:
    from uamlit.pipeline import PlanConfig

    d = PlanConfig()
    p.add_argument("--n-cr", type=_n_cr_list, default=None, metavar="LIST",
                   help="cruise interval counts to try, e.g. 20,40,60 (default: the paper's set in uamlit.params)")
    p.add_argument("--candidates", type=int, default=d.n_candidates, metavar="K",
                   help="candidate polygon sequences kept (default %(default)s)")
    p.add_argument("--seed", type=int, default=d.seed, metavar="N", help="seed of the randomized rounding")
    p.add_argument("--max-iter", type=int, default=None, metavar="N",
                   help="IPOPT iteration limit of one solve: the deterministic budget (default: "
                        f"{d.gcs_max_iterations} for GCS-OCP, {d.solver.max_iterations} for D-OCP)")
    p.add_argument("--max-solve-wall-s", type=float, default=d.solver.max_wall_time_s, metavar="S",
                   help="wall-time safety net of one IPOPT solve, s; a solve stopped by it is 'timeout' "
                        "(default %(default)s)")
    p.add_argument("--exhaustive", action="store_true",
                   help="the paper's Algorithm 1: every candidate at every N_cr (default: bound-driven, "
                        "stop once the flight is certified within --tolerance of the lower bound)")
    p.add_argument("--tolerance", type=float, default=100 * d.certificate_tolerance, metavar="PCT",
                   help="certificate tolerance of the bound-driven search, %% (default %(default)g)")
    p.add_argument("--polish-tol", type=float, default=None, metavar="TOL",
                   help="solve a verified flight that the bound-driven search finds more than 1 %% above "
                        "its certificate again to this IPOPT tolerance, e.g. 1e-6 (default: not done)")
    p.add_argument("--transcription", choices=("ours", "paper"), default=d.transcription,
                   help="'paper': forward Euler, one shared cruise step, equal node split, no verification "
                        "in the selection (the ablation of chapter 6; default %(default)s)")
    from uamlit.trajectory.ocp import OBJECTIVES

    p.add_argument("--objective", choices=OBJECTIVES, default=d.objective,
                   help="what the OCP minimises: time (the paper's), energy, or cost-index: t_F + C E "
                        "(default %(default)s)")
    p.add_argument("--cost-index", type=float, default=None, metavar="C",
                   help="the cost index C of --objective cost-index, s/MJ (seconds one MJ is worth)")
    p.add_argument("--wind", default="paper", metavar="WIND",
                   help="wind: 'paper' (the paper's constant wind, default), 'calm', 'synthetic-windy' (a "
                        "synthetic power-law profile), 'open-meteo' (the hour's profile at the origin from "
                        "Open-Meteo, needs --wind-date) or a JSON file {altitudes_m, east_ms, north_ms}")
    p.add_argument("--wind-date", default=None, metavar="YYYY-MM-DD", help="date of --wind open-meteo")
    p.add_argument("--wind-hour", type=int, default=12, metavar="H", help="hour (UTC) of --wind open-meteo")
    p.add_argument("--wind-url", default=None, metavar="URL",
                   help="Open-Meteo endpoint of --wind open-meteo (default: its Historical Forecast API)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="uamlit", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    plan = sub.add_parser("plan", help="plan one verified flight and write its files into --out")
    _add_scenario_args(plan)
    plan.add_argument("--method", choices=("gcs-ocp", "d-ocp", "bl1"), default="gcs-ocp", help="planning method")
    _add_plan_args(plan)
    _add_departure_arg(plan)
    plan.set_defaults(func=cmd_plan)

    regions = sub.add_parser("regions", help="IRIS regions and GCS candidates for one corridor")
    _add_scenario_args(regions)
    _add_plan_args(regions)
    regions.set_defaults(func=cmd_regions)

    for name, helptext in (("table3", "run BL1, D-OCP and GCS-OCP on every row of data/scenarios.csv (Dask)"),
                           ("batch", "run methods on every row of a scenario CSV")):
        b = sub.add_parser(name, help=helptext)
        if name == "batch":
            b.add_argument("scenarios", type=Path, help="CSV in the format of data/scenarios.csv")
        where = b.add_mutually_exclusive_group()
        where.add_argument("--workers", type=int, default=2, metavar="N", help="local Dask worker processes")
        where.add_argument("--scheduler", default=None, metavar="ADDRESS", help="existing Dask scheduler")
        from uamlit.batch import TABLE3_METHODS
        from uamlit.pipeline import METHODS

        b.add_argument("--methods", default=",".join(TABLE3_METHODS),
                       help="comma-separated methods of " + ", ".join(METHODS) + " (default %(default)s)")
        b.add_argument("--buildings", type=Path, default=None, metavar="PATH", help=BUILDINGS_HELP)
        b.add_argument("--out", type=Path, required=True, metavar="DIR")
        _add_departure_arg(b)
        b.add_argument("--cache-dir", type=Path, default=None, metavar="DIR",
                       help="result cache (default: DIR/cache)")
        b.add_argument("--force", action="store_true", help="recompute cached results")
        _add_plan_args(b)
        b.set_defaults(func=cmd_batch)

    best = sub.add_parser("best-altitude", help="plan one flight (or every flight of --scenarios) over a grid of "
                                                 "cruise altitudes (Dask) and report the altitude of least "
                                                 "objective, with the curve")
    _add_scenario_args(best, required=False)
    best.add_argument("--scenarios", type=Path, default=None, metavar="CSV",
                      help="the batch form: every distinct flight of a CSV in the format of data/scenarios.csv "
                           "(instead of --origin/--dest)")
    best.add_argument("--altitudes", type=_altitude_list, default=None, metavar="LIST",
                      help="cruise altitudes to try, m AMSL, e.g. 136,200,300 (default: from the lowest "
                           "permitted to where the corridor's obstacles vanish, plus 100 and 250 m above)")
    best.add_argument("--workers", type=int, default=2, metavar="N", help="local Dask worker processes")
    best.add_argument("--cache-dir", type=Path, default=None, metavar="DIR", help="result cache (default: DIR/cache)")
    _add_plan_args(best)
    best.set_defaults(func=cmd_best_altitude)

    atlas = sub.add_parser("atlas", help="plan every ordered pair of vertiports at every altitude with GCS-OCP "
                                         "(Dask; resumable) into a GeoParquet of routes and a summary")
    atlas.add_argument("--vertiports", type=Path, required=True, metavar="CSV",
                       help="vertiport file in the format of data/vertiports.csv")
    atlas.add_argument("--sites", default=None, metavar="IDS",
                       help="only these vertiports of the file, comma-separated ids, in the file's order "
                            "(default: all)")
    from uamlit.pipeline import GCS_OCP_MAX_ITERATIONS
    from uamlit.studies.atlas import DEFAULT_ALTITUDES_M, AtlasOptions

    atlas_altitudes = ",".join(f"{h:g}" for h in DEFAULT_ALTITUDES_M)
    atlas.add_argument("--altitudes", default=atlas_altitudes, metavar="LIST",
                       help=f"cruise altitudes, m AMSL (default {atlas_altitudes}, as the committed atlas; "
                            "data/vertiports.csv checks its sites at 136, 150, 200, 300 and 450)")
    atlas.add_argument("--out", type=Path, required=True, metavar="DIR",
                       help="output folder: routes.parquet, summary.csv, timings.csv and parts/ (a rerun "
                            "plans only the chunks missing from parts/)")
    from uamlit.trajectory.ocp import OBJECTIVES

    atlas.add_argument("--objective", choices=OBJECTIVES, default="time",
                       help="what the OCP minimises, as in plan (default %(default)s)")
    atlas.add_argument("--cost-index", type=float, default=None, metavar="C",
                       help="the cost index C of --objective cost-index, s/MJ")
    where = atlas.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=2, metavar="N", help="local Dask worker processes")
    where.add_argument("--scheduler", default=None, metavar="ADDRESS", help="existing Dask scheduler, tcp://host:port")
    atlas.add_argument("--chunk-size", type=int, default=8, metavar="N", help="flights per Dask task (default 8)")
    atlas.add_argument("--max-iter", type=int, default=None, metavar="N",
                       help="IPOPT iteration limit of every GCS-OCP solve (default: uamlit plan's, "
                            f"{GCS_OCP_MAX_ITERATIONS}, as the committed atlas was planned)")
    atlas.add_argument("--max-solves", type=int, default=AtlasOptions.max_solves, metavar="N",
                       help="the most OCP solves of one flight's search (default %(default)s, as the committed atlas)")
    atlas.add_argument("--polish-tol", type=float, default=None, metavar="TOL",
                       help="solve a verified flight more than 1 %% above its certificate again to this IPOPT "
                            "tolerance, e.g. 1e-6 (default: not done, as the committed atlas)")
    atlas.add_argument("--guard-always", action="store_true",
                       help="the heading guard on every solve (default: on demand, as uamlit plan and the "
                            "committed atlas)")
    atlas.add_argument("--buildings", type=Path, default=None, metavar="PATH", help=BUILDINGS_HELP)
    atlas.set_defaults(func=cmd_atlas)

    traffic = sub.add_parser("traffic", help="deconflict a schedule of flights over the atlas's routes and prove "
                                             "their separation as flown (Dask)")
    traffic.add_argument("schedule", type=Path, nargs="?", default=None, metavar="SCHEDULE.csv",
                         help="flight requests: flight_id, origin_id, dest_id, earliest_departure_utc, priority "
                              "(or --generate)")
    traffic.add_argument("--generate", action="store_true",
                         help="draw the schedule (gravity model over the atlas's flown pairs) instead of reading one")
    traffic.add_argument("--flights-per-hour", type=float, default=330.0, metavar="R",
                         help="with --generate: the demand, flights per hour (default 330)")
    traffic.add_argument("--hours", type=float, default=3.0, metavar="H", help="with --generate: hours (default 3)")
    traffic.add_argument("--seed", type=int, default=1, metavar="N", help="with --generate: the seed (default 1)")
    traffic.add_argument("--start", default="2026-06-01T12:00:00Z", metavar="UTC",
                         help="with --generate: the first hour, ISO 8601 with a time zone")
    traffic.add_argument("--out", type=Path, required=True, metavar="DIR",
                         help="output folder: flights.csv, tracks.csv, pairs.csv, summary.json, timings.json, "
                              "schedule.csv, traffic.czml, traffic_map.html")
    traffic.add_argument("--atlas", type=Path, default=None, metavar="DIR",
                         help="the atlas folder (routes.parquet; default: the committed data/results/atlas)")
    traffic.add_argument("--altitudes", default=None, metavar="LIST",
                         help="fly only the atlas's routes at these cruise altitudes, m AMSL, comma-separated "
                              "(default: every altitude of the atlas)")
    traffic.add_argument("--vertiports", type=Path, default=None, metavar="CSV",
                         help="vertiport file (default data/vertiports.csv)")
    traffic.add_argument("--max-delay", type=float, default=3600.0, metavar="S",
                         help="largest ground delay, s; a flight without a slot by then is not flown (default 3600)")
    traffic.add_argument("--swap", action="store_true",
                         help="after the pass in priority order, try each blocked pair of flights the other way "
                              "round and keep it when it arrives earlier in sum (slow on large schedules)")
    traffic.add_argument("--no-pictures", action="store_true", help="skip traffic.czml and traffic_map.html")
    traffic.add_argument("--capacity", default=None, metavar="RATES",
                         help="also write capacity.csv: median and p95 delay for these demands, flights per hour "
                              "(e.g. 100,200,300,400,500), each drawn over --capacity-hours with --seed")
    traffic.add_argument("--capacity-hours", type=float, default=1.0, metavar="H",
                         help="hours of each demand of --capacity (default 1)")
    traffic.add_argument("--sensitivity", nargs="?", const="run", default=None, metavar="RATE",
                         help="also write sensitivity.csv: the total delay with 0.1 NM and with 45 s pad slots, "
                              "beside NASA's figures, on the run's schedule or, with RATE, on a schedule of "
                              "RATE flights per hour over --capacity-hours (same seed)")
    where_t = traffic.add_mutually_exclusive_group()
    where_t.add_argument("--workers", type=int, default=2, metavar="N",
                         help="local Dask worker processes of the separation proof (default 2)")
    where_t.add_argument("--scheduler", default=None, metavar="ADDRESS", help="existing Dask scheduler, tcp://host:port")
    traffic.set_defaults(func=cmd_traffic)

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

    info = dsub.add_parser("info", help="which building file is in use, its vintage, and what the loader found")
    info.add_argument("--buildings", type=Path, default=None, metavar="PATH", help=BUILDINGS_HELP)
    info.set_defaults(func=cmd_data_info)

    book = sub.add_parser("book", help="execute the chapter notebooks with papermill and build the book",
                          description="Without scenario options: the committed book, in place (make book). "
                                      "With any: copies of the chapters executed and built in --out "
                                      "(default _out/books/<origin>-<dest>-<alt>/); notebooks/ is not touched.")
    _add_scenario_args(book, required=False)
    _add_departure_arg(book)
    book.add_argument("--chapters", default=None, metavar="LIST",
                      help="comma-separated chapters to execute, e.g. 01_data,02_iris (default: all)")
    book.add_argument("--no-html", action="store_true", help="only execute the notebooks")
    book.set_defaults(func=cmd_book)

    from uamlit.studies.results import DEFAULT_STUDIES, STUDIES

    res = sub.add_parser("results", help="recompute the committed result tables the chapters read "
                                         "(data/results/: Table III, the stages, chapter 4's and 7's studies)",
                         description="Each table is rewritten only when a result changed (run times aside).")
    res.add_argument("--studies", default=",".join(DEFAULT_STUDIES), metavar="LIST",
                     help="comma-separated studies of " + ", ".join(STUDIES) + " (default %(default)s)")
    res.add_argument("--protocols", action="store_true",
                     help="also GCS-OCP exhaustive and with the paper's transcription on every Table III row "
                          "(data/results/protocols.csv, read by chapter 6; about 30 minutes)")
    res.add_argument("--workers", type=int, default=2, metavar="N", help="local Dask worker processes")
    res.add_argument("--buildings", type=Path, default=None, metavar="PATH", help=BUILDINGS_HELP)
    res.add_argument("--out", type=Path, default=None, metavar="DIR",
                     help="write the tables here instead of the committed data/results/")
    res.set_defaults(func=cmd_results)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(_join_negative_values(sys.argv[1:] if argv is None else argv))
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


def _elevation(given: float | None, place) -> float:
    """An end point's elevation: the one given, else its place's, else 0 m."""
    if given is not None:
        return given
    return place.elev_m if place.elev_m is not None else 0.0


def _scenario_from_args(args: argparse.Namespace):
    from uamlit.data.places import resolve_point
    from uamlit.data.scenarios import Scenario

    dest = args.dest or resolve_point("jfk")
    return Scenario(
        origin_lat=args.origin.lat, origin_lon=args.origin.lon, altitude_m=args.altitude,
        origin_elev_m=_elevation(args.origin_elev, args.origin), dest_lat=dest.lat, dest_lon=dest.lon,
        dest_elev_m=_elevation(args.dest_elev, dest),
    )


def _params_from_args(args: argparse.Namespace):
    from dataclasses import replace

    from uamlit.params import Params

    p = Params()
    return replace(p, corridor=replace(p.corridor, half_width_m=args.half_width))


def _progress(msg: str) -> None:
    print(f"[uamlit] {msg}", file=sys.stderr, flush=True)


def _altitude_list(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"cannot parse {text!r}: expected comma-separated altitudes in m") from None
    if not values:
        raise argparse.ArgumentTypeError("--altitudes needs at least one altitude")
    return values


def _polish_tol(value: float | None) -> float | None:
    """``--polish-tol`` of ``plan`` and ``atlas``, checked (one line, exit 2)."""
    if value is not None and not 0 < value < 1:
        raise CliError(f"--polish-tol must lie between 0 and 1, got {value:g}")
    return value


def _config_from_args(args: argparse.Namespace):
    from dataclasses import replace

    from uamlit.pipeline import PLAN_SOLVER, PlanConfig

    if getattr(args, "candidates", 1) < 1:
        raise CliError("--candidates must be at least 1")
    if args.max_iter is not None and not args.max_iter >= 1:
        raise CliError(f"--max-iter must be at least 1, got {args.max_iter}")
    if not args.max_solve_wall_s > 0:
        raise CliError(f"--max-solve-wall-s must be positive, got {args.max_solve_wall_s:g}")
    if not 0 < args.tolerance < 100:
        raise CliError(f"--tolerance must be between 0 and 100 %, got {args.tolerance:g}")
    if args.cost_index is not None and args.objective != "cost-index":
        raise CliError(f"--cost-index needs --objective cost-index (got --objective {args.objective})")
    if args.objective == "cost-index" and args.cost_index is None:
        raise CliError("--objective cost-index needs --cost-index C (s/MJ)")
    cost_index = 0.0 if args.cost_index is None else args.cost_index
    polish = _polish_tol(getattr(args, "polish_tol", None))
    if not (cost_index >= 0 and cost_index < float("inf")):
        raise CliError(f"--cost-index must be a finite number >= 0 s/MJ, got {cost_index:g}")
    params = _params_from_args(args) if hasattr(args, "half_width") else PlanConfig().params
    solver = replace(PLAN_SOLVER, max_wall_time_s=args.max_solve_wall_s)
    budgets = {}   # --max-iter: every method's budget; without it each keeps its default
    if args.max_iter is not None:
        solver = replace(solver, max_iterations=args.max_iter)
        budgets = {"gcs_max_iterations": args.max_iter}
    return PlanConfig(params=params, objective=args.objective, cost_index_s_per_mj=cost_index,
                      wind_profile=_wind_from_args(args), n_cruise=args.n_cr, n_candidates=args.candidates, seed=args.seed,
                      solver=solver, **budgets,
                      search="exhaustive" if args.exhaustive else "bound-driven",
                      certificate_tolerance=args.tolerance / 100.0, transcription=args.transcription,
                      polish_tol=polish)


def _wind_from_args(args: argparse.Namespace):
    """The wind profile of ``--wind`` (None: the paper's constant wind)."""
    from uamlit.data import wind_profile as wp
    from uamlit.data.wind import WindDataError

    name = args.wind
    if name == "paper":
        return None
    if name == "calm":
        return wp.calm()
    if name == "synthetic-windy":
        return wp.synthetic_windy()
    if name == "open-meteo":
        if args.wind_date is None:
            raise CliError("--wind open-meteo needs --wind-date YYYY-MM-DD")
        origin = getattr(args, "origin", None)
        if origin is None:
            raise CliError("--wind open-meteo needs --origin (the profile is taken there)")
        kw = {"base_url": args.wind_url} if args.wind_url else {}
        try:
            query = wp.ProfileQuery(origin.lat, origin.lon, args.wind_date, args.wind_hour, **kw)
            return wp.fetch_openmeteo_profile(query)
        except WindDataError as exc:
            raise CliError(str(exc), EXIT_EXTERNAL) from None
    path = Path(name)
    if not path.is_file():
        raise CliError(f"--wind {name!r} is not paper, calm, synthetic-windy, open-meteo or a JSON file")
    try:
        d = json.loads(path.read_text())
        return wp.TabulatedWind(d["altitudes_m"], d["east_ms"], d["north_ms"], source=str(d.get("source", path.name)))
    except (json.JSONDecodeError, KeyError, TypeError, ValueError, UnicodeDecodeError) as exc:
        raise CliError(f"wind profile {path} is not a JSON object with altitudes_m, east_ms and north_ms: "
                       f"{exc}") from None


EXIT_FOR_STATUS = {"ok": EXIT_OK, "dnc": EXIT_DNC, "timeout": EXIT_TIMEOUT, "failed_verification": EXIT_VERIFY}


def cmd_plan(args: argparse.Namespace) -> int:
    from uamlit.data.buildings import load_buildings
    from uamlit.report.outputs import write_plan
    from uamlit.pipeline import plan

    scenario = _scenario_from_args(args)
    config = _config_from_args(args)
    config.params.limits.check_altitude(scenario.altitude_m)
    scenario.validate()
    _progress("loading buildings")
    data = load_buildings(args.buildings)
    result = plan(scenario, data, args.method, config, progress=_progress)
    write_plan(result, args.out, departure=args.departure)
    summary = result.summary()
    summary.pop("solves", None)
    _progress(f"{args.method}: {result.status}, flight time "
              f"{'%.1f s' % result.flight_time_s if result.flight_time_s is not None else '-'} -> {args.out}")
    print(json.dumps(summary, indent=2))
    return EXIT_FOR_STATUS[result.status]


def cmd_regions(args: argparse.Namespace) -> int:
    from uamlit.data.buildings import load_buildings
    from uamlit.io import atomic_write_text, staged_dir
    from uamlit.pipeline import plan_regions
    from uamlit.report.outputs import candidates_geojson, obstacles_geojson, regions_geojson

    scenario = _scenario_from_args(args)
    config = _config_from_args(args)
    config.params.limits.check_altitude(scenario.altitude_m)
    scenario.validate()
    result = plan_regions(scenario, load_buildings(args.buildings), config, _progress)
    summary = result.summary()
    with staged_dir(args.out) as tmp:
        atomic_write_text(tmp / "obstacles.geojson", obstacles_geojson(result.prepared.obstacles))
        atomic_write_text(tmp / "regions.geojson", regions_geojson(result.decomposition))
        atomic_write_text(tmp / "candidates.geojson", candidates_geojson(result.gcs))
        atomic_write_text(tmp / "summary.json", json.dumps(summary, indent=2))
    print(json.dumps(summary, indent=2))
    return EXIT_OK


def cmd_batch(args: argparse.Namespace) -> int:
    from uamlit.batch import BatchOptions, run_batch, write_table
    from uamlit.data.buildings import resolve_buildings_path
    from uamlit.data.scenarios import SCENARIOS_CSV, load_scenarios

    scenarios = load_scenarios(getattr(args, "scenarios", None) or SCENARIOS_CSV)
    for s in scenarios:
        s.validate()
    path = resolve_buildings_path(args.buildings)
    config = _config_from_args(args)
    methods = tuple(m.strip() for m in args.methods.split(",") if m.strip())
    opts = BatchOptions(methods=methods, workers=args.workers, scheduler=args.scheduler,
                        cache_dir=args.cache_dir or args.out / "cache", force=args.force)
    if opts.workers < 1:
        raise CliError("--workers must be at least 1")
    t0 = time.perf_counter()
    df = run_batch(scenarios, path, opts, config, progress=_progress)
    df = _with_times(df, args.departure)
    csv, pq = write_table(df, args.out)
    _progress(f"{len(df)} results in {time.perf_counter() - t0:.1f} s -> {csv}, {pq}")
    counts = df["status"].value_counts().to_dict()
    print(json.dumps({"rows": len(df), "status": counts, "csv": str(csv), "parquet": str(pq)}, indent=2))
    return EXIT_OK


def cmd_best_altitude(args: argparse.Namespace) -> int:
    from uamlit.batch import BatchOptions
    from uamlit.data.buildings import load_buildings, resolve_buildings_path
    from uamlit.data.scenarios import load_scenarios
    from uamlit.io import atomic_write_text, json_safe, staged_dir
    from uamlit.studies.altitude import best_altitudes

    if (args.origin is None) == (args.scenarios is None) or args.out is None:
        raise CliError("best-altitude needs --out and either --origin or --scenarios")
    if args.workers < 1:
        raise CliError("--workers must be at least 1")
    config = _config_from_args(args)
    for h in args.altitudes or ():
        config.params.limits.check_altitude(h)
    lowest = config.params.limits.min_altitude_m
    if args.scenarios is not None:
        flights = load_scenarios(args.scenarios)
    else:
        flights = [_scenario_from_args(argparse.Namespace(**{**vars(args), "altitude": lowest}))]
    for f in flights:
        f.validate()
    path = resolve_buildings_path(args.buildings)
    opts = BatchOptions(workers=args.workers, cache_dir=args.cache_dir or args.out / "cache")
    curves, best = best_altitudes(flights, path, load_buildings(path), args.altitudes, config, opts, _progress)
    cols = [c for c in ("flight", "origin", "altitude_m", "status", "status_reason", "flight_time_s", "energy_MJ",
                        "n_obstacles", "lower_bound_s", "runtime_s") if c in curves.columns]
    if args.scenarios is None and "error" in best.columns and best["error"].notna().all():
        raise CliError(f"{best['error'].iloc[0]} (statuses: {', '.join(map(str, curves['status']))})", EXIT_VERIFY)
    summary = {"objective": config.objective, "cost_index_s_per_mj": config.cost_index_s_per_mj, "wind": args.wind,
               "flights": json_safe(best.to_dict(orient="records")),
               "curve": json_safe(curves[cols].to_dict(orient="records"))}
    if args.scenarios is None:
        summary.update({k: json_safe(best.iloc[0].get(k)) for k in ("best_altitude_m", "flight_time_s", "energy_MJ",
                                                                      "objective_value")})
    with staged_dir(args.out) as tmp:
        atomic_write_text(tmp / "altitudes.csv", curves[cols].to_csv(index=False))
        atomic_write_text(tmp / "best.csv", best.to_csv(index=False))
        atomic_write_text(tmp / "summary.json", json.dumps(summary, indent=2))
    print(json.dumps({k: v for k, v in summary.items() if k != "curve"}, indent=2))
    return EXIT_OK


def cmd_atlas(args: argparse.Namespace) -> int:
    """``uamlit atlas``: every input is checked (one line, exit 2) before a worker starts or a file is written."""
    from uamlit.data.buildings import resolve_buildings_path
    from uamlit.data.vertiports import load_vertiports
    from uamlit.studies.atlas import AtlasIncomplete, AtlasOptions, run_atlas

    if not args.vertiports.is_file():
        raise CliError(f"--vertiports {args.vertiports}: no such file")
    try:
        altitudes = _altitude_list(args.altitudes)
    except argparse.ArgumentTypeError as exc:
        raise CliError(f"--altitudes: {exc}") from None
    if args.cost_index is not None and args.objective != "cost-index":
        raise CliError(f"--cost-index needs --objective cost-index (got --objective {args.objective})")
    if args.objective == "cost-index" and args.cost_index is None:
        raise CliError("--objective cost-index needs --cost-index C (s/MJ)")
    if args.workers < 1:
        raise CliError("--workers must be at least 1")
    if args.chunk_size < 1:
        raise CliError("--chunk-size must be at least 1")
    if args.max_iter is not None and args.max_iter < 1:
        raise CliError(f"--max-iter must be at least 1, got {args.max_iter}")
    if args.max_solves < 1:
        raise CliError(f"--max-solves must be at least 1, got {args.max_solves}")
    opts = AtlasOptions(altitudes_m=altitudes, objective=args.objective, max_iterations=args.max_iter,
                        cost_index_s_per_mj=0.0 if args.cost_index is None else args.cost_index,
                        chunk_size=args.chunk_size, workers=args.workers, scheduler=args.scheduler,
                        guard_on_demand=not args.guard_always, max_solves=args.max_solves,
                        polish_tol=_polish_tol(args.polish_tol))
    sites = load_vertiports(args.vertiports)
    if args.sites is not None:
        wanted = [x.strip() for x in args.sites.split(",") if x.strip()]
        unknown = sorted(set(wanted) - {v.id for v in sites})
        if unknown:
            raise CliError(f"--sites: {', '.join(unknown)} not in {args.vertiports}")
        sites = tuple(v for v in sites if v.id in set(wanted))
    if len(sites) < 2:
        raise CliError(f"--vertiports {args.vertiports}: the atlas needs at least 2 vertiports, the file has {len(sites)}")
    path = resolve_buildings_path(args.buildings)
    try:
        res = run_atlas(sites, path, opts, args.out, progress=_progress)
    except AtlasIncomplete as exc:
        raise CliError(str(exc), EXIT_EXTERNAL) from None
    t = res.timings["runtime_s"].astype(float)
    _progress(f"{res.n_tasks} flights ({len(res.planned_chunks)} chunks planned, {len(res.skipped_chunks)} "
              f"skipped) in {res.wall_s:.1f} s -> {args.out}")
    print(json.dumps({"flights": res.n_tasks, "chunks": res.n_chunks, "planned_chunks": len(res.planned_chunks),
                      "skipped_chunks": len(res.skipped_chunks), "wall_s": round(res.wall_s, 1),
                      "runtime_median_s": round(float(t.median()), 2), "runtime_p95_s": round(float(t.quantile(0.95)), 2),
                      "status": res.routes["status"].value_counts().to_dict(),
                      "routes": str(args.out / "routes.parquet"), "summary": str(args.out / "summary.csv")}, indent=2))
    return EXIT_OK


def cmd_traffic(args: argparse.Namespace) -> int:
    """``uamlit traffic``: the inputs are checked (one line, exit 2) before anything is planned or written."""
    from uamlit.data.vertiports import DEFAULT_VERTIPORTS, load_vertiports
    from uamlit.studies.atlas import ATLAS_SUBDIR
    from uamlit.studies.results import results_dir
    from uamlit.traffic.demand import DemandOptions, ScheduleError, generate_schedule, read_schedule
    from uamlit.traffic.resolve import ResolveOptions
    from uamlit.traffic.routes import RouteLibrary, route_library
    from uamlit.traffic.run import TrafficOptions, flights_frame, run_traffic

    if (args.schedule is None) == (not args.generate):
        raise CliError("give a SCHEDULE.csv or --generate (one of them)")
    if args.workers < 0:
        raise CliError("--workers must be at least 0")
    vpath = args.vertiports or DEFAULT_VERTIPORTS
    atlas_dir = args.atlas or results_dir(None) / ATLAS_SUBDIR
    if not Path(vpath).is_file():
        raise CliError(f"--vertiports {vpath}: no such file")
    sites = load_vertiports(vpath)
    altitudes = None
    if args.altitudes is not None:
        try:
            altitudes = _altitude_list(args.altitudes)
        except argparse.ArgumentTypeError as exc:
            raise CliError(f"--altitudes: {exc}") from None
    try:
        library = route_library(atlas_dir)
    except (FileNotFoundError, ValueError) as exc:
        raise CliError(f"--atlas {atlas_dir}: {exc}") from None
    if altitudes is not None:
        wanted = set(altitudes)
        missing = sorted(wanted - {r.altitude_m for r in library.routes.values()})
        if missing:
            raise CliError(f"--altitudes: the atlas {atlas_dir} flies no route at "
                           f"{', '.join(f'{h:g}' for h in missing)} m")
        library = RouteLibrary({k: r for k, r in library.routes.items() if r.altitude_m in wanted})
    unknown = sorted(set(library.sites) - {v.id for v in sites})
    if unknown:
        raise CliError(f"the atlas flies vertiports not in {vpath}: {', '.join(unknown)}")
    try:
        if args.generate:
            demand = DemandOptions(flights_per_hour=args.flights_per_hour, hours=args.hours, seed=args.seed,
                                   start_utc=args.start)
            requests = generate_schedule(sites, library.pairs(), demand)
        else:
            requests = read_schedule(args.schedule, sites)
    except (ScheduleError, ValueError) as exc:
        raise CliError(str(exc).splitlines()[0]) from None
    flyable = set(library.pairs())
    for r in requests:
        if (r.origin_id, r.dest_id) not in flyable:
            raise CliError(f"flight {r.flight_id}: the atlas has no flown route from {r.origin_id} to {r.dest_id}")
    try:
        opts = TrafficOptions(resolve=ResolveOptions(max_delay_s=args.max_delay, swap_blocked=args.swap),
                              pictures=not args.no_pictures,
                              workers=args.workers, scheduler=args.scheduler)
    except ValueError as exc:
        raise CliError(str(exc)) from None
    rates = None
    if args.capacity is not None:
        try:
            rates = [float(x) for x in args.capacity.split(",") if x.strip()]
        except ValueError:
            raise CliError(f"--capacity {args.capacity!r}: not a comma-separated list of numbers") from None
        if not rates or any(not (r > 0) for r in rates):
            raise CliError(f"--capacity {args.capacity!r}: the demands must be numbers > 0")
    from uamlit.io import staged_dir
    from uamlit.traffic.run import (capacity_schedules, capacity_table, gather_study_points, rule_variants,
                                    sensitivity_table, study_row, submit_study_points, traffic_client)

    schedules = [] if rates is None else capacity_schedules(sites, library, rates, args.capacity_hours, args.seed,
                                                            args.start)
    sens_requests = requests
    if args.sensitivity not in (None, "run"):
        try:
            sens_rate = float(args.sensitivity)
        except ValueError:
            raise CliError(f"--sensitivity {args.sensitivity!r}: not a number of flights per hour") from None
        if not sens_rate > 0:
            raise CliError(f"--sensitivity {args.sensitivity!r}: the demand must be > 0")
        sens_requests = capacity_schedules(sites, library, [sens_rate], args.capacity_hours, args.seed, args.start)[0]
    variants = [] if args.sensitivity is None else [(n, v) for n, v in rule_variants(opts.resolve).items()
                                                    if n != "baseline" or sens_requests is not requests]
    with traffic_client(opts) as client:
        # the studies (independent schedules) start on the workers while this process deconflicts the run
        if rates is not None:
            _progress(f"capacity curve at {', '.join(f'{r:g}' for r in rates)} flights per hour (on the workers)")
        if variants:
            _progress(f"{'the same schedule' if sens_requests is requests else f'{len(sens_requests)} flights'} "
                      "with 0.1 NM and with 45 s pad slots (on the workers)")
        pending = submit_study_points([(r, opts.resolve) for r in schedules]
                                      + [(sens_requests, v) for _, v in variants], library, sites, client)
        run = run_traffic(requests, library, sites, args.out, opts, progress=_progress, client=client)
        rows = gather_study_points(pending) if schedules or variants else []
    if schedules or variants:
        with staged_dir(args.out) as tmp:
            if schedules:
                capacity_table(rates, rows[:len(schedules)]).to_csv(tmp / "capacity.csv", index=False)
            if variants:
                named = dict(zip([n for n, _ in variants], rows[len(schedules):]))
                if "baseline" not in named:             # the run's own schedule: its own row
                    named["baseline"] = study_row(flights_frame(run.resolution), run.separation)
                sensitivity_table(named).to_csv(tmp / "sensitivity.csv", index=False)
    s = run.summary
    _progress(f"{s['flights_flown']} of {s['flights_requested']} flights flown, median delay {s['delay_median_s']} s, "
              f"{s['losses_of_separation']} losses of separation -> {args.out}")
    print(json.dumps({k: v for k, v in s.items() if k != "options"}, indent=2))
    return EXIT_OK if s["losses_of_separation"] == 0 else EXIT_EXTERNAL


def _with_times(df, departure):
    """The results table with each flight's departure and arrival (UTC) after ``flight_time_s``."""
    import pandas as pd

    from uamlit.report.exports import iso_utc

    out = df.copy()
    at = list(out.columns).index("flight_time_s") + 1 if "flight_time_s" in out.columns else len(out.columns)
    arrival = [iso_utc(departure + pd.Timedelta(seconds=float(t))) if pd.notna(t) else None
               for t in out.get("flight_time_s", pd.Series([None] * len(out)))]
    out.insert(at, "departure_utc", iso_utc(departure))
    out.insert(at + 1, "arrival_utc", arrival)
    return out


def cmd_data_info(args: argparse.Namespace) -> int:
    from uamlit.data.buildings import buildings_choice, load_buildings

    data = load_buildings(args.buildings)
    print(f"building file: {data.path} ({buildings_choice(args.buildings)})")
    print(f"vintage: {data.vintage}")
    print(data.report())
    return EXIT_OK


def cmd_download(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from uamlit.data import download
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
    from dataclasses import replace

    from uamlit.book import BookOptions, build_book
    from uamlit.data.buildings import BUILDINGS_ENV, load_buildings, resolve_buildings_path
    from uamlit.report.exports import iso_utc
    from uamlit.pipeline import prepare

    # The chapters run in their own folder: hand them the building file as an absolute path.
    buildings = resolve_buildings_path(args.buildings).resolve()
    if args.buildings is None and os.environ.get(BUILDINGS_ENV):
        os.environ[BUILDINGS_ENV] = str(buildings)
    opts = BookOptions()
    if any(v is not None for v in (args.origin, args.origin_elev, args.dest, args.dest_elev, args.altitude)):
        # a scenario option: the flight as `uamlit plan` reads it, the book's own flight filling the gaps
        from uamlit.data.places import Place

        args.origin = args.origin or Place(*opts.origin, opts.origin_elev_m)
        args.dest = args.dest or Place(*opts.dest, opts.dest_elev_m)
        args.altitude = opts.altitude_m if args.altitude is None else args.altitude
        s = _scenario_from_args(args)
        opts = replace(opts, origin=(s.origin_lat, s.origin_lon), origin_elev_m=s.origin_elev_m,
                       dest=(s.dest_lat, s.dest_lon), dest_elev_m=s.dest_elev_m, altitude_m=s.altitude_m)
    opts = replace(opts, half_width_m=args.half_width, departure=iso_utc(args.departure),
                   buildings=str(buildings) if args.buildings is not None else None)
    # the whole input is checked before any chapter runs, with the one-line errors of `uamlit plan`
    params = _params_from_args(args)
    _progress("checking the scenario")
    prepare(opts.scenario(), load_buildings(buildings), params)
    chapters = tuple(c.strip() for c in args.chapters.split(",") if c.strip()) if args.chapters else None
    out = build_book(opts, html=not args.no_html, progress=_progress,
                     out_dir=args.out, **({"chapters": chapters} if chapters else {}))
    if out is not None:
        _progress(f"book written under {out}")
    return EXIT_OK


def cmd_results(args: argparse.Namespace) -> int:
    from uamlit.data.buildings import resolve_buildings_path
    from uamlit.studies.results import run_results

    studies = [x.strip() for x in args.studies.split(",") if x.strip()]
    if args.protocols and "protocols" not in studies:
        studies.append("protocols")
    if args.workers < 1:
        raise CliError("--workers must be at least 1")
    buildings = resolve_buildings_path(args.buildings)
    t0 = time.perf_counter()
    paths = run_results(buildings, studies, _progress, args.workers, args.out)
    _progress(f"{len(paths)} tables in {time.perf_counter() - t0:.0f} s")
    return EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
