"""Shared pieces of the command line: argument parsing and progress on a terminal.

* :class:`ArgumentParser`: a usage error becomes a ValueError (one line on stderr, exit 2, printed by
  ``rotref.__main__``); ``examples`` and ``exit_codes`` are appended to ``--help``.
* :class:`ArgumentParser` also gives every command ``-V/--version`` (prints ``rotref <version>``, exit 0),
  which works without the command's required arguments.
* :class:`Progress`: what a long command is doing, on stderr, only when stderr is a terminal and
  ``--quiet`` was not given; piped or redirected output stays clean.
* :func:`strip_ansi`, :func:`for_stream`: text without terminal colour codes, for files and pipes.
"""

from __future__ import annotations

import argparse
import contextlib
import re
import sys
import threading
import time
from collections.abc import Iterable, Iterator, Mapping
from typing import NoReturn, TextIO

from rotref import __version__

__all__ = ["EXIT_CODES", "epilog", "ArgumentParser", "strip_ansi", "for_stream", "add_quiet", "Progress"]

#: exit codes shared by every command; a command adds its own (``check``: 1 = some result is wrong)
EXIT_CODES = {0: "success", 2: "bad input: a missing or malformed file or a bad option (one line on stderr)"}


def epilog(examples: Iterable[str] = (), exit_codes: Mapping[int, str] | None = None) -> str:
    """The ``--help`` tail: examples (one command per line) and the exit codes."""
    parts = []
    if examples:
        parts.append("examples:\n" + "\n".join(f"  {line}" for line in examples))
    codes = dict(EXIT_CODES if exit_codes is None else exit_codes)
    parts.append("exit status:\n" + "\n".join(f"  {code}  {text}" for code, text in sorted(codes.items())))
    return "\n\n".join(parts)


class ArgumentParser(argparse.ArgumentParser):
    """:class:`argparse.ArgumentParser` that raises ValueError instead of printing usage and exiting.

    ``examples`` (command lines) and ``exit_codes`` (``{code: meaning}``, default :data:`EXIT_CODES`)
    are shown at the end of ``--help``.
    """

    def __init__(self, *args, examples=(), exit_codes=None, **kwargs):
        kwargs.setdefault("formatter_class", argparse.RawDescriptionHelpFormatter)
        kwargs.setdefault("epilog", epilog(examples, exit_codes))
        super().__init__(*args, **kwargs)
        # argparse acts on --version as it meets it, before it looks for missing required arguments
        self.add_argument("-V", "--version", action="version", version=f"rotref {__version__}",
                          help="print the version and exit")

    def error(self, message: str) -> NoReturn:  # noqa: D102 - argparse API
        raise ValueError(f"{message} (see --help)")


# ECMA-48 escape sequences: CSI (colours, cursor moves: ESC [ ... final byte), OSC (ESC ] ... BEL or
# ESC \\) and the others (ESC, intermediate bytes, one final byte: ESC ( B, ESC 7, ...)
_ANSI = re.compile(r"\x1b(?:\[[0-?]*[ -/]*[@-~]|\][^\x07\x1b]*(?:\x07|\x1b\\)|[ -/]*[0-~])")


def strip_ansi(text: str) -> str:
    """``text`` without terminal escape sequences (colours, cursor moves, window titles).

    Parameters
    ----------
    text : str
        Text that may hold escape sequences, e.g. an IPython traceback or Sphinx's coloured output.

    Returns
    -------
    str
        The same text with every escape sequence removed; everything else is kept as it is.
    """
    return _ANSI.sub("", text)


def for_stream(text: str, stream: TextIO | None = None) -> str:
    """``text`` as it should be written to ``stream`` (default stdout): unchanged on a terminal,
    without escape sequences (:func:`strip_ansi`) when the stream is a file or a pipe.

    Parameters
    ----------
    text : str
        What is to be written.
    stream : file-like, optional
        Where it goes; a stream without ``isatty`` counts as not a terminal.

    Returns
    -------
    str
        ``text``, or ``text`` without escape sequences.
    """
    stream = sys.stdout if stream is None else stream
    isatty = getattr(stream, "isatty", None)
    try:
        tty = bool(isatty and isatty())
    except ValueError:  # a closed stream
        tty = False
    return text if tty else strip_ansi(text)


def add_quiet(parser: argparse.ArgumentParser) -> None:
    """Add ``-q/--quiet``: no progress and no summary lines, only the command's output and errors."""
    parser.add_argument("-q", "--quiet", action="store_true",
                        help="print no progress and no summary (progress is shown only on a terminal anyway)")


class Progress:
    """Progress of a long command on ``stream`` (default stderr), shown only on a terminal.

    ``Progress("rotref vectors", quiet=args.quiet)``; ``say(msg)`` prints a line;
    ``with task("computing ..."):`` shows a line with the elapsed seconds, updated in place while the
    work runs, and ``"... done (12.3 s)"`` when it ends; ``say`` inside a task prints above that line.
    Nothing is printed when the stream is not a terminal (piped, redirected, under pytest) or when
    ``quiet`` is true.
    """

    def __init__(self, name: str, quiet: bool = False, stream: TextIO | None = None, interval: float = 1.0) -> None:
        self.name = name
        self.stream = sys.stderr if stream is None else stream
        isatty = getattr(self.stream, "isatty", None)
        self.enabled = (not quiet) and bool(isatty and isatty())
        self.interval = interval
        self._lock = threading.Lock()
        self._current: str | None = None  # the task line being shown

    def say(self, msg: str) -> None:
        """One line of progress."""
        if not self.enabled:
            return
        with self._lock:
            self._write(f"{self.name}: {msg}\n")
            if self._current is not None:
                self._write(self._current)

    def echo(self, text: str) -> None:
        """Print ``text`` whether or not progress is shown (above a running task's line)."""
        with self._lock:
            if not self.enabled:
                print(text, file=self.stream, flush=True)
                return
            self._write(f"{text}\n")
            if self._current is not None:
                self._write(self._current)

    @contextlib.contextmanager
    def task(self, msg: str) -> Iterator[None]:
        """Show ``msg`` with a running clock until the block ends."""
        if not self.enabled:
            yield
            return
        start = time.monotonic()
        stop = threading.Event()

        def tick() -> None:
            while not stop.wait(self.interval):
                self._status(f"{msg} ... {time.monotonic() - start:.0f} s")

        self._status(f"{msg} ...")
        thread = threading.Thread(target=tick, daemon=True)
        thread.start()
        try:
            yield
        finally:
            stop.set()
            thread.join()
            self._status(f"{msg} ... done ({time.monotonic() - start:.1f} s)")
            with self._lock:
                self._current = None
                self._write("\n")

    def _status(self, text: str) -> None:
        with self._lock:
            self._current = f"{self.name}: {text}"
            self._write(self._current)

    def _write(self, text: str) -> None:
        self.stream.write("\r\x1b[K" + text if not text.startswith("\n") else text)
        self.stream.flush()
