"""The paper's printed numbers: Tables 1-21 and the facts stated outside the tables.

Every table lives in ``data/paper/tableNN.csv`` with its cells kept as the printed text, so that the
printed precision of each number is known. Units are in the column names (or, where a table's rows
carry different units, in the row labels). ``data/paper/tables.csv`` indexes the tables, and
``data/paper/facts.csv`` holds the facts the reproduction needs that are stated (or inferred) in the
paper's prose.

Examples
--------
>>> from rotref.paper import table, printed, decimals
>>> table(9).loc["A", "X (mm)"]
375.597
>>> printed(5).loc["f_1 (mm)", "Numerical value"]
'57.30'
>>> int(decimals(5).loc["f_1 (mm)", "Numerical value"])
2

One experiment's facts as typed, frozen data (:func:`experiment`):

>>> from rotref.paper import experiment
>>> e = experiment("verification")
>>> e.tables.orientation, str(e.focal_length.text), float(e.cameras[0].position[0])
(8, '57.30', 3597.183)
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

DATA_DIR = Path(__file__).resolve().parent.parent / "data"
PAPER_DIR = DATA_DIR / "paper"
TABLE_NUMBERS = tuple(range(1, 22))

__all__ = ["DATA_DIR", "PAPER_DIR", "TABLE_NUMBERS", "EXPERIMENTS", "DISTORTION_KEYS", "table_path", "printed",
           "table", "decimals", "half_units", "tables", "facts", "fact", "Printed", "Camera", "Tables",
           "Estimate", "Experiment", "experiment", "Layout", "Vector"]


def _check_number(n: Any) -> int:
    try:
        ok = int(n) == n and int(n) in TABLE_NUMBERS
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ValueError(
            f"unknown table {n!r}: the paper has Tables {TABLE_NUMBERS[0]}-{TABLE_NUMBERS[-1]}"
        )
    return int(n)


def table_path(n: int) -> Path:
    """Path of the CSV file holding Table ``n``."""
    return PAPER_DIR / f"table{_check_number(n):02d}.csv"


@lru_cache(maxsize=None)
def _printed_cached(n: int) -> pd.DataFrame:
    path = table_path(n)
    frame = pd.read_csv(path, dtype=str, keep_default_na=False, encoding="utf-8")
    if frame.shape[1] < 2:
        raise ValueError(f"{path.name}: expected a label column and at least one value column")
    frame = frame.set_index(frame.columns[0])
    if frame.index.has_duplicates:
        raise ValueError(f"{path.name}: duplicate row labels {list(frame.index[frame.index.duplicated()])}")
    for column in frame.columns:
        for label, cell in frame[column].items():
            try:
                float(cell)
            except ValueError:
                raise ValueError(
                    f"{path.name}: cell ({label!r}, {column!r}) = {cell!r} is not a number"
                ) from None
    return frame


def printed(n: int) -> pd.DataFrame:
    """Table ``n`` with every cell as its printed string (trailing zeros kept, no units).

    Parameters
    ----------
    n : int
        Table number, 1-21.

    Returns
    -------
    pandas.DataFrame
        Index: the printed row labels in printed order (named after the printed header of the label
        column, or ``label`` where the paper prints none); columns in printed order, units in the
        names.

    Raises
    ------
    ValueError
        If ``n`` is not a table of the paper.
    """
    return _printed_cached(_check_number(n)).copy()


def table(n: int) -> pd.DataFrame:
    """Table ``n`` as floats, same labels as :func:`printed`."""
    return printed(n).astype(float)


def decimals(n: int) -> pd.DataFrame:
    """Number of printed decimal digits of every cell of Table ``n`` (0 for integers)."""
    return printed(n).map(lambda s: len(s.split(".")[1]) if "." in s else 0).astype(int)


def half_units(n: int) -> pd.DataFrame:
    """Half a unit of the last printed digit of every cell of Table ``n`` (the rounding half-width)."""
    return decimals(n).map(lambda d: 0.5 * 10.0 ** (-d))


def tables() -> pd.DataFrame:
    """The table index: caption (in our words), experiment, units and transcription remarks."""
    return pd.read_csv(PAPER_DIR / "tables.csv", dtype={"table": int}, keep_default_na=False).set_index("table")


def facts() -> pd.DataFrame:
    """Facts stated or inferred outside the tables, with their source and, if inferred, how."""
    return pd.read_csv(PAPER_DIR / "facts.csv", dtype=str, keep_default_na=False).set_index("name")


def fact(name: str) -> float | str:
    """Value of one fact of ``data/paper/facts.csv``: a float where numeric, else the text.

    Raises
    ------
    ValueError
        If ``name`` is not a known fact (the message lists the known ones).
    """
    known = facts()
    if name not in known.index:
        raise ValueError(f"unknown fact {name!r}; known facts: {', '.join(known.index)}")
    value = known.loc[name, "value"]
    try:
        return float(value)
    except ValueError:
        return value


# ---------------------------------------------------------------------------------------------------
# one experiment's facts, typed

EXPERIMENTS = ("verification", "engineering")
"""The paper's two experiments (Section III): the verification model and the engineering prototype."""
DISTORTION_KEYS = ("k1", "k2", "q1", "q2", "s1", "s2")
"""Table 4's distortion coefficients in printed order (eqs. 10-11)."""
_TABLE4_ROWS = {"k1": "k_1", "k2": "k_2", "q1": "q_1", "q2": "q_2", "s1": "s_1", "s2": "s_2"}
_XYZ = ("X (mm)", "Y (mm)", "Z (mm)")
_ANGLES = ("ψ (rad)", "ω (rad)", "κ (rad)")


