"""Build tooling for the book (``make book``, ``make test``): not part of rotref's API.

``python -m rotref._book`` executes the notebooks of ``book/_toc.yml`` that need it, two at a time,
into the cache that jupyter-book reads (``execute.cache`` of ``book/_config.yml``), then runs
jupyter-book, whose own output is shown live (and kept in full, without colour codes, in
``book/.build.log``). The live view leaves out what only fills the screen (:func:`live_line`: the
parser configuration dumps, one line per copied image). jupyter-book then finds every notebook in its
cache and executes nothing itself. On a file or a pipe nothing written here carries colour codes.

Why the notebooks are executed here and not by jupyter-book:

* both cores are used (jupyter-book executes one notebook at a time);
* ``make test`` executes each notebook once: the notebook tests (``tests/test_notebooks.py``) store
  the executed copy in the same cache and the book-build test reuses it (:func:`ensure_executed`);
* each notebook's progress and time are shown as it ends;
* the kernels talk to this process over IPC sockets in ``$JUPYTER_RUNTIME_DIR`` (inside the clone)
  rather than unencrypted local TCP, about which ipykernel warns once per kernel.

The notebooks are MyST Markdown text notebooks (``notebooks/*.md``, read by myst-nb's reader as
jupyter-book reads them: :func:`read_notebook`), so their diffs are reviewable; nothing stores outputs.

A notebook is executed again when its code changed (the cache is keyed on the code cells) or when its
cached copy is older than anything in ``rotref/``, ``data/`` or the installed environment
(``.venv/.rotref-installed``): cached outputs never describe older code or data.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import dataclasses
import datetime as dt
import fcntl
import json
import multiprocessing
import os
import re
import subprocess
import sys
import time
import uuid
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from rotref._cli import ArgumentParser, Progress, for_stream, strip_ansi

__all__ = ["ROOT", "BOOK", "CONFIG", "TOC", "HTML", "LOG", "CLONE_CACHE", "RUNS", "STAMP", "JB_ARGS",
           "keep_caches_in_clone", "cache_dir", "toc_notebooks", "all_notebooks", "is_notebook",
           "read_notebook", "write_ipynb", "inputs_mtime", "Outcome", "execute", "store", "cached_at",
           "ensure_executed", "ensure_all_executed", "live_line", "build_html", "main"]

ROOT = Path(__file__).resolve().parent.parent
BOOK = ROOT / "book"
CONFIG = BOOK / "_config.yml"
TOC = BOOK / "_toc.yml"
HTML = BOOK / "_build" / "html"
LOG = BOOK / ".build.log"
CLONE_CACHE = ROOT / ".cache"
RUNS = CLONE_CACHE / "notebook-runs"
STAMP = ROOT / ".venv" / ".rotref-installed"
JB_ARGS = ["build", ".", "--config", "book/_config.yml", "--toc", "book/_toc.yml", "--path-output", "book",
           "-n", "-W", "--keep-going"]
# jupyter-book's lines that the live view shortens or leaves out (they stay in the log)
_CONFIG_DUMP = re.compile(r"^(.*?\b(?:MdParserConfig|NbParserConfig))\(.*$")
_COPYING_IMAGES = "copying images..."

if TYPE_CHECKING:
    from jupyter_cache.base import JupyterCacheBase
    from jupyter_client.manager import KernelManager
    from nbformat import NotebookNode


def keep_caches_in_clone() -> None:
    """Point matplotlib, IPython and Jupyter at ``.cache/`` in the clone unless already set (``make`` sets them)."""
    for var, sub in (("MPLCONFIGDIR", "matplotlib"), ("IPYTHONDIR", "ipython"),
                     ("JUPYTER_RUNTIME_DIR", "jupyter/runtime"), ("JUPYTER_CONFIG_DIR", "jupyter/config")):
        os.environ.setdefault(var, str(CLONE_CACHE / sub))
        Path(os.environ[var]).mkdir(parents=True, exist_ok=True)


def _config() -> dict:
    import yaml

    return yaml.safe_load(CONFIG.read_text(encoding="utf-8"))


def cache_dir() -> Path:
    """jupyter-book's notebook cache (``execute.cache`` of ``book/_config.yml``, relative to the root)."""
    return ROOT / _config()["execute"]["cache"]


