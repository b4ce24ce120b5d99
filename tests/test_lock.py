"""The lock (environment.lock) pins every direct dependency at the version environment.txt asks for,
pins the build tools, and pins everything with hashes, so `make` installs the same files every time."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PIN = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==([^\s;\\]+)")


def canonical(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def pins(path: Path) -> dict:
    """``{name: version}`` of the ``name==version`` lines of a requirements file (comments skipped)."""
    out = {}
    for line in path.read_text(encoding="utf-8").splitlines():
        line = line.split("#", 1)[0].strip()
        if not line or line.startswith("--"):
            continue
        m = PIN.match(line)
        assert m, f"{path.name}: not an exact pin: {line!r}"
        out.setdefault(canonical(m[1]), set()).add(m[2])
    return out


def lock_entries():
    """``[(name, version, marker, hashes)]`` of environment.lock (continuation lines joined)."""
    text = (ROOT / "environment.lock").read_text(encoding="utf-8")
    entries = []
    for block in re.split(r"\n(?=[A-Za-z0-9])", text):
        logical = re.sub(r"\\\n\s*", " ", block).splitlines()[0] if block.strip() else ""
        if not logical or logical.startswith("#"):
            continue
        m = re.match(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==(\S+)\s*(?:;\s*(.*?))?\s*((?:--hash=\S+\s*)*)$", logical)
        assert m, f"environment.lock: unexpected line {logical!r}"
        entries.append((canonical(m[1]), m[2], m[3] or "", re.findall(r"--hash=sha256:([0-9a-f]{64})", m[4])))
    return entries


def test_lock_has_every_direct_pin_at_the_same_version():
    locked = {}
    for name, version, _, _ in lock_entries():
        locked.setdefault(name, set()).add(version)
    for source in ("environment.txt", "environment-build.txt"):
        for name, versions in pins(ROOT / source).items():
            assert name in locked, f"{name} of {source} is not in environment.lock (run make lock)"
            assert locked[name] == versions, f"{name}: {source} pins {versions}, the lock {locked[name]} (run make lock)"


def test_build_tools_are_locked():
    names = {name for name, *_ in lock_entries()}
    assert {"pip", "setuptools", "wheel"} <= names


def test_every_entry_pinned_with_hashes_one_version_per_package():
    entries = lock_entries()
    assert len(entries) > 50
    for name, version, marker, hashes in entries:
        assert hashes, f"{name}=={version} has no hash"
    names = [name for name, *_ in entries]
    # `make lock` resolves with uv's fork strategy "fewest": one version of each package for all Pythons
    assert len(names) == len(set(names)), sorted({n for n in names if names.count(n) > 1})


def test_every_entry_applies_alike_on_python_311_312_313():
    # one lock serves Python 3.11, 3.12 and 3.13: a marker may select a platform, but on any one
    # platform it must say the same for every supported Python
    from packaging.markers import Marker

    versions = ("3.11.0", "3.11.7", "3.12.0", "3.12.8", "3.13.0", "3.13.5")
    for name, version, marker, _ in lock_entries():
        if not marker:
            continue
        answers = {Marker(marker).evaluate({"python_version": v.rsplit(".", 1)[0], "python_full_version": v})
                   for v in versions}
        assert len(answers) == 1, f"{name}=={version} ; {marker} differs between Python versions"