def _frozen(a: Any) -> np.ndarray:
    out = np.array(a, dtype=float)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class Printed:
    """Printed numbers of one block of a table: values, their printed text and rounding half-widths.

    ``values`` (float), ``text`` (the printed strings) and ``half_units`` (half a unit of each last
    printed digit) share one shape; ``labels`` are the printed row labels of the leading axis.
    """

    labels: tuple[str, ...]
    values: np.ndarray
    text: np.ndarray
    half_units: np.ndarray


def _block(n: int, rows: list[str] | tuple[str, ...], columns: list[str] | tuple[str, ...]) -> Printed:
    pr = printed(n).loc[list(rows), list(columns)]
    return Printed(labels=tuple(rows), values=_frozen(pr.astype(float).to_numpy()),
                   text=pr.to_numpy(dtype=str), half_units=_frozen(half_units(n).loc[list(rows), list(columns)]))


@dataclass(frozen=True, eq=False)
class Camera(Mapping):
    """One oriented photo (eq. 9): exterior and interior orientation and distortion.

    ``position`` (3,) mm; ``angles`` (phi, omega, kappa) rad; ``focal_length`` mm; ``principal_point``
    (Δx, Δy) mm (it enters eq. 9 with a reading's sign); ``distortion`` the coefficients of
    :data:`DISTORTION_KEYS`. Also a read-only mapping with these keys, for functions that take a
    camera as a mapping (:func:`rotref.photogrammetry.intersect`, :func:`rotref.weighting.bisector_offsets`).
    """

    position: np.ndarray
    angles: np.ndarray
    focal_length: float
    principal_point: np.ndarray
    distortion: Mapping[str, float]

    _KEYS = ("position", "angles", "focal_length", "principal_point", "distortion")

    def __getitem__(self, key: str) -> Any:
        if key not in self._KEYS:
            raise KeyError(key)
        return getattr(self, key)

    def __iter__(self) -> Iterator[str]:
        return iter(self._KEYS)

    def __len__(self) -> int:
        return len(self._KEYS)

    def with_focal_length(self, focal_length: float) -> Camera:
        """The same camera with another focal length (mm)."""
        return Camera(self.position, self.angles, float(focal_length), self.principal_point, self.distortion)


