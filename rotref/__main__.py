"""Command line: ``python -m rotref <command> [options]``.

Commands
--------
reproduce   recompute every printed number of Tables 8-21 and write data/reproduction.csv and
            data/inconsistencies.csv
vectors     write the oracle's JSON test vectors
check       compare another implementation's results with the test vectors
bench       fits per second of every estimator, batch against a per-fit loop

``python -m rotref`` alone (or ``--help``) lists the commands; ``python -m rotref --version`` (or
``<command> --version``) prints the version; ``python -m rotref <command> --help`` explains a command,
with examples and its exit codes. A mistake in the input (a missing or malformed file, a bad option)
prints one line on stderr and exits with status 2.
"""

from __future__ import annotations

import importlib
import json
import sys

from rotref import __version__
from rotref._cli import epilog

COMMANDS = {
    "reproduce": ("rotref.reproduce", "recompute the paper's Tables 8-21; write data/reproduction.csv and "
                                      "data/inconsistencies.csv"),
    "vectors": ("rotref.vectors", "write the oracle's JSON test vectors (data/vectors.json)"),
    "check": ("rotref.check", "check another implementation's results against the vectors"),
    "bench": ("rotref.bench", "benchmark the estimators: fits per second, batch against a per-fit loop"),
    "study": ("rotref.study", "run a study: 'study pipeline' simulates the whole measurement (rotref.simulate)"),
}

EXAMPLES = (
    "python -m rotref reproduce --check     # are the committed records what the code computes?",
    "python -m rotref vectors --out data/vectors.json",
    "python -m rotref check data/vectors.json my_results.json",
    "python -m rotref bench --sizes 1000",
    "python -m rotref reproduce --help      # one command's options",
)

EXIT_CODES = {0: "success",
              1: "a check found a difference (reproduce --check: records out of date; check: a wrong result)",
              2: "bad input: unknown command, bad option, missing or malformed file (one line on stderr)",
              130: "interrupted (Ctrl-C)"}


def _usage() -> str:
    lines = ["usage: python -m rotref <command> [options]",
             "       python -m rotref [--help] | --version | <command> --version",
             "",
             f"rotref {__version__}: reproduction and reference implementation (oracle) of Lu et al.,",
             "IEEE Access 9 (2021), centre and radius of a circle from a few photogrammetric 3D points.",
             "",
             "commands:"]
    lines += [f"  {name:<10} {text}" for name, (_, text) in COMMANDS.items()]
    lines += ["", "also: python -m rotref.codegen [--check]   regenerate rotref/_generated.py (or check it)",
              "", epilog(EXAMPLES, EXIT_CODES)]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(_usage())
        return 0
    if argv[0] in ("-V", "--version"):
        print(f"rotref {__version__}")
        return 0
    command, rest = argv[0], argv[1:]
    if command not in COMMANDS:
        print(f"rotref: unknown command {command!r}; choose one of {', '.join(COMMANDS)} (see --help)",
              file=sys.stderr)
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
