"""Platform lanes (``make test-platforms``): the same checks under other BLAS kernels, threads and Pythons.

Tooling, not part of rotref's API. A floating-point result that depends on the machine shows up on one
machine when OpenBLAS is forced to another kernel (``OPENBLAS_CORETYPE``), given another thread count
(``OPENBLAS_NUM_THREADS``), or run under another Python (see ``../shared/notes/portability.md``). This
driver runs three checks in each *lane* of such a matrix:

``reproduce``
    ``python -m rotref reproduce --check``: a fresh recomputation against the committed records.
``peers``
    ``python -m pytest --nbmake notebooks/peers.md``: executes the peers chapter and its assertions.
``vectors``
    ``tests/test_vectors.py::test_rotref_float_code_against_vectors``: rotref's own float code run on
    every vector of ``data/vectors.json`` and judged by the checker (``rotref.check``); it fails on any
    wrong result beyond the listed known ones.

Lanes
-----
A lane is a Python, a kernel and a thread count. The default matrix:

* the driver's own Python (``.venv`` under ``make``) with the native kernel and the first
  ``--other-kernels`` (2) candidates of ``--kernels`` that the CPU accepts and that select a kernel
  not already in the set, each with 1 and 2 BLAS threads;
* every Python of ``--pythons`` (3.12, 3.13), on the native kernel with 1 thread, each in its own venv
  ``.cache/platforms/venv-X.Y`` installed from ``environment.lock`` exactly as ``make`` installs
  ``.venv``; a Python that is not on this machine (pyenv or PATH) is skipped, and the summary says so.

Each candidate kernel is probed first with a tiny SVD in a subprocess (numpy and scipy each load their
own OpenBLAS): a kernel the CPU lacks dies with "Illegal instruction" (exit 132) and is skipped with a
note, as is a name OpenBLAS does not know or one that selects the same kernel as another lane (``Zen``
selects ``Haswell`` in these builds). The kernel a check actually used is read from the
``OPENBLAS_VERBOSE=2`` lines in its own output (``Core: X``), else from the probe, marked so. OpenBLAS
names a kernel by the first of its aliases: ``Prescott`` is reported as ``Katmai``.

Everything is written inside the clone: ``.cache/platforms/`` (venvs, one log per check, the summary
``summary.md``); temp files, matplotlib, IPython and Jupyter under ``.cache/`` as ``make`` sets them, and
pip's download cache in ``.cache/pip`` (unless PIP_CACHE_DIR is set).

Exit status: 0 when every check that ran passed, 1 when one failed (or a venv could not be set up),
2 on a bad option.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime as dt
import os
import platform
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from collections.abc import Callable

from rotref._cli import ArgumentParser

__all__ = ["ROOT", "CACHE", "OUT", "SUMMARY", "LOCK", "CHECKS", "ESTIMATE", "NATIVE", "CURRENT",
           "DEFAULT_KERNELS", "DEFAULT_OTHER_KERNELS", "DEFAULT_THREADS", "DEFAULT_PYTHONS",
           "DEFAULT_PYTHON_THREADS", "SUPPORTED", "EXCERPT_LINES", "PROBE_CODE", "ILLEGAL_INSTRUCTION",
           "Lane", "Probe", "Result", "split_list", "parse_probe", "cores_in", "select_kernels",
           "build_lanes", "check_version", "parse_lane", "excerpt", "format_summary", "child_env",
           "find_python", "python_version", "ensure_venv", "probe", "run_check", "parse_args", "main"]

ROOT = Path(__file__).resolve().parent.parent
CACHE = ROOT / ".cache"
OUT = CACHE / "platforms"
SUMMARY = OUT / "summary.md"
LOCK = ROOT / "environment.lock"

#: the checks, as arguments to the lane's Python, run from the root of the clone
CHECKS: dict[str, tuple[str, ...]] = {
    "vectors": ("-m", "pytest", "-p", "no:cacheprovider", "-q", "--capture=sys",
                "tests/test_vectors.py::test_rotref_float_code_against_vectors"),
    "peers": ("-m", "pytest", "-p", "no:cacheprovider", "--capture=sys", "--nbmake", "notebooks/peers.md"),
    "reproduce": ("-m", "rotref", "reproduce", "--check"),
}
#: the longest each took on a busy 2-core machine (AMD EPYC, load 3-4, December 2026); for --time-budget only
ESTIMATE: dict[str, float] = {"vectors": 15.0, "peers": 15.0, "reproduce": 240.0, "venv": 240.0}

NATIVE = "native"
#: the current Python's name in lanes (``--lane current:Prescott:2``)
CURRENT = "current"
DEFAULT_KERNELS = ("native", "Prescott", "Haswell", "Sandybridge", "Nehalem")
DEFAULT_OTHER_KERNELS = 2
DEFAULT_THREADS = (1, 2)
DEFAULT_PYTHONS = ("3.12", "3.13")
DEFAULT_PYTHON_THREADS = (1,)
#: the Pythons rotref supports (the Makefile's check)
SUPPORTED = ((3, 11), (3, 13))
#: lines of a check's output shown under its result
EXCERPT_LINES = 6

#: what the probe runs: numpy's and scipy's OpenBLAS each print their kernel under OPENBLAS_VERBOSE=2
PROBE_CODE = ("import numpy, scipy.linalg; a = numpy.arange(9.0).reshape(3, 3) + numpy.eye(3); "
              "numpy.linalg.svd(a); scipy.linalg.svd(a)")
_CORE = re.compile(r"^Core: (\S+)\s*$", re.M)
_CORE_NOT_FOUND = re.compile(r"^Core not found: (.*)$", re.M)
#: lines of pytest's output that say nothing about the result
_NOISE = ("Learn more about nbmake",)
_ANSI = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]")
ILLEGAL_INSTRUCTION = (128 + signal.SIGILL, -signal.SIGILL)


@dataclasses.dataclass(frozen=True)
class Lane:
    """One cell of the matrix: a Python, an OpenBLAS kernel and a BLAS thread count.

    Attributes
    ----------
    python : str
        ``"current"`` (the driver's interpreter) or a version ``"X.Y"`` (a venv under ``.cache``).
    kernel : str
        ``"native"`` (OPENBLAS_CORETYPE unset) or the name given to ``OPENBLAS_CORETYPE``.
    threads : int
        ``OPENBLAS_NUM_THREADS``.
    """

    python: str
    kernel: str
    threads: int

    @property
    def name(self) -> str:
        """``python:kernel:threads``, the form ``--lane`` takes."""
        return f"{self.python}:{self.kernel}:{self.threads}"


@dataclasses.dataclass(frozen=True)
class Probe:
    """What a kernel probe found.

    Attributes
    ----------
    requested : str
        The kernel asked for (``"native"`` or an ``OPENBLAS_CORETYPE`` value).
    accepted : bool
        True when the probe ran and OpenBLAS took the name.
    cores : tuple of str
        The distinct kernels OpenBLAS reported (``Core: X``), in order.
    note : str
        Why a kernel was not accepted ("" when it was).
    """

    requested: str
    accepted: bool
    cores: tuple[str, ...] = ()
    note: str = ""

    @property
    def core(self) -> str:
        """The kernel used, ``"?"`` when OpenBLAS printed none (``A+B`` if the two libraries differ)."""
        return "+".join(self.cores) or "?"


@dataclasses.dataclass
class Result:
    """One check in one lane (or a lane's setup, ``check="setup"``).

    Attributes
    ----------
    lane : Lane
    python_version : str
        The version the lane's interpreter reported ("" if it never ran).
    kernel : str
        The kernel actually used, with ``" (probe)"`` when it is the probe's and not the check's own.
    check : str
    status : int or None
        The exit status; None when the check did not run (see ``note``).
    seconds : float
    excerpt : list of str
        First (``reproduce``) or last (pytest) lines of the output.
    note : str
    """

    lane: Lane
    python_version: str
    kernel: str
    check: str
    status: int | None
    seconds: float = 0.0
    excerpt: list[str] = dataclasses.field(default_factory=list)
    note: str = ""

    @property
    def failed(self) -> bool:
        """True when the check ran and exited non-zero."""
        return self.status is not None and self.status != 0


# ---- pure parts: parsing, the matrix, the summary ----------------------------------------------

def split_list(text: str) -> list[str]:
    """Comma- or space-separated items of an option, empty ones dropped."""
    return [x for x in re.split(r"[,\s]+", text or "") if x]


def parse_probe(requested: str, returncode: int, stderr: str) -> Probe:
    """Judge a kernel probe from its exit status and the ``OPENBLAS_VERBOSE=2`` lines on stderr.

    Parameters
    ----------
    requested : str
        ``"native"`` or the ``OPENBLAS_CORETYPE`` value the probe ran with.
    returncode : int
        The probe's exit status (``-4`` or ``132`` for SIGILL, as Python or a shell report it).
    stderr : str

    Returns
    -------
    Probe
    """
    cores = tuple(dict.fromkeys(_CORE.findall(stderr)))
    if returncode in ILLEGAL_INSTRUCTION:
        return Probe(requested, False, cores, f"Illegal instruction (exit 132): this CPU lacks {requested}'s "
                                              "instructions")
    if returncode != 0:
        last = stderr.strip().splitlines()[-1:] or [""]
        return Probe(requested, False, cores, f"probe exited {returncode}: {last[0][:120]}")
    missing = [m.strip() for m in _CORE_NOT_FOUND.findall(stderr) if m.strip()]
    if requested != NATIVE and missing:
        return Probe(requested, False, cores, f"OpenBLAS knows no kernel {missing[0]!r} (it fell back to "
                                              f"{'+'.join(cores) or 'the native one'})")
    if not cores:
        return Probe(requested, True, cores, "OpenBLAS printed no kernel (not a DYNAMIC_ARCH build?)")
    return Probe(requested, True, cores)


def cores_in(text: str) -> tuple[str, ...]:
    """The distinct kernels named by ``Core: X`` lines in a check's output, in order."""
    return tuple(dict.fromkeys(_CORE.findall(text)))


def select_kernels(candidates: list[str], probes: dict[str, Probe], others: int) -> tuple[list[str], list[str]]:
    """The kernels to run: native, then the first ``others`` accepted candidates with a kernel of their own.

    Parameters
    ----------
    candidates : list of str
        Kernel names in order of preference; ``"native"`` is always taken first if listed.
    probes : dict
        ``{name: Probe}`` for every candidate.
    others : int
        How many kernels besides native to take; 0 takes every accepted one.

    Returns
    -------
    kernels : list of str
    notes : list of str
        One line per candidate not taken, and why.
    """
    kernels: list[str] = []
    notes: list[str] = []
    seen: dict[str, str] = {}
    order = ([NATIVE] if NATIVE in candidates else []) + [c for c in candidates if c != NATIVE]
    for name in dict.fromkeys(order):
        probe = probes[name]
        if not probe.accepted:
            notes.append(f"kernel {name}: skipped: {probe.note}")
            continue
        if probe.cores and probe.core in seen:
            notes.append(f"kernel {name}: skipped: it selects {probe.core}, already run as {seen[probe.core]}")
            continue
        if name != NATIVE and others and sum(k != NATIVE for k in kernels) >= others:
            notes.append(f"kernel {name}: accepted ({probe.core}) but not run: --other-kernels {others} reached")
            continue
        kernels.append(name)
        seen[probe.core] = name
    return kernels, notes


def build_lanes(kernels: list[str], threads: list[int], pythons: list[str],
                python_kernels: list[str] | None = None, python_threads: list[int] | None = None) -> list[Lane]:
    """The default matrix: the current Python on every kernel and thread count, then the other Pythons.

    Parameters
    ----------
    kernels : list of str
        Kernels for the current Python (already probed and selected).
    threads : list of int
        BLAS thread counts for the current Python.
    pythons : list of str
        Other Pythons, ``"X.Y"``.
    python_kernels, python_threads : list, optional
        Kernels and threads for the other Pythons (default: native, 1 thread).

    Returns
    -------
    list of Lane
        Without duplicates, in running order.
    """
    python_kernels = [NATIVE] if python_kernels is None else python_kernels
    python_threads = list(DEFAULT_PYTHON_THREADS) if python_threads is None else python_threads
    lanes = [Lane(CURRENT, k, t) for k in kernels for t in threads]
    lanes += [Lane(p, k, t) for p in pythons for k in python_kernels for t in python_threads]
    return list(dict.fromkeys(lanes))


def check_version(version: str) -> str:
    """``version`` (``"X.Y"``) if rotref supports it (3.11-3.13, as the Makefile), else ValueError."""
    m = re.fullmatch(r"(\d+)\.(\d+)", version)
    if not m:
        raise ValueError(f"Python {version!r}: want a version X.Y")
    if not SUPPORTED[0] <= (int(m.group(1)), int(m.group(2))) <= SUPPORTED[1]:
        raise ValueError(f"Python {version}: rotref needs {SUPPORTED[0][0]}.{SUPPORTED[0][1]}-"
                         f"{SUPPORTED[1][0]}.{SUPPORTED[1][1]}")
    return version


def parse_lane(text: str) -> Lane:
    """``PYTHON:KERNEL:THREADS`` (``current:Prescott:2``, ``3.13:native:1``) as a :class:`Lane`."""
    parts = text.split(":")
    if len(parts) != 3 or not parts[2].isdigit() or int(parts[2]) < 1:
        raise ValueError(f"lane {text!r}: want PYTHON:KERNEL:THREADS, e.g. current:Prescott:2 or 3.13:native:1")
    python, kernel, threads = parts
    if python != CURRENT and not re.fullmatch(r"3\.\d+", python):
        raise ValueError(f"lane {text!r}: PYTHON is 'current' or a version X.Y")
    if python != CURRENT:
        check_version(python)
    return Lane(python, kernel or NATIVE, int(threads))


def excerpt(check: str, output: str, lines: int = EXCERPT_LINES) -> list[str]:
    """The lines of a check's output worth showing: the first of ``reproduce``; of a pytest run, its
    ``FAILED``/``ERROR`` lines and its last line, or its last lines when it passed.

    Colour codes, OpenBLAS's ``Core:`` lines and blank lines are left out.
    """
    kept = [ln.rstrip() for ln in _ANSI.sub("", output).splitlines() if ln.strip() and not _CORE.match(ln)
            and not _CORE_NOT_FOUND.match(ln) and not ln.startswith(_NOISE)]
    if check == "reproduce":
        return kept[:lines]
    marked = [ln for ln in kept if ln.startswith(("FAILED ", "ERROR "))]
    return marked[:lines - 1] + kept[-1:] if marked else kept[-lines:]


def _status_text(r: Result) -> str:
    if r.status is None:
        return "not run"
    return "0 ok" if r.status == 0 else f"{r.status} FAILED"


def format_summary(results: list[Result], notes: list[str], header: dict[str, str] | None = None) -> str:
    """The summary as Markdown: a table of every check, the excerpts of the failures, the notes.

    Parameters
    ----------
    results : list of Result
    notes : list of str
        Skipped kernels, missing Pythons, the time budget.
    header : dict, optional
        ``{label: value}`` lines above the table (machine, load, time).

    Returns
    -------
    str
    """
    out = ["# Platform lanes (make test-platforms)", ""]
    for k, v in (header or {}).items():
        out.append(f"- {k}: {v}")
    if header:
        out.append("")
    out += ["| lane | python | kernel | threads | check | exit | seconds |",
            "| --- | --- | --- | ---: | --- | --- | ---: |"]
    for r in results:
        out.append(f"| {r.lane.name} | {r.python_version or '-'} | {r.kernel or '-'} | {r.lane.threads} | "
                   f"{r.check} | {_status_text(r)}{' (' + r.note + ')' if r.note else ''} | {r.seconds:.0f} |")
    failed = [r for r in results if r.failed]
    ran = [r for r in results if r.status is not None]
    out += ["", f"{len(ran)} checks ran, {len(failed)} failed, {len(results) - len(ran)} not run."]
    if failed:
        out += ["", "## Failures", ""]
        for r in failed:
            out.append(f"- {r.lane.name} {r.check} (exit {r.status}){': ' + r.note if r.note else ''}:")
            out += [f"      {ln}" for ln in r.excerpt]
    if notes:
        out += ["", "## Notes", ""] + [f"- {n}" for n in notes]
    return "\n".join(out) + "\n"


# ---- the machine: environment, Pythons, venvs, probes, checks -----------------------------------

def child_env(kernel: str | None = None, threads: int | None = None, verbose: bool = True) -> dict[str, str]:
    """The environment of a lane's subprocess: caches inside the clone, the kernel, the thread count.

    The clone's root goes first on PYTHONPATH, so the ``rotref`` of this clone is the one imported even
    when the venv is shared with another checkout.
    """
    env = dict(os.environ)
    for var, sub in (("TMPDIR", "tmp"), ("MPLCONFIGDIR", "matplotlib"), ("IPYTHONDIR", "ipython"),
                     ("JUPYTER_RUNTIME_DIR", "jupyter/runtime"), ("JUPYTER_CONFIG_DIR", "jupyter/config")):
        env.setdefault(var, str(CACHE / sub))
        Path(env[var]).mkdir(parents=True, exist_ok=True)
    env.setdefault("PIP_CACHE_DIR", str(CACHE / "pip"))
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT)] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep)
                                                        if p and Path(p).resolve() != ROOT])
    env.pop("OPENBLAS_CORETYPE", None)
    if kernel is not None and kernel != NATIVE:
        env["OPENBLAS_CORETYPE"] = kernel
    if threads is not None:
        env["OPENBLAS_NUM_THREADS"] = str(threads)
    if verbose:
        env["OPENBLAS_VERBOSE"] = "2"
    else:
        env.pop("OPENBLAS_VERBOSE", None)
    return env