def toc_notebooks() -> list[Path]:
    """The notebooks of ``book/_toc.yml``, in reading order."""
    import yaml

    toc = yaml.safe_load(TOC.read_text(encoding="utf-8"))
    files = [toc["root"]]

    def walk(entries: Iterable[Mapping[str, Any]]) -> None:
        for entry in entries:
            if "file" in entry:
                files.append(entry["file"])
            walk(entry.get("sections", []))

    for part in toc.get("parts", []):
        walk(part.get("chapters", []))
    walk(toc.get("chapters", []))
    return [ROOT / f"{f}.md" for f in files if is_notebook(ROOT / f"{f}.md")]


def all_notebooks() -> list[Path]:
    """Every notebook under ``notebooks/`` (MyST Markdown text notebooks), sorted by name."""
    return sorted(p for p in (ROOT / "notebooks").glob("*.md") if is_notebook(p))


def is_notebook(path: Path) -> bool:
    """Whether ``path`` is a MyST Markdown text notebook (its front matter names the ``myst`` format)
    rather than a plain page such as ``book/method.md``."""
    from myst_nb.core.read import is_myst_markdown_notebook

    return path.suffix == ".md" and path.is_file() and is_myst_markdown_notebook(path.read_text(encoding="utf-8"))


def read_notebook(path: Path) -> NotebookNode:
    """The notebook a MyST Markdown text notebook holds, read as jupyter-book reads it (myst-nb's
    reader: ```` ```{code-cell} ```` blocks are code cells, the text between them markdown cells).

    Raises ValueError for a file that is not a text notebook.
    """
    from myst_nb.core.read import read_myst_markdown_notebook

    if not is_notebook(path):
        raise ValueError(f"{path}: not a MyST Markdown text notebook (.md with jupytext front matter, "
                         "format_name: myst)")
    return read_myst_markdown_notebook(path.read_text(encoding="utf-8"), path=path)


