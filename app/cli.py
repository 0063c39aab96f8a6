"""The ``propwatch`` command. Exit codes: 0 ok, 1 unusable log or input, 2 usage error."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from datetime import UTC, datetime

from app.cli_backup import add_backup_commands
from app.cli_service import UsageError, add_service_commands
from app.errors import AnalysisError, PropwatchError, SimulationError

EXIT_OK, EXIT_UNUSABLE, EXIT_USAGE = 0, 1, 2


def _inspect(args: argparse.Namespace) -> int:
    from app.inspect import format_text, inspect_log

    report = inspect_log(args.log)
    if args.json:
        import json  # here: a tenth of what starting the command imports besides numpy

        print(json.dumps(report, indent=2, allow_nan=False))
    else:
        print(format_text(report))
    return EXIT_OK


def _analyze(args: argparse.Namespace) -> int:
    from app.analysis.render import write_pngs
    from app.analyze import analysis_report, format_text, load_baseline, score_flight

    baseline = load_baseline(args.baseline, args.mode)
    outcomes = [score_flight(path, baseline) for path in args.flights]
    if args.png_dir is not None:
        try:
            for outcome in outcomes:
                if outcome.result is not None:
                    write_pngs(outcome.result, baseline, args.png_dir)
        except OSError as err:
            raise AnalysisError(f"cannot write PNGs into {args.png_dir}: {err.strerror}") from None
    report = analysis_report(baseline, outcomes)
    if args.json:
        import json

        print(json.dumps(report, indent=2, allow_nan=False))
    else:
        print(format_text(report, [o.reason for o in outcomes]))
    return EXIT_OK


def _add_analyze(commands: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    analyze = commands.add_parser(
        "analyze", help="score flights against a healthy baseline (no database needed)",
        description="Build a baseline from healthy flights of one airframe and score every FLIGHT against "
        "it. An unreadable FLIGHT is reported and the others still scored; an unusable baseline exits 1.",
    )
    analyze.add_argument("flights", nargs="+", metavar="FLIGHT", help="a log to score")
    analyze.add_argument("--baseline", action="append", required=True, metavar="LOG",
                         help="a healthy flight of the same airframe (repeat for more)")
    analyze.add_argument("--mode", choices=("paper", "baseline"), default=None,
                         help="paper: normalize each window by its own min and max (eq 6); baseline: by the "
                         "baseline's robust range (the engine's default)")
    analyze.add_argument("--json", action="store_true", help="print the JSON document of DESIGN.md")
    analyze.add_argument("--png-dir", default=None, metavar="DIR",
                         help="write the <flight>_<axis>.png snowflakes of every scored flight")
    analyze.set_defaults(run=_analyze)


IMBALANCE_HELP = (
    "extra static imbalance on the damaged rotor in g*mm (gram-millimetres, the unit propeller balancers "
    "use: a 0.05 g chip at a 120 mm tip is 6 g*mm; new props carry 0.1-0.4); default 0, healthy. With "
    "--model paper any value > 0 selects the paper's fault parameters"
)


def _utc(text: str) -> datetime:
    """An ISO date or date-time; without a zone it is UTC."""
    try:
        when = datetime.fromisoformat(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an ISO date or date-time: {text!r}") from None
    return when.replace(tzinfo=UTC) if when.tzinfo is None else when.astimezone(UTC)


def _simulate(args: argparse.Namespace) -> int:
    from app.sim.simulator import DEFAULT_START, FlightOptions, simulate_flight

    options = FlightOptions(
        duration_s=args.duration, seed=args.seed, imbalance_gmm=args.imbalance, rotor=args.rotor,
        model=args.model, frame=args.frame, airframe=args.airframe, imu_rate_hz=args.imu_rate,
        batch=args.batch, raw_imu=args.raw_imu, start_utc=args.start or DEFAULT_START,
        altitude_m=args.altitude, hover_mode=args.hover_mode, translate=args.translate, wind_mps=args.wind,
        mass_kg=args.mass, kf=args.kf, sample_rate_hz=args.sample_rate,
    )
    try:
        summary = simulate_flight(args.out, options)
    except OSError as err:
        raise SimulationError(f"cannot write {args.out}: {err.strerror}") from None
    print(summary.line())
    return EXIT_OK


def _simulate_fleet(args: argparse.Namespace) -> int:
    from app.sim.fleet import simulate_fleet
    from app.sim.simulator import DEFAULT_START

    try:
        summary = simulate_fleet(args.directory, args.airframes, args.flights, args.seed,
                                 duration_s=args.duration, imu_rate_hz=args.imu_rate, batch=args.batch,
                                 start_utc=args.start or DEFAULT_START)
    except OSError as err:
        raise SimulationError(f"cannot write into {args.directory}: {err.strerror}") from None
    print(summary.line())
    return EXIT_OK


def _add_simulate(commands: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    sim = commands.add_parser(
        "simulate", help="write the DataFlash log of a simulated flight",
        description="Simulate an ArduCopter 4.3 flight (take-off, hover, landing) with healthy or damaged "
        "propellers and write the .bin log the autopilot would. See docs/method.md, 'Simulation'.",
    )
    sim.add_argument("out", metavar="OUT.bin", help="the log to write")
    sim.add_argument("--imbalance", type=float, default=0.0, metavar="G_MM", help=IMBALANCE_HELP)
    sim.add_argument("--rotor", type=int, default=1, metavar="K", help="damaged motor (ArduPilot's number)")
    sim.add_argument("--seed", type=int, default=0, metavar="N", help="the flight's random seed (0)")
    sim.add_argument("--duration", type=float, default=120.0, metavar="S", help="log length in seconds (120)")
    sim.add_argument("--model", choices=("physical", "paper"), default="physical",
                     help="physical: rotating imbalance force seen through ArduPilot's IMU chain; paper: the "
                     "paper's eq 17 noise model (Table 1 quad), which has no rotor frequency")
    sim.add_argument("--frame", choices=("quad", "hexa", "octo"), default="quad", help="X frame (quad)")
    sim.add_argument("--airframe", type=int, default=1, metavar="N",
                     help="which simulated airframe flies: its board serial, SYSID and props (1)")
    sim.add_argument("--imu-rate", type=int, choices=(25, 50, 100, 200, 400), default=400,
                     help="IMU message rate in Hz (400: LOG_BITMASK IMU_FAST; 25 without it)")
    sim.add_argument("--batch", action="store_true",
                     help="also log the batch sampler (ISBH/ISBD): 1024 raw pre-filter samples per batch")
    sim.add_argument("--raw-imu", action="store_true", help="also log every raw sample as ACC/GYR (large)")
    sim.add_argument("--sample-rate", type=float, default=2000.0, metavar="HZ",
                     help="accelerometer backend sample rate, 1000-8000 (2000)")
    sim.add_argument("--start", type=_utc, default=None, metavar="ISO",
                     help="UTC date-time of the log's start (2024-06-03T09:00)")
    sim.add_argument("--altitude", type=float, default=8.0, metavar="M", help="hover height in metres (8)")
    sim.add_argument("--hover-mode", choices=("loiter", "poshold"), default="loiter", help="the hover's mode")
    sim.add_argument("--translate", action="store_true", help="fly a 20 m leg and hover a second time")
    sim.add_argument("--wind", type=float, default=2.0, metavar="M/S", help="mean wind speed (2)")
    sim.add_argument("--mass", type=float, default=None, metavar="KG", help="take-off mass (frame default)")
    sim.add_argument("--kf", type=float, default=None, metavar="N/(rad/s)^2",
                     help="propeller thrust coefficient K_f of eq 1 (frame default); with --mass it sets the "
                     "hover rotor speed sqrt(m g / (rotors K_f))")
    sim.set_defaults(run=_simulate)

    fleet = commands.add_parser(
        "simulate-fleet", help="write logs of a simulated fleet and their labels (truth.json)",
        description="Several airframes flown over weeks: one stays healthy, one chips a propeller that gets "
        "worse, one gets new props. Every flight's label is in DIR/truth.json.",
    )
    fleet.add_argument("directory", metavar="DIR", help="where to write the logs (created if missing)")
    fleet.add_argument("--airframes", type=int, required=True, metavar="N", help="how many (1-255)")
    fleet.add_argument("--flights", type=int, required=True, metavar="M", help="flights per airframe")
    fleet.add_argument("--seed", type=int, default=0, metavar="S", help="the fleet's random seed (0)")
    fleet.add_argument("--duration", type=float, default=90.0, metavar="S", help="typical log length (90)")
    fleet.add_argument("--imu-rate", type=int, choices=(25, 50, 100, 200, 400), default=400)
    fleet.add_argument("--batch", action="store_true", help="also log the batch sampler (ISBH/ISBD)")
    fleet.add_argument("--start", type=_utc, default=None, metavar="ISO", help="date of the first flights")
    fleet.set_defaults(run=_simulate_fleet)


def _upload(args: argparse.Namespace) -> int:
    from app.client import parse_fail_on, upload

    token = args.token or os.environ.get("PROPWATCH_TOKEN")
    if not token:
        raise UsageError("give an API token with --token or PROPWATCH_TOKEN")
    url = args.url or os.environ.get("PROPWATCH_URL")
    if not url:
        raise UsageError("give the server with --url or PROPWATCH_URL")
    try:
        fail_on = parse_fail_on(args.fail_on)
    except ValueError as err:
        raise UsageError(str(err)) from None
    if args.retries < 0:
        raise UsageError("--retries takes 0 or more")
    return upload(files=args.files, url=url, token=token, airframe=args.airframe, wait=args.wait,
                  fail_on=fail_on, timeout_s=args.timeout, quiet=args.quiet, as_json=args.json,
                  retries=args.retries)


def _add_upload(commands: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    up = commands.add_parser(
        "upload", help="upload logs to a propwatch server (for scripts and CI)",
        description="Upload each FILE over the REST API; with --wait, wait for its verdict. Exit codes, the "
        "first that applies: 1 a file or the server refused, an analysis failed or the server could not "
        "be reached; 3 a verdict matched --fail-on suspect or fault; 4 a flight could not be judged "
        "(unknown) and --fail-on names unknown; 0 otherwise; 2 a usage error.",
    )
    up.add_argument("files", nargs="+", metavar="FILE", help="a flight log")
    up.add_argument("--url", default=None, help="the server, e.g. http://127.0.0.1:8000 (or PROPWATCH_URL)")
    up.add_argument("--token", default=None, help="an API token of a maintainer (or PROPWATCH_TOKEN)")
    up.add_argument("--airframe", default=None, metavar="NAME",
                    help="the airframe, when the log names no board")
    up.add_argument("--wait", action="store_true", help="wait until every file is analysed")
    up.add_argument("--fail-on", default=None, metavar="LEVELS",
                    help="comma-separated: suspect or fault exits 3 when a verdict is that bad or worse; "
                    "unknown exits 4 when a flight cannot be judged (implies --wait)")
    up.add_argument("--timeout", type=float, default=900.0, metavar="S", help="longest wait per file (900)")
    up.add_argument("--quiet", action="store_true", help="no progress bars (drawn only on a terminal)")
    up.add_argument("--json", action="store_true", help="one JSON object per file on stdout (JSON Lines)")
    up.add_argument("--retries", type=int, default=4, metavar="N",
                    help="tries again after a lost connection or a 502/503/504, waiting 1, 2, 4 ... s (4)")
    up.set_defaults(run=_upload)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="propwatch", description="Find damaged propellers from multirotor flight logs."
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    inspect = commands.add_parser("inspect", help="show what is in a log (no database needed)")
    inspect.add_argument("log", metavar="LOG", help="a .bin, .log, .tlog, .ulg or IMU .csv file")
    inspect.add_argument("--json", action="store_true", help="print the JSON document of DESIGN.md")
    inspect.set_defaults(run=_inspect)
    _add_analyze(commands)
    _add_simulate(commands)
    add_service_commands(commands)
    add_backup_commands(commands)
    _add_upload(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        code: int = args.run(args)
    except PropwatchError as err:
        print(f"propwatch: {err}", file=sys.stderr)
        return EXIT_UNUSABLE
    except UsageError as err:
        print(f"propwatch: {err}", file=sys.stderr)
        return EXIT_USAGE
    return code


if __name__ == "__main__":
    sys.exit(main())