def find_python(version: str) -> str | None:
    """An interpreter of ``version`` (``"3.13"``): the newest pyenv ``X.Y.Z``, else ``pythonX.Y`` on PATH."""
    roots = [os.environ.get("PYENV_ROOT", "")]
    if shutil.which("pyenv"):
        try:
            roots.append(subprocess.run(["pyenv", "root"], capture_output=True, text=True, timeout=30).stdout.strip())
        except (OSError, subprocess.SubprocessError):
            pass
    roots.append(str(Path.home() / ".pyenv"))
    found = []
    for root in dict.fromkeys(r for r in roots if r):
        for d in Path(root, "versions").glob(f"{version}.*"):
            m = re.fullmatch(re.escape(version) + r"\.(\d+)", d.name)
            exe = d / "bin" / "python3"
            if m and exe.is_file() and os.access(exe, os.X_OK):
                found.append((int(m.group(1)), str(exe)))
    if found:
        return max(found)[1]
    return shutil.which(f"python{version}")


def python_version(exe: str) -> str:
    """``platform.python_version()`` of an interpreter ("" when it does not run)."""
    try:
        return subprocess.run([exe, "-c", "import platform; print(platform.python_version())"],
                              capture_output=True, text=True, timeout=60).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return ""


def _run(cmd: list[str], env: dict[str, str], log: Path, timeout: float | None = None) -> tuple[int, str, float]:
    """Run ``cmd`` from the clone's root, both streams into ``log`` as it runs; status, output, seconds.

    A status from a signal is given as a shell gives it (SIGILL: 132).
    """
    log.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    with log.open("wb") as f:
        f.write(f"$ {' '.join(cmd)}\n".encode())
        f.flush()
        # a session of its own, so that a timeout stops the check's children too (a notebook's kernel)
        proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=f, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, start_new_session=True)
        try:
            code = proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            f.write(f"\ntimed out after {timeout:.0f} s: stopped\n".encode())
            code = 124
        except BaseException:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            raise
    seconds = time.monotonic() - t0
    text = log.read_bytes().decode("utf-8", "replace").split("\n", 1)[-1]
    return (128 - code if code < 0 else code), text, seconds


