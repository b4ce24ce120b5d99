"""Command line: ``python -m rotref <command> [options]``.

Commands
--------
reproduce   recompute every printed number of Tables 8-21 and write data/reproduction.csv and
            data/inconsistencies.csv
vectors     write the oracle's JSON test vectors
check       compare another implementation's results with the test vectors
bench       fits per second of every estimator, batch against a per-fit loop

A mistake in the input (a missing or malformed file, a bad option) prints one line on stderr and
exits with status 2.
"""

from __future__ import annotations

import importlib
import json
import sys

COMMANDS = {
    "reproduce": ("rotref.reproduce", "recompute the paper's tables and write the records"),
    "vectors": ("rotref.vectors", "write the oracle's JSON test vectors"),
    "check": ("rotref.check", "check another implementation's results against the vectors"),
    "bench": ("rotref.bench", "benchmark the estimators"),
}


def _usage() -> str:
    lines = ["usage: python -m rotref <command> [options]", "", "commands:"]
    lines += [f"  {name:<10} {text}" for name, (_, text) in COMMANDS.items()]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(_usage())
        return 0 if argv else 2
    command, rest = argv[0], argv[1:]
    if command not in COMMANDS:
        print(f"rotref: unknown command {command!r}; choose one of {', '.join(COMMANDS)}", file=sys.stderr)
        return 2
    module = importlib.import_module(COMMANDS[command][0])
    try:
        return int(module.main(rest) or 0)
    except (ValueError, OSError, json.JSONDecodeError, UnicodeDecodeError) as exc:
        message = " ".join(str(exc).split()) or type(exc).__name__
        print(f"rotref {command}: error: {message}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"rotref {command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