def write_ipynb(path: Path, out: Path) -> Path:
    """Write the text notebook ``path`` as an ``.ipynb`` file ``out`` (for tools that read only those,
    such as nbmake: see the root ``conftest.py``); returns ``out``."""
    import nbformat

    nb = read_notebook(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(nb, out)
    return out


def inputs_mtime() -> float:
    """Newest modification time of what a notebook's outputs depend on besides its own code."""
    newest = STAMP.stat().st_mtime if STAMP.exists() else 0.0
    for top, pattern in (("rotref", "*.py"), ("data", "*")):
        for p in (ROOT / top).rglob(pattern):
            if p.is_file() and "__pycache__" not in p.parts and p != Path(__file__).resolve():
                newest = max(newest, p.stat().st_mtime)
    return newest


# ---------------------------------------------------------------------------------------- executing

def _kernel_manager_class() -> type[KernelManager]:
    """A KernelManager over IPC sockets in ``$JUPYTER_RUNTIME_DIR`` (TCP if that path is too long for a socket)."""
    from jupyter_client.manager import KernelManager
    from jupyter_core.paths import jupyter_runtime_dir
    from traitlets import default

    class IPCKernelManager(KernelManager):
        @default("transport")
        def _default_transport(self) -> str:
            # AF_UNIX socket paths are limited to about 107 bytes; "-<port>" is appended to this prefix
            return "ipc" if len(self._ipc_prefix()) < 96 else "tcp"

        @default("ip")
        def _default_ip(self) -> str:
            return self._ipc_prefix() if self.transport == "ipc" else super()._ip_default()

        def _ipc_prefix(self) -> str:
            if not hasattr(self, "_prefix"):
                Path(jupyter_runtime_dir()).mkdir(parents=True, exist_ok=True)
                self._prefix = str(Path(jupyter_runtime_dir()) / f"kernel-{uuid.uuid4().hex[:10]}")
            return self._prefix

    return IPCKernelManager


@dataclasses.dataclass
class Outcome:
    """One notebook's execution: ``error`` is None when every cell ran (every ``assert`` held)."""

    name: str
    seconds: float
    error: str | None = None


def execute(path: Path) -> tuple[NotebookNode, Outcome]:
    """Execute one notebook as jupyter-book would (its folder as working directory, the book's timeout).

    Returns ``(notebook, Outcome)``; the notebook carries its outputs.
    """
    from jupyter_cache.executors.utils import single_nb_execution

    keep_caches_in_clone()
    nb = read_notebook(path)
    conf = _config()["execute"]
    result = single_nb_execution(nb, cwd=str(path.parent), timeout=conf.get("timeout", 300),
                                 allow_errors=conf.get("allow_errors", False), meta_override=True,
                                 kernel_manager_class=_kernel_manager_class())
    error = None
    if result.err is not None:
        error = str(result.err).strip() or type(result.err).__name__
    return nb, Outcome(path.name, round(result.time, 2), error)


class _Lock:
    """An exclusive ``flock`` on ``path`` (created); ``blocking=False`` raises BlockingIOError when held."""

    def __init__(self, path: Path, blocking: bool = True) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self.fh = open(path, "a+")
        try:
            fcntl.flock(self.fh, fcntl.LOCK_EX | (0 if blocking else fcntl.LOCK_NB))
        except BaseException:
            self.fh.close()
            raise

    def __enter__(self) -> _Lock:
        return self

    def __exit__(self, *exc: object) -> None:
        fcntl.flock(self.fh, fcntl.LOCK_UN)
        self.fh.close()


def _open_cache() -> JupyterCacheBase:

    from jupyter_cache import get_cache

    return get_cache(str(cache_dir()))


def store(path: Path, nb: NotebookNode, outcome: Outcome) -> None:
    """Put an executed notebook into jupyter-book's cache, as jupyter-book itself would."""
    from jupyter_cache.base import CacheBundleIn

    with _Lock(cache_dir().parent / ".jupyter_cache.lock"):
        _open_cache().cache_notebook_bundle(
            CacheBundleIn(nb, str(path), data={"execution_seconds": outcome.seconds}),
            check_validity=False, overwrite=True)


def cached_at(path: Path) -> tuple[float, float] | None:
    """``(when, seconds)`` of the cached execution of this notebook's current code, or None."""
    with _Lock(cache_dir().parent / ".jupyter_cache.lock"):
        try:
            record = _open_cache().match_cache_notebook(read_notebook(path))
        except KeyError:
            return None
    created = record.created
    if created.tzinfo is None:  # SQLite drops the zone of jupyter-cache's UTC times
        created = created.replace(tzinfo=dt.timezone.utc)
    return created.timestamp(), float(record.data.get("execution_seconds") or 0.0)


def ensure_executed(path: Path, run_id: str, blocking: bool = True) -> Outcome | None:
    """Execute ``path`` once per test run ``run_id`` and cache it; later calls return the same Outcome.

    Several processes (pytest-xdist workers) may call this: a file lock per notebook makes one of them
    execute it and the others wait for it (``blocking=False``: return None at once instead).
    """
    marker = RUNS / run_id / f"{path.stem}.json"
    try:
        lock = _Lock(marker.with_suffix(".lock"), blocking)
    except BlockingIOError:
        return None
    with lock:
        if marker.exists():
            return Outcome(**json.loads(marker.read_text(encoding="utf-8")))
        nb, outcome = execute(path)
        if outcome.error is None:
            store(path, nb, outcome)
        marker.write_text(json.dumps(dataclasses.asdict(outcome)), encoding="utf-8")
        return outcome


def ensure_all_executed(paths: Sequence[Path], run_id: str, poll: float = 0.5) -> list[Outcome]:
    """:func:`ensure_executed` for every path; notebooks another process is executing are waited for last."""
    outcomes: dict[Path, Outcome] = {}
    pending = list(paths)
    while pending:
        for path in list(pending):
            outcome = ensure_executed(path, run_id, blocking=False)
            if outcome is not None:
                outcomes[path] = outcome
                pending.remove(path)
        if pending:
            time.sleep(poll)
    return [outcomes[p] for p in paths]


def _execute_for_pool(path: str) -> tuple[str, NotebookNode, Outcome]:
    nb, outcome = execute(Path(path))
    return path, nb, outcome


# ---------------------------------------------------------------------------------------- building

def live_line(plain: str, previous: str = "") -> str | None:
    """What the live view of a jupyter-book build shows for one line of its output.

    Parameters
    ----------
    plain : str
        The line, without colour codes.
    previous : str, optional
        The line before it (without colour codes), to tell the first of a run of lines from the others.

    Returns
    -------
    str or None
        ``None`` to leave the line out; otherwise the line, or a short form of it: myst's and myst-nb's
        configuration dumps (``myst v3.0.1: MdParserConfig(...)``, several thousand characters each)
        become their head, ``MdParserConfig(...)``; of Sphinx's ``copying images... [ 5%] a.png``
        lines (one per figure) the first becomes ``copying images... (one line per image in the log)``
        and the others are left out. The log keeps every line in full.
    """
    match = _CONFIG_DUMP.match(plain)
    if match:
        return f"{match.group(1)}(...)"
    if plain.startswith(_COPYING_IMAGES):
        if previous.startswith(_COPYING_IMAGES):
            return None
        return f"{_COPYING_IMAGES} (one line per image in the log)"
    return plain


class _Tee:
    """Copies a child's output line by line to ``out`` live (with its colours on a terminal, without
    them otherwise), leaving out or shortening what :func:`live_line` says; the log file always gets
    every line in full, without colour codes."""

    def __init__(self, out: TextIO, log: TextIO) -> None:
        self.out, self.log = out, log
        self.tty = hasattr(out, "isatty") and out.isatty()
        self.partial = ""
        self.previous = ""

    def feed(self, text: str) -> None:
        self.partial += text
        *lines, self.partial = re.split(r"\r\n|\r|\n", self.partial)
        for line in lines:
            self._line(line)

    def close(self) -> None:
        if self.partial:
            self._line(self.partial)
            self.partial = ""

    def _line(self, line: str) -> None:
        plain = strip_ansi(line).rstrip()
        if not plain:
            return
        self.log.write(plain + "\n")
        shown = live_line(plain, self.previous)
        self.previous = plain
        if shown is not None:
            self.out.write((line.rstrip() if self.tty and shown == plain else shown) + "\n")
            self.out.flush()


def build_html(force_all: bool = False, out: TextIO | None = None, log_path: Path = LOG) -> int:
    """Run jupyter-book (``--all``: re-read every page); its output goes live to ``out`` and to ``log_path``."""
    out = sys.stdout if out is None else out
    keep_caches_in_clone()
    jb = Path(sys.executable).parent / "jupyter-book"
    cmd = [str(jb), *JB_ARGS] + (["--all"] if force_all else [])
    log_path.parent.mkdir(parents=True, exist_ok=True)
    with open(log_path, "w", encoding="utf-8") as log:
        tee = _Tee(out, log)
        proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        assert proc.stdout is not None  # stdout=PIPE
        decoder = __import__("codecs").getincrementaldecoder("utf-8")("replace")
        while chunk := os.read(proc.stdout.fileno(), 65536):
            tee.feed(decoder.decode(chunk))
        tee.feed(decoder.decode(b"", final=True))
        tee.close()
        return proc.wait()


def _fmt(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 90 else f"{seconds // 60:.0f} min {seconds % 60:02.0f} s"


def main(argv: list[str] | None = None) -> int:

    parser = ArgumentParser(
        prog="python -m rotref._book",
        description="Build the book (what `make book` runs): execute the notebooks that changed, or\n"
                    "whose cached outputs are older than rotref/, data/ or .venv, two at a time, into\n"
                    "jupyter-book's cache; then build book/_build/html with jupyter-book.",
        examples=("python -m rotref._book", "python -m rotref._book --all --jobs 1"),
        exit_codes={0: "built", 1: "a notebook failed or jupyter-book reported a warning or error",
                    2: "bad option (one line on stderr)"})
    parser.add_argument("--all", action="store_true", help="execute every notebook and re-read every page")
    parser.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1),
                        help="notebooks executed at once (default: 2, or 1 on one core)")
    args = parser.parse_args(argv)
    keep_caches_in_clone()
    progress = Progress("make book", stream=sys.stdout)
    say = (lambda msg: print(f"make book: {msg}", flush=True))
    start = time.monotonic()

    notebooks = toc_notebooks()
    newest = inputs_mtime()
    todo, last = [], {}
    for path in notebooks:
        hit = cached_at(path)
        if args.all or hit is None or hit[0] < newest:
            todo.append((path, "new" if hit is None else "stale"))
            last[path] = hit[1] if hit else 0.0
    todo.sort(key=lambda item: -last[item[0]])  # longest first (as last time), so the two queues end together
    last_seconds = sum(last.values())
    if not todo:
        say(f"[1/2] {len(notebooks)} notebooks unchanged since their cached run (nothing to execute)")
    else:
        jobs = max(1, min(args.jobs, len(todo)))
        guess = (f"last time {_fmt(last_seconds)} of notebook time: about {_fmt(last_seconds / jobs)} "
                 f"{jobs} at a time" if last_seconds
                 else "about 1.5-3 min the first time on 2 cores")
        say(f"[1/2] executing {len(todo)} of {len(notebooks)} notebooks ({guess})")
        failed = []
        ctx = multiprocessing.get_context("spawn")
        with cf.ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
            futures = {pool.submit(_execute_for_pool, str(p)): p for p, _ in todo}
            done = 0
            with progress.task(f"running {len(todo)} notebooks"):
                for fut in cf.as_completed(futures):
                    nb_path, nb, outcome = fut.result()
                    done += 1
                    if outcome.error is None:
                        store(Path(nb_path), nb, outcome)

                    else:
                        failed.append(outcome)
                    verdict = "ok" if outcome.error is None else "FAILED"
                    line = f"      [{done:>2}/{len(todo)}] {outcome.name:<28} {verdict:<6} {outcome.seconds:6.1f} s"

                    progress.echo(line)
        if failed:
            for outcome in failed:  # IPython's tracebacks are coloured: plain on a file or a pipe
                print(for_stream(f"\n=== {outcome.name} failed:\n{outcome.error}"), flush=True)
            say(f"FAILED: {', '.join(o.name for o in failed)} (see above)")
            return 1
    force_all = args.all or any(reason == "stale" for _, reason in todo)
    say(f"[2/2] building HTML with jupyter-book ({'every page' if force_all else 'changed pages only'}; "
        f"under a minute the first time), log in {LOG.relative_to(ROOT)}")
    status = build_html(force_all=force_all)
    if status != 0:
        for report in sorted((HTML / "reports").glob("*.log")):
            print(for_stream(f"=== {report}\n" + "\n".join(report.read_text(errors="replace").splitlines()[-60:])))
        say(f"FAILED (exit {status}; full log: {LOG.relative_to(ROOT)})")
        return 1
    say(f"done in {_fmt(time.monotonic() - start)}: {(HTML / 'index.html').relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except ValueError as exc:
        print(f"rotref._book: error: {exc}", file=sys.stderr)
        sys.exit(2)