def ensure_venv(version: str, base: str, say: Callable[[str], object]) -> tuple[str | None, str, float]:
    """``.cache/platforms/venv-X.Y`` from ``base``, installed as ``make`` installs ``.venv``.

    ``pip install --require-hashes -r environment.lock``, then ``pip install --no-deps
    --no-build-isolation -e .``; skipped when the venv's stamp is newer than the lock and
    pyproject.toml. Returns the venv's python (None on failure), a note, and the seconds spent.
    """
    venv = OUT / f"venv-{version}"
    py = venv / "bin" / "python"
    stamp = venv / ".rotref-installed"
    inputs = [LOCK, ROOT / "pyproject.toml"]
    if py.exists() and stamp.exists() and all(stamp.stat().st_mtime >= p.stat().st_mtime for p in inputs):
        return str(py), "", 0.0
    env = child_env(verbose=False)
    logs = OUT / "logs"
    t0 = time.monotonic()
    steps = [] if py.exists() else [("venv", [base, "-m", "venv", str(venv)])]
    steps += [("lock", [str(py), "-m", "pip", "install", "--disable-pip-version-check", "--no-input",
                        "--require-hashes", "-r", str(LOCK)]),
              ("rotref", [str(py), "-m", "pip", "install", "-qq", "--disable-pip-version-check", "--no-input",
                          "--no-deps", "--no-build-isolation", "-e", str(ROOT)])]
    say(f"python {version}: setting up {venv.relative_to(ROOT)} from {base} and environment.lock "
        f"(logs: {logs.relative_to(ROOT)}/venv-{version}-*.log)")
    for step, cmd in steps:
        log = logs / f"venv-{version}-{step}.log"
        code, _, _ = _run(cmd, env, log)
        if code != 0:
            return None, f"venv setup failed at {step} (exit {code}; {log.relative_to(ROOT)})", time.monotonic() - t0
    stamp.touch()
    return str(py), "", time.monotonic() - t0


