"""Argument parsing for the command line: a usage error becomes a ValueError (one line, exit 2)."""

from __future__ import annotations

import argparse


class ArgumentParser(argparse.ArgumentParser):
    """:class:`argparse.ArgumentParser` that raises ValueError instead of printing usage and exiting."""

    def error(self, message):  # noqa: D102 - argparse API
        raise ValueError(f"{message} (see --help)")
