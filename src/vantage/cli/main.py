"""``vantage`` entry point: builds the parser from the command modules and maps errors to exit 2.

Each command module exposes ``register(subparsers)``; it adds its subcommands and sets
``func`` on each, a callable taking the parsed ``argparse.Namespace`` and returning an exit code.
"""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Sequence

from vantage import __version__
from vantage.cli import camera, checkpoint, data, evaluate, landscape, run, study, train, views
from vantage.errors import SettingError, VantageError

COMMAND_MODULES = [views, data, train, evaluate, study, run, landscape, checkpoint, camera]

# A value that starts with a minus sign and a digit: "-90,-45", "-0.1,0.2", "-5".
_NEGATIVE_VALUE = re.compile(r"^-\.?\d")


class _OneLineParser(argparse.ArgumentParser):
    """argparse that reports a usage error as one line on stderr and exits with code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def join_negative_values(argv: Sequence[str]) -> list[str]:
    """Turn ``--view -90,-45`` into ``--view=-90,-45`` so argparse reads it as a value.

    argparse takes any token that starts with ``-`` for an option unless it is a plain
    negative number; views and paths like ``-90,-45`` are not, so users would have to
    type ``--view=-90,-45``. A long option followed by such a token is joined to it.
    """
    out: list[str] = []
    for token in argv:
        prev = out[-1] if out else ""
        if _NEGATIVE_VALUE.match(token) and prev.startswith("--") and "=" not in prev:
            out[-1] = f"{prev}={token}"
        else:
            out.append(token)
    return out


def build_parser() -> argparse.ArgumentParser:
    parser = _OneLineParser(
        prog="vantage",
        description="Choose camera viewpoints to fine-tune a visuomotor policy on (Bayesian optimization over Θ).",
    )
    parser.add_argument("--version", action="version", version=f"vantage {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_OneLineParser)
    subparsers.required = True
    for module in COMMAND_MODULES:
        module.register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(join_negative_values(sys.argv[1:] if argv is None else argv))
    try:
        return int(args.func(args) or 0)
    except SettingError as exc:  # a flag's value here; `vantage run`'s settings come from its config's keys
        print(f"vantage: error: {exc if args.command == 'run' else exc.as_flag()}", file=sys.stderr)
        return 2
    except VantageError as exc:
        print(f"vantage: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("vantage: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