def camera(position: Any, angles: Any, focal_length: float, principal_point: Any,
           distortion: Mapping[str, float] | None = None) -> Camera:
    """A :class:`Camera` from array-likes (copied as float arrays; ``distortion`` default none)."""
    return Camera(np.asarray(position, dtype=float), np.asarray(angles, dtype=float), float(focal_length),
                  np.asarray(principal_point, dtype=float), dict(distortion or {}))


@dataclass(frozen=True)
class Tables:
    """Which printed table holds which fact of one experiment (``start``: the printed equal-weight
    centre the weighted loop starts from, ``None`` where it is not printed)."""

    control: int
    images: int
    orientation: int
    points: int
    classical: int
    equal_weight: int
    weights: int
    results: int
    summary: int
    start: int | None


@dataclass(frozen=True)
class Estimate:
    """A fitted parameter as committed in ``data/fitted_parameters.csv``: value and standard error (mm),
    the table it was fitted to, its chi-square statistic, degrees of freedom, p-value and label."""

    parameter: str
    value: float
    standard_error: float
    fitted_to: int
    numbers: int
    dof: int
    statistic: float
    p_value: float
    label: str


@dataclass(frozen=True, eq=False)
class Experiment:
    """One experiment of Section III as printed: its tables, cameras, points and stated values.

    ``control`` (Table 1/2: control points 1-4 and pointer points a, b, mm), ``control_images`` and
    ``test_images`` (Table 6/7, (n, 2 photos, 2) mm), ``test_points`` (Table 9/12), ``orientation``
    (Table 8/11, rows X, Y, Z, ψ, ω, κ by photo), ``focal_length`` (Table 5's value for this
    experiment, Section III-A-2) and ``other_focal_length`` (the other row of Table 5),
    ``principal_point`` and ``distortion`` (Table 4, printed order), ``cameras`` (the printed cameras:
    Table 8/11 with Tables 4-5), ``true_radius`` (mm, a fact) and ``fitted_focal_length`` (the
    committed :class:`Estimate`, or ``None`` before the record has been written).
    """

    name: str
    tables: Tables
    focal_parameter: str
    focal_length: Printed
    other_focal_length: Printed
    principal_point: Printed
    distortion: Printed
    control: Printed
    control_images: Printed
    test_images: Printed
    test_points: Printed
    orientation: Printed
    cameras: tuple[Camera, Camera]
    true_radius: float
    fitted_focal_length: Estimate | None

    @property
    def test_labels(self) -> tuple[str, ...]:
        """The test points' labels in the image table (A-D; DA-DD)."""
        return self.test_images.labels

    def distortion_coefficients(self) -> dict[str, float]:
        """Table 4's coefficients as a dict keyed by :data:`DISTORTION_KEYS`."""
        return dict(zip(DISTORTION_KEYS, map(float, self.distortion.values[:, 0])))

    def control_labels(self, labels: Any = None) -> tuple[str, ...]:
        """``labels`` checked against the control points (default all of them)."""
        labels = self.control.labels if labels is None else tuple(labels)
        unknown = [x for x in labels if x not in self.control.labels]
        if unknown:
            raise ValueError(f"{self.name}: unknown control points {unknown}; known {self.control.labels}")
        return labels

    def control_points(self, labels: Any = None) -> np.ndarray:
        """Object coordinates (n, 3) mm of the control points ``labels`` (Table 1/2)."""
        idx = [self.control.labels.index(x) for x in self.control_labels(labels)]
        return self.control.values[idx]

    def control_image_points(self, labels: Any = None) -> np.ndarray:
        """Image points (n, 2 photos, 2) mm of the control points ``labels`` (Table 6/7)."""
        idx = [self.control.labels.index(x) for x in self.control_labels(labels)]
        return self.control_images.values[idx]