def probe(python: str, kernel: str) -> Probe:
    """Start ``python`` with OPENBLAS_CORETYPE=``kernel`` and one tiny SVD in numpy and in scipy."""
    env = child_env(kernel, 1, verbose=True)
    try:
        proc = subprocess.run([python, "-c", PROBE_CODE], cwd=ROOT, env=env, capture_output=True, text=True,
                              timeout=120, stdin=subprocess.DEVNULL)
    except (OSError, subprocess.SubprocessError) as exc:
        return Probe(kernel, False, (), f"probe did not run: {exc}")
    return parse_probe(kernel, proc.returncode, proc.stderr)


def run_check(lane: Lane, python: str, version: str, check: str, expected: Probe | None,
              timeout: float | None = None) -> Result:
    """Run one check in one lane; its log goes to ``.cache/platforms/logs/``."""
    env = child_env(lane.kernel, lane.threads, verbose=True)
    safe = re.sub(r"[^A-Za-z0-9.]+", "_", lane.name)
    code, text, seconds = _run([python, *CHECKS[check]], env, OUT / "logs" / f"{safe}-{check}.log", timeout)
    seen = cores_in(text)
    note = ""
    if seen:
        kernel = "+".join(seen)
        if expected is not None and expected.cores and seen != expected.cores:
            note = f"probe said {expected.core}"
    else:
        kernel = f"{expected.core} (probe)" if expected is not None else "?"
    return Result(lane, version, kernel, check, code, seconds, excerpt(check, text), note)


