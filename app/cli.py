"""The ``propwatch`` command. Exit codes: 0 ok, 1 unusable log or input, 2 usage error."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

from app.errors import PropwatchError

EXIT_OK, EXIT_UNUSABLE, EXIT_USAGE = 0, 1, 2


def _inspect(args: argparse.Namespace) -> int:
    from app.inspect import format_text, inspect_log

    report = inspect_log(args.log)
    print(json.dumps(report, indent=2) if args.json else format_text(report))
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="propwatch", description="Find damaged propellers from multirotor flight logs."
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    inspect = commands.add_parser("inspect", help="show what is in a log (no database needed)")
    inspect.add_argument("log", metavar="LOG", help="a .bin, .log, .tlog or .ulg file")
    inspect.add_argument("--json", action="store_true", help="print the JSON document of DESIGN.md")
    inspect.set_defaults(run=_inspect)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        code: int = args.run(args)
    except PropwatchError as err:
        print(f"propwatch: {err}", file=sys.stderr)
        return EXIT_UNUSABLE
    return code


if __name__ == "__main__":
    sys.exit(main())