_TABLES = {
    "verification": Tables(control=1, images=6, orientation=8, points=9, classical=10, equal_weight=14,
                           weights=16, results=17, summary=20, start=14),
    "engineering": Tables(control=2, images=7, orientation=11, points=12, classical=13, equal_weight=15,
                          weights=18, results=19, summary=21, start=None),
}
_FOCAL_ROWS = {"verification": ("f_1 (mm)", "f_2 (mm)"), "engineering": ("f_2 (mm)", "f_1 (mm)")}


def _fitted(name: str, parameter: str) -> Estimate | None:
    path = DATA_DIR / "fitted_parameters.csv"
    if not path.exists():
        return None
    rows = pd.read_csv(path, dtype=str, keep_default_na=False)
    sel = rows[(rows["experiment"] == name) & (rows["parameter"] == parameter)]
    if sel.empty:
        return None
    r = sel.iloc[0]
    return Estimate(parameter=parameter, value=float(r["fitted_value (mm)"]),
                    standard_error=float(r["standard_error (mm)"]),
                    fitted_to=int(r["fitted_to"].removeprefix("Table ")), numbers=int(r["numbers"]),
                    dof=int(r["dof"]), statistic=float(r["statistic"]), p_value=float(r["p_value"]),
                    label=r["label"])


@lru_cache(maxsize=None)
def experiment(name: str) -> Experiment:
    """The printed facts of one experiment (``verification`` or ``engineering``) as an :class:`Experiment`.

    Raises
    ------
    ValueError
        If ``name`` is not one of :data:`EXPERIMENTS`.
    """
    if name not in _TABLES:
        raise ValueError(f"experiment must be one of {EXPERIMENTS}, got {name!r}")
    t = _TABLES[name]
    own, other = _FOCAL_ROWS[name]
    value = ["Numerical value"]
    f = _block(5, [own], value)
    pp = _block(4, ["Δx (mm)", "Δy (mm)"], value)
    dist = _block(4, [_TABLE4_ROWS[k] for k in DISTORTION_KEYS], value)
    image_rows = list(printed(t.images).index)
    control_rows = list(printed(t.control).index)
    if image_rows[:len(control_rows)] != control_rows:
        raise ValueError(f"Table {t.images} does not list Table {t.control}'s points first")
    test_rows = image_rows[len(control_rows):]

    image_columns = list(printed(t.images).columns)
    if len(image_columns) != 4:
        raise ValueError(f"Table {t.images} must have x and y in two photos (4 columns), got {image_columns}")

    def images(rows: list[str]) -> Printed:
        # the image table's own columns: x, y in the left photo, then in the right (Tables 6-7)
        b = _block(t.images, rows, image_columns)
        n = len(rows)
        return Printed(b.labels, _frozen(b.values.reshape(n, 2, 2)), b.text.reshape(n, 2, 2),
                       _frozen(b.half_units.reshape(n, 2, 2)))

    eo = _block(t.orientation, _XYZ + _ANGLES, list(printed(t.orientation).columns))
    pts = _block(t.points, list(printed(t.points).index), _XYZ)
    distortion = dict(zip(DISTORTION_KEYS, map(float, dist.values[:, 0])))
    cams = tuple(Camera(_frozen(eo.values[:3, k]), _frozen(eo.values[3:, k]), float(f.values[0, 0]),
                        _frozen(pp.values[:, 0]), distortion) for k in range(2))
    symbol = own.split(" ")[0]
    return Experiment(name=name, tables=t, focal_parameter=symbol,
                      focal_length=Printed((own,), _frozen(f.values[0, 0]), np.array(str(f.text[0, 0])),
                                           _frozen(f.half_units[0, 0])),
                      other_focal_length=_block(5, [other], value), principal_point=pp, distortion=dist,
                      control=_block(t.control, control_rows, ("x (mm)", "y (mm)", "z (mm)")),
                      control_images=images(control_rows), test_images=images(test_rows), test_points=pts,
                      orientation=eo, cameras=(cams[0], cams[1]),
                      true_radius=float(fact(f"{name}_true_radius")), fitted_focal_length=_fitted(name, symbol))