# ---- the command ---------------------------------------------------------------------------------

def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8").splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _load() -> str:
    try:
        return "{:.1f}, {:.1f}, {:.1f}".format(*os.getloadavg())
    except OSError:
        return "?"


def parse_args(argv: list[str]) -> argparse.Namespace:
    """The command line of ``python -m rotref._platforms``; a bad option raises ValueError."""
    parser = ArgumentParser(
        prog="python -m rotref._platforms",
        description="Run reproduce --check, the peers chapter and the vectors self-check in a matrix of lanes:\n"
                    "OpenBLAS kernels (OPENBLAS_CORETYPE), BLAS threads (OPENBLAS_NUM_THREADS) and Pythons\n"
                    "(venvs from environment.lock under .cache/platforms). Summary: .cache/platforms/summary.md.",
        examples=("python -m rotref._platforms                  # the default matrix (make test-platforms)",
                  "python -m rotref._platforms --list           # probe the kernels, print the lanes, run nothing",
                  "python -m rotref._platforms --kernels native,Prescott --threads 1 --pythons ''",
                  "python -m rotref._platforms --lane current:Prescott:2 --lane 3.13:native:1 --checks vectors"),
        exit_codes={0: "every check that ran passed", 1: "a check failed, or a Python's venv could not be set up",
                    2: "bad option (one line on stderr)"})
    parser.add_argument("--kernels", default=",".join(DEFAULT_KERNELS), metavar="K1,K2",
                        help="candidate kernels, in order ('native' = OPENBLAS_CORETYPE unset; default %(default)s)")
    parser.add_argument("--other-kernels", type=int, default=DEFAULT_OTHER_KERNELS, metavar="N",
                        help="run native and the first N accepted candidates that select a kernel of their own "
                             "(0: all; default %(default)s)")
    parser.add_argument("--threads", default=",".join(map(str, DEFAULT_THREADS)), metavar="T1,T2",
                        help="OPENBLAS_NUM_THREADS values for the current Python (default %(default)s)")
    parser.add_argument("--pythons", default=",".join(DEFAULT_PYTHONS), metavar="X.Y,...",
                        help="other Pythons, native kernel, 1 thread, each in .cache/platforms/venv-X.Y "
                             "(default %(default)s; '' for none)")
    parser.add_argument("--checks", default=",".join(CHECKS), metavar="C1,C2",
                        help=f"checks per lane, of {', '.join(CHECKS)} (default: all)")
    parser.add_argument("--lane", action="append", default=[], metavar="PY:KERNEL:THREADS",
                        help="run exactly these lanes instead of the matrix (repeatable; PY is 'current' or X.Y)")
    parser.add_argument("--time-budget", type=float, default=0.0, metavar="SECONDS",
                        help="start no check that would end after this many seconds (estimated from "
                             "ESTIMATE), list those as not run, and stop one still running then (exit 124, a "
                             "failure); 0: no limit")
    parser.add_argument("--list", action="store_true", help="probe the kernels and print the lanes; run no check")
    parser.add_argument("--summary", default=str(SUMMARY), metavar="FILE",
                        help="where to write the Markdown summary (default: .cache/platforms/summary.md)")
    args = parser.parse_args(argv)
    args.kernels = split_list(args.kernels)
    args.checks = split_list(args.checks)
    args.pythons = split_list(args.pythons)
    bad = [c for c in args.checks if c not in CHECKS]
    if bad or not args.checks:
        parser.error(f"--checks: unknown {bad[0]!r}" if bad else "--checks: none given")
    try:
        args.threads = [int(t) for t in split_list(args.threads)]
        args.lane = [parse_lane(x) for v in args.lane for x in split_list(v)]
    except ValueError as exc:
        parser.error(str(exc))
    if any(t < 1 for t in args.threads) or (not args.threads and not args.lane):
        parser.error("--threads: positive integers")
    for p in args.pythons:
        try:
            check_version(p)
        except ValueError as exc:
            parser.error(f"--pythons: {exc}")
    if args.other_kernels < 0:
        parser.error("--other-kernels: 0 or more")
    if not args.kernels and not args.lane:
        parser.error("--kernels: none given")
    return args


