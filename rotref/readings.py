"""Readings: the named interpretations of what the paper leaves open, and the spaces they are searched in.

A *reading* is one choice for every open question of a stage (which control points, which sign of the
principal point, ...). The readings of a stage form its search *space*: every combination of its
options. The record chooses one reading per space (by a documented search, or by declaration) and
says why. This module is the one home of both types and of the spaces of the photogrammetry stage and
of the record's focal-length readings; it imports nothing of rotref, so every layer may use it.

A reading's name is its options as text, ``key=value`` joined by ``;`` in the space's order
(``control=1-4;pp=minus;dist=none;axes=as_printed;f=table5;branch=front``); a space with one option
names its readings by the value alone (``fitted``). :meth:`Space.parse` inverts the name.

Adding a reading: add its value to the option of its space (below, or where a stage declares a space
over a library module's options: :data:`rotref.reproduce.circle.EQUAL_WEIGHT_SPACE` and
:data:`rotref.reproduce.circle.CLASSICAL_SPACE` take theirs from :mod:`rotref.circle`), and implement it
where the stage computes it. The searches, the notes' counts and the record's names follow.

Examples
--------
>>> r = RESECTION.reading(control="1-4+ab")
>>> r.name
'control=1-4+ab;pp=minus;dist=none;axes=as_printed;f=table5;branch=front'
>>> RESECTION.parse(r.name) == r
True
>>> [x.name for x in RECORD.readings()]
['common', 'stated', 'fitted']
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, replace
from typing import Any

__all__ = ["Reading", "Space", "RECORD", "FOCAL", "RESECTION", "INTERSECTION", "SPACES", "record_order"]


@dataclass(frozen=True)
class Reading:
    """One reading: its ``options`` (``(key, value)`` pairs in its space's order), the ``space`` it
    belongs to, whether the record ``chosen`` it and ``why``."""

    space: str
    options: tuple[tuple[str, str], ...]
    chosen: bool = False
    why: str = ""

    @property
    def name(self) -> str:
        """The reading as text (see the module docstring)."""
        if len(self.options) == 1 and self.options[0][0] == self.space:
            return self.options[0][1]
        return ";".join(f"{k}={v}" for k, v in self.options)

    def __getitem__(self, key: str) -> str:
        for k, v in self.options:
            if k == key:
                return v
        raise KeyError(f"reading of {self.space!r} has no option {key!r}")

    def get(self, key: str, default: str | None = None) -> str | None:
        """The value of option ``key``, or ``default``."""
        return dict(self.options).get(key, default)

    def as_dict(self) -> dict[str, str]:
        """The options as a dict."""
        return dict(self.options)

    def choose(self, why: str) -> Reading:
        """This reading marked as the record's choice, with the reason."""
        return replace(self, chosen=True, why=why)


@dataclass(frozen=True)
class Space:
    """A search space: the ``options`` of a stage, each with its searched values in order.

    ``labels`` are values an option may take outside the search (a record label such as ``f=fitted``:
    the fitted focal length, which no search chooses). ``default`` is the literal reading (the first
    value of every option unless given).
    """

    name: str
    options: tuple[tuple[str, tuple[str, ...]], ...]
    doc: str = ""
    labels: tuple[tuple[str, tuple[str, ...]], ...] = ()
    descriptions: tuple[tuple[str, str], ...] = ()
    """Short text of a reading, by name (for tables and plots: ``FOCAL.describe('fitted')``)."""

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(k for k, _ in self.options)

    def values(self, key: str) -> tuple[str, ...]:
        """The searched values of option ``key``."""
        for k, v in self.options:
            if k == key:
                return v
        raise ValueError(f"space {self.name!r} has no option {key!r}; options: {', '.join(self.keys)}")

    def reading(self, **options: Any) -> Reading:
        """The reading with ``options`` (the others at their first value); ValueError on an unknown one."""
        unknown = set(options) - set(self.keys)
        if unknown:
            raise ValueError(f"space {self.name!r} has no option {sorted(unknown)}; options: {', '.join(self.keys)}")
        extra = dict(self.labels)
        out = []
        for k, allowed in self.options:
            v = str(options.get(k, allowed[0]))
            if v not in allowed and v not in extra.get(k, ()):
                raise ValueError(f"{self.name}: {k} must be one of {allowed + extra.get(k, ())}, got {v!r}")
            out.append((k, v))
        return Reading(self.name, tuple(out))

    def readings(self, **fixed: Any) -> list[Reading]:
        """Every reading of the space (the product of the options, first option slowest), with the
        options in ``fixed`` held at the given value."""
        axes = [(k, (str(fixed[k]),) if k in fixed else v) for k, v in self.options]
        return [self.reading(**dict(zip([k for k, _ in axes], combo)))
                for combo in itertools.product(*[v for _, v in axes])]

    def parse(self, text: str) -> Reading:
        """The reading named ``text`` (:attr:`Reading.name`)."""
        if len(self.options) == 1 and self.options[0][0] == self.name and "=" not in text:
            return self.reading(**{self.name: text})
        try:
            options = dict(kv.split("=", 1) for kv in text.split(";"))
        except ValueError:
            raise ValueError(f"{self.name}: {text!r} is not a reading name (key=value;...)") from None
        if set(options) != set(self.keys):
            raise ValueError(f"{self.name}: reading {text!r} must give exactly the options {self.keys}")
        return self.reading(**options)

    def describe(self, name: str) -> str:
        """The short text of the reading ``name`` (the name itself where none is declared)."""
        return dict(self.descriptions).get(name, name)

    def __len__(self) -> int:
        n = 1
        for _, v in self.options:
            n *= len(v)
        return n


_FOCAL_TEXT = (("stated", "f as stated (Table 5)"), ("fitted", "f fitted (Tables 8, 11)"))
RECORD = Space("reading", (("reading", ("common", "stated", "fitted")),), doc=(
    "The column ``reading`` of the record, in its order: ``common`` (the row depends on no fitted "
    "parameter), ``stated`` (the focal length as Table 5 states it, a rounded printed input), "
    "``fitted`` (the focal length fitted to the experiment's exterior-orientation table)."),
    descriptions=(("common", "no fitted parameter"),) + _FOCAL_TEXT)
"""The record's readings (column ``reading`` of ``data/reproduction.csv``), in the record's order."""

FOCAL = Space("reading", (("reading", ("stated", "fitted")),), doc=(
    "The focal-length readings: every row that depends on the focal length is recorded under both."),
    descriptions=_FOCAL_TEXT)
"""The readings of the rows that depend on the focal length (both are recorded; neither is chosen)."""

_RESECTION_OPTIONS = (
    ("control", ("1-4", "1-4+ab")),
    ("pp", ("minus", "plus", "none")),
    ("dist", ("none", "normalised", "mm")),
    ("axes", ("as_printed", "rotated")),
    ("f", ("table5", "swapped")),
    ("branch", ("front", "any")),
)
RESECTION = Space("resection", _RESECTION_OPTIONS, labels=(("f", ("fitted",)),), doc=(
    "Space resection of Tables 8 and 11 (see rotref.reproduce.photogrammetry): control points, "
    "principal-point sign of eq. 9, distortion correction, image axes, focal length of Table 5, branch."))
"""The resection readings (144); the first value of every option is the literal reading."""

INTERSECTION = Space("intersection", tuple((k, v) for k, v in _RESECTION_OPTIONS if k in ("pp", "dist", "axes"))
                     + (("f", ("table5",)),), labels=(("f", ("fitted",)),), doc=(
    "Forward intersection of Tables 9 and 12 from the printed exterior orientation: it needs neither "
    "control points nor a branch, and swapping the focal length is already rejected by resection."))
"""The intersection readings (18)."""

SPACES = {s.name: s for s in (RESECTION, INTERSECTION)} | {"reading": RECORD}
"""Every space declared here, by name."""


def record_order(reading: str) -> int:
    """Position of a record reading in the record's order (``common``, ``stated``, ``fitted``)."""
    names = [r.name for r in RECORD.readings()]
    if reading not in names:
        raise ValueError(f"reading must be one of {tuple(names)}, got {reading!r}")
    return names.index(reading)