# ---------------------------------------------------------------------------------------------------
# named flat vectors (the inputs a propagation moves)

@dataclass(frozen=True)
class Layout:
    """Names and shapes of the parts of a flat parameter vector, in order.

    A propagation (:func:`rotref.reproduce.record.propagate`) moves a flat vector; a layout addresses
    its parts by name (``layout.get(x, "focal_length")``), never by position. Leading (batch) axes of
    ``x`` are kept.
    """

    parts: tuple[tuple[str, tuple[int, ...]], ...]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(n for n, _ in self.parts)

    @property
    def size(self) -> int:
        return sum(int(np.prod(s, dtype=int)) for _, s in self.parts)

    def slice(self, name: str) -> slice:
        """The flat positions of part ``name``."""
        i = 0
        for n, s in self.parts:
            k = int(np.prod(s, dtype=int))
            if n == name:
                return slice(i, i + k)
            i += k
        raise ValueError(f"no part {name!r} in the layout; parts: {', '.join(self.names)}")

    def shape(self, name: str) -> tuple[int, ...]:
        """The shape of part ``name``."""
        self.slice(name)  # raises on an unknown name
        return dict(self.parts)[name]

    def get(self, x: Any, name: str) -> np.ndarray:
        """Part ``name`` of ``x`` (..., size), shaped (..., *shape)."""
        x = np.asarray(x, dtype=float)
        if x.shape[-1] != self.size:
            raise ValueError(f"expected a vector of {self.size} values, got shape {x.shape}")
        return x[..., self.slice(name)].reshape(x.shape[:-1] + self.shape(name))

    def split(self, x: Any) -> dict[str, np.ndarray]:
        """Every part of ``x`` by name."""
        return {n: self.get(x, n) for n in self.names}

    def pack(self, **values: Any) -> np.ndarray:
        """The flat vector of the parts given by name (every part, shapes as declared)."""
        missing = set(self.names) - set(values)
        if missing or set(values) - set(self.names):
            raise ValueError(f"pack needs exactly the parts {self.names}, got {sorted(values)}")
        out = []
        for n, s in self.parts:
            v = np.asarray(values[n], dtype=float)
            if v.shape != s and v.size != int(np.prod(s, dtype=int)):
                raise ValueError(f"part {n!r} must have shape {s}, got {v.shape}")
            out.append(v.ravel())
        return np.concatenate(out) if out else np.zeros(0)


@dataclass(frozen=True, eq=False)
class Vector:
    """A flat vector of printed inputs with its rounding half-units and its :class:`Layout`."""

    layout: Layout
    values: np.ndarray
    half_units: np.ndarray

    @classmethod
    def of(cls, *parts: tuple[str, Any, Any]) -> Vector:
        """From ``(name, values, half_units)`` triples, in order (``half_units`` broadcast to the values)."""
        layout = Layout(tuple((n, np.shape(v)) for n, v, _ in parts))
        vals = {n: np.asarray(v, dtype=float) for n, v, _ in parts}
        halves = {n: np.broadcast_to(np.asarray(h, dtype=float), np.shape(v)) for n, v, h in parts}
        return cls(layout, layout.pack(**vals), layout.pack(**halves))

    def get(self, name: str) -> np.ndarray:
        """Part ``name`` of the values."""
        return self.layout.get(self.values, name)

    def replace(self, name: str, value: Any, half_unit: Any = 0.0) -> Vector:
        """A copy with part ``name`` set to ``value`` and its half units to ``half_unit`` (default exact)."""
        sl = self.layout.slice(name)
        v, h = self.values.copy(), self.half_units.copy()
        v[sl] = np.ravel(np.asarray(value, dtype=float))
        h[sl] = np.ravel(np.broadcast_to(np.asarray(half_unit, dtype=float), self.layout.shape(name)))
        return Vector(self.layout, v, h)