def main(argv: list[str] | None = None) -> int:
    """``python -m rotref._platforms [options]``; see ``--help``."""
    try:
        args = parse_args(sys.argv[1:] if argv is None else argv)
    except ValueError as exc:
        print(f"python -m rotref._platforms: error: {exc}", file=sys.stderr)
        return 2
    t_start = time.monotonic()
    started = dt.datetime.now().astimezone()
    load_start = _load()
    OUT.mkdir(parents=True, exist_ok=True)

    def say(msg: str) -> None:
        print(f"test-platforms: {msg}", flush=True)

    notes: list[str] = []
    current = sys.executable
    current_version = platform.python_version()
    probes: dict[tuple[str, str], Probe] = {}

    def probed(python: str, kernel: str) -> Probe:
        if (python, kernel) not in probes:
            probes[python, kernel] = probe(python, kernel)
        return probes[python, kernel]

    say(f"machine: {_cpu_model()}, {os.cpu_count()} CPUs, load {load_start}; "
        f"current Python {current_version} ({current})")
    if args.lane:
        lanes = list(dict.fromkeys(args.lane))
    else:
        cand = list(dict.fromkeys(args.kernels))
        for k in cand:
            p = probed(current, k)
            say(f"probe kernel {k}: " + (f"accepted, OpenBLAS uses {p.core}" if p.accepted else f"skipped: {p.note}"))
        kernels, knotes = select_kernels(cand, {k: probes[current, k] for k in cand}, args.other_kernels)
        notes += knotes
        lanes = build_lanes(kernels, args.threads, args.pythons)
    say(f"{len(lanes)} lanes x {len(args.checks)} checks ({', '.join(args.checks)}): "
        + " ".join(lane.name for lane in lanes))
    if args.list:
        for n in notes:
            say(f"note: {n}")
        return 0

    results: list[Result] = []
    #: {python: (interpreter or None, version, why it is missing)}
    pythons: dict[str, tuple[str | None, str, str]] = {CURRENT: (current, current_version, "")}

    def over_budget(seconds: float) -> bool:
        return bool(args.time_budget) and time.monotonic() - t_start + seconds > args.time_budget

    def remaining() -> float | None:
        """Seconds left of --time-budget (a check still running then is stopped: exit 124)."""
        return max(args.time_budget - (time.monotonic() - t_start), 1.0) if args.time_budget else None

    for i, lane in enumerate(lanes, 1):
        tag = f"[{i}/{len(lanes)}] {lane.name}"
        if lane.python not in pythons:
            base = find_python(lane.python)
            if base is None:
                pythons[lane.python] = (None, "", "Python not found")
                notes.append(f"Python {lane.python}: NOT FOUND on this machine (pyenv versions, python{lane.python} "
                             "on PATH): its lanes were skipped")
            elif over_budget(ESTIMATE["venv"]):
                pythons[lane.python] = (None, python_version(base), "time budget")
                notes.append(f"Python {lane.python}: venv not set up: --time-budget {args.time_budget:.0f} s")
            else:
                exe, note, secs = ensure_venv(lane.python, base, say)
                version = python_version(exe) if exe else python_version(base)
                pythons[lane.python] = (exe, version, "venv setup failed")
                if exe is None:
                    results.append(Result(lane, version, "-", "setup", 1, secs, [], note))
                    say(f"{tag}: {note}")
                elif secs:
                    notes.append(f"Python {lane.python}: venv {OUT.relative_to(ROOT)}/venv-{lane.python} set up "
                                 f"from {base} in {secs:.0f} s")
        exe, version, reason = pythons[lane.python]
        if exe is None:
            results += [Result(lane, version, "-", c, None, 0.0, [], reason) for c in args.checks]
            say(f"{tag}: skipped ({reason})")
            continue
        expected = probed(exe, lane.kernel)
        if not expected.accepted:
            notes.append(f"lane {lane.name}: skipped: {expected.note}")
            results += [Result(lane, version, "-", c, None, 0.0, [], "kernel not accepted") for c in args.checks]
            say(f"{tag}: skipped: {expected.note}")
            continue
        for check in args.checks:
            if over_budget(ESTIMATE[check]):
                results.append(Result(lane, version, expected.core, check, None, 0.0, [], "time budget"))
                say(f"{tag} python {version} kernel {expected.core} threads {lane.threads}: {check}: not run "
                    "(time budget)")
                continue
            say(f"{tag} python {version} kernel {expected.core} threads {lane.threads}: {check} ...")
            r = run_check(lane, exe, version, check, expected, timeout=remaining())
            results.append(r)
            say(f"{tag}: {check}: exit {r.status} in {r.seconds:.0f} s (kernel {r.kernel})"
                + (f"; {r.note}" if r.note else ""))
            for ln in r.excerpt:
                print(f"      {ln}", flush=True)

    if any(r.note == "time budget" for r in results):
        notes.append(f"--time-budget {args.time_budget:.0f} s: the checks marked 'time budget' were not run")
    total = time.monotonic() - t_start
    header = {"machine": f"{_cpu_model()}, {os.cpu_count()} CPUs, {platform.system()} {platform.machine()}",
              "started": started.strftime("%Y-%m-%d %H:%M %Z"),
              "load average (1, 5, 15 min)": f"{load_start} at the start, {_load()} at the end",
              "total time": f"{total:.0f} s ({total / 60:.1f} min)",
              "logs": f"{(OUT / 'logs').relative_to(ROOT)}/"}
    text = format_summary(results, notes, header)
    path = Path(args.summary)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    print("", flush=True)
    print(text, end="", flush=True)
    failed = [r for r in results if r.failed]
    skipped = sum(r.status is None for r in results)
    say(f"{'FAILED' if failed else 'passed'}: {len(failed)} of {len(results) - skipped} checks failed"
        + (f", {skipped} not run (see the notes)" if skipped else "") + f"; summary {path}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
