"""Figures of the book's chapters, drawn from data that the stages of :mod:`rotref` compute.

Each function takes arrays or records (lengths in mm, image coordinates in image-plane mm, residuals in
pixels where named), draws one figure with matplotlib and returns the :class:`matplotlib.figure.Figure`.
No function computes a reproduction result: the numbers come from :mod:`rotref.reproduce`,
:mod:`rotref.study` and the stage modules, the figures only show them.

The figure is closed in :mod:`matplotlib.pyplot` before it is returned, so a notebook shows it once
(as the cell's value, or through ``myst_nb.glue``) and a test leaks no open figures.
"""

from __future__ import annotations

import functools
import re
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, ParamSpec, TypedDict

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.ticker import NullFormatter
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    from IPython.display import DisplayObject
    from matplotlib.typing import RcKeyType
    from pandas import DataFrame

__all__ = ["ESTIMATOR_STYLE", "test_fields", "focal_scan", "reprojection_residuals", "in_plane_fits",
           "weighting_construction", "centre_path", "radius_errors", "rmse_against_noise", "grid_efficiency",
           "heavy_tails", "verdict_bars", "short_arcs", "bench_speeds", "ErrorPanel", "error_overview", "weighted_error_readings",
           "STATUS_COLOURS", "scoreboard_bars", "joint_verdicts", "tolerance_ratios", "sensor_frames", "efficiency_heatmap",
           "METHOD_SKETCH", "method_sketch", "write_method_sketch", "equation_display", "equation_record_markdown",
           "prose_math", "READABLE", "WIDTH", "PHONE_COLUMN_PX", "EQUATION_TITLES", "equation_title", "PIPELINE_STYLE", "pipeline_against",
           "pipeline_heatmap"]

ESTIMATOR_STYLE: dict[str, tuple[str, str]] = {"paper_classical": ("tab:red", "-"), "paper_sphere_plane": ("tab:pink", ":"),
                   "paper_equal_weight": ("tab:orange", "-"), "paper_equal_weight_eq6": ("tab:brown", ":"),
                   "paper_weighted": ("tab:purple", "--"), "kasa": ("tab:olive", "-."), "pratt": ("tab:cyan", ":"),
                   "taubin": ("tab:gray", ":"), "hyper": ("tab:green", "--"), "geometric": ("tab:blue", "-")}
"""Colour and line style of each estimator of :data:`rotref.estimators.ESTIMATORS` (plus the weighted one)."""


WIDTH = 5.4
"""Width (in) of the book's figures. At 100 dpi a figure is 540 px wide: at 1280 px it is shown at its
own size in the column (about 740 px), and on a phone (390 px, a column of about 340 px) it shrinks by
no more than 0.63, so that :data:`READABLE`'s smallest text (12 pt, 16.7 px) still reads at 10.5 px.
Figures of two or more panels stack them (one column) rather than set them side by side."""

PHONE_COLUMN_PX = 340
"""The book's text column on a 390 px phone screen (px), where a figure is shown scaled to fit."""

READABLE: dict[RcKeyType, Any] = {"font.size": 13, "axes.titlesize": 13, "axes.labelsize": 13, "xtick.labelsize": 12,
            "ytick.labelsize": 12, "legend.fontsize": 12, "legend.frameon": False, "figure.dpi": 100,
            "savefig.dpi": 100}
"""Figure style for the book: figures :data:`WIDTH` wide at 100 dpi, every text at least 12 pt (16.7 px at
their own size, about 10.5 px on a phone), legends under the panels instead of over the data."""

_WIDE: dict[RcKeyType, Any] = {"font.size": 11, "axes.titlesize": 11, "axes.labelsize": 11, "xtick.labelsize": 10,
         "ytick.labelsize": 10, "legend.fontsize": 10}
"""Text sizes of the one wide figure (the front page's, 7.2 in, which must fit the first screen at 1280 px
beside the headline; its stacked twin is the one a phone shows)."""


_P = ParamSpec("_P")


def _readable(func: Callable[_P, Figure]) -> Callable[_P, Figure]:
    """Run a figure function under :data:`READABLE` (sizes are fixed when the texts are created)."""
    @functools.wraps(func)
    def wrapper(*args: _P.args, **kwargs: _P.kwargs) -> Figure:
        with plt.rc_context(READABLE):
            return func(*args, **kwargs)
    return wrapper


def _figure(**kwargs: Any) -> Figure:
    """A new pyplot figure, already closed in pyplot (it still draws and renders)."""
    fig = plt.figure(**kwargs)
    plt.close(fig)
    if kwargs.get("layout") == "constrained":  # stacked panels: room between one's x label and the next title
        fig.get_layout_engine().set(h_pad=0.1)  # type: ignore[union-attr, call-arg]
    return fig


def _legend_below(fig: Figure, axes: Sequence[Axes] | NDArray[np.object_], ncol: int = 3) -> None:
    """One legend for the whole figure, under the panels (needs the constrained layout)."""
    handles: list[Any] = []
    labels: list[str] = []
    seen: set[str] = set()
    for ax in np.atleast_1d(np.asarray(axes, dtype=object)).ravel():
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in seen and not lab.startswith("_"):
                seen.add(lab)
                handles.append(h)
                labels.append(lab)
    fig.legend(handles, labels, loc="outside lower center", ncol=ncol)


def _log_ticks(ax: Axes, values: Sequence[float]) -> None:
    ax.set_xticks(values, [f"{v:g}" for v in values])
    ax.xaxis.set_minor_formatter(NullFormatter())


# --- photogrammetry (Tables 8, 9, 11, 12) ---------------------------------------------------------------

@_readable
def test_fields(fields: Mapping[str, Mapping[str, Any]]) -> Figure:
    """Control points, pointer points, test points, cameras and rays of each test field in 3D.

    Parameters
    ----------
    fields : mapping
        ``{experiment: field}``; ``field["objects"]`` (6, 3) object coordinates in mm, control points
        1-4 then pointer points a, b (Table 1 or 2); ``field["points"]`` (n, 3) our intersected test
        points; ``field["cameras"]`` our resected cameras and ``field["printed_cameras"]`` those of
        Table 8 or 11, each a sequence of dicts with a ``"position"`` (3,) in mm (as returned by
        :func:`rotref.reproduce.photogrammetry.end_to_end` and ``printed_cameras``).

    Returns
    -------
    matplotlib.figure.Figure
        One 3D panel per experiment; rays are drawn from our cameras (blue circles) to the test points;
        printed cameras are orange squares.
    """
    fig = _figure(figsize=(WIDTH, 4.4 * len(fields) + 1.2), layout="constrained")
    for k, (experiment, f) in enumerate(fields.items()):
        ax = fig.add_subplot(len(fields), 1, k + 1, projection="3d")
        obj = np.asarray(f["objects"], float)
        pts = np.asarray(f["points"], float)
        ax.scatter(*obj[:4].T, c="k", marker="^", label="control 1-4")
        ax.scatter(*obj[4:].T, c="tab:purple", marker="^", label="pointer a, b")
        ax.scatter(*pts.T, c="tab:red", s=12, label="test points (ours)")
        for cam in f["cameras"]:
            ax.scatter(*cam["position"], c="tab:blue", marker="o")
            for X in pts:
                ax.plot(*np.stack([cam["position"], X]).T, c="tab:blue", lw=0.4)
        for cam in f["printed_cameras"]:
            ax.scatter(*cam["position"], c="tab:orange", marker="s")
        ax.set_xlabel("X (mm)")
        ax.set_ylabel("Y (mm)")
        ax.set_zlabel("Z (mm)")
        ax.set_title(experiment)
        ax.tick_params(labelsize=12)
    fig.axes[0].scatter([], [], c="tab:blue", marker="o", label="cameras (ours)")
    fig.axes[0].scatter([], [], c="tab:orange", marker="s", label="cameras (printed)")
    _legend_below(fig, fig.axes, ncol=2)
    return fig


@_readable
def focal_scan(focal_lengths: ArrayLike, misses: ArrayLike, printed_focal: float) -> Figure:
    """Largest test-point miss against the focal length used; the last entry is starred.

    Parameters
    ----------
    focal_lengths, misses : array_like, shape (m,)
        Trial focal lengths (mm) and the largest |ours - printed| of the test points (mm) with each
        (:func:`rotref.reproduce.photogrammetry.focal_scan`); the last pair is the implied focal length.
    printed_focal : float
        The printed focal length (mm), drawn as a dashed vertical line.
    """
    f, m = np.asarray(focal_lengths, float), np.asarray(misses, float)
    fig = _figure(figsize=(WIDTH, 3.6), layout="constrained")
    ax = fig.subplots()
    ax.plot(f[:-1], m[:-1], "o-")
    ax.plot(f[-1:], m[-1:], "r*", ms=12)
    ax.axvline(printed_focal, c="k", ls="--", lw=0.8)
    ax.set_xlabel("focal length used (mm)")
    ax.set_ylabel("max |ours - Table 9| (mm)")
    return fig


@_readable
def reprojection_residuals(reprojections: Mapping[str, Mapping[str, Any]]) -> Figure:
    """Bar chart of image residuals (pixels) per point, photo and axis, one panel per experiment.

    Parameters
    ----------
    reprojections : mapping
        ``{experiment: r}`` with ``r["labels"]`` (n,) point labels and ``r["residuals_pixels"]``
        (n, 2, 2) residuals [point, photo (left, right), axis (x, y)] in pixels, as returned by
        :func:`rotref.reproduce.photogrammetry.printed_reprojection`.
    """
    fig = _figure(figsize=(WIDTH, 3.0 * len(reprojections) + 0.9), layout="constrained")
    axes = np.atleast_1d(fig.subplots(len(reprojections), 1))
    width = 0.2
    for ax, (experiment, rep) in zip(axes, reprojections.items()):
        px, labels = np.asarray(rep["residuals_pixels"], float), list(rep["labels"])
        x = np.arange(len(labels))
        for k, side in enumerate(("left", "right")):
            for j, comp in enumerate("xy"):
                ax.bar(x + (2 * k + j - 1.5) * width, px[:, k, j], width, label=f"{side} {comp}")
        ax.set_xticks(x, labels)
        ax.set_ylabel("residual (pixels)")
        ax.set_title(experiment)
    _legend_below(fig, axes, ncol=4)
    return fig


# --- circle fits in the plane of the points (Tables 10, 13-15) -----------------------------------------

class PlanePanel(TypedDict):
    """One panel of :func:`in_plane_fits` (see there)."""

    geometry: Mapping[str, Any]
    title: str
    circles: Sequence[tuple[str, str, str]]
    centres: Sequence[str]


class _InsetPanel(PlanePanel, total=False):
    inset: bool


def _gap_inset(ax: Axes, g: Mapping[str, Any], circles: Sequence[tuple[str, str, str]]) -> None:
    """A zoom onto the first circles' rims next to point B, with the radial gap between them (mm)."""
    (c1, r1, s1), (c2, r2, s2) = circles[:2]
    centre = np.asarray(g["centres"][c1], float)
    R1, R2 = float(g["radii"][r1]), float(g["radii"][r2])
    p = np.asarray(g["points"], float)[1]
    u = (p - centre) / np.linalg.norm(p - centre)
    gap = abs(R1 - R2)
    h = 0.9 * gap + 0.5
    mid = centre + u * (R1 + R2) / 2
    # in the quadrant opposite to B as seen from the centre, away from the points
    axins = ax.inset_axes((0.04 if u[0] > 0 else 0.54, 0.04 if u[1] > 0 else 0.54, 0.42, 0.42))
    t = np.linspace(0, 2 * np.pi, 20000)
    for ckey, rkey, style in circles[:2]:
        c, r = np.asarray(g["centres"][ckey], float), float(g["radii"][rkey])
        axins.plot(c[0] + r * np.cos(t), c[1] + r * np.sin(t), style, lw=1.5)
    axins.plot(*p, "ko")
    a, b = centre + u * R2, centre + u * R1
    axins.annotate("", xy=tuple(a), xytext=tuple(b), arrowprops=dict(arrowstyle="<->", lw=1.2))
    tx, ty = mid + np.array([-u[1], u[0]]) * 0.25 * h
    axins.text(float(tx), float(ty), f"{gap:.1f} mm", ha="center", va="center", fontsize=12,
               bbox=dict(fc="white", ec="none", alpha=0.8))
    axins.set_xlim(mid[0] - h, mid[0] + h)
    axins.set_ylim(mid[1] - h, mid[1] + h)
    axins.set_aspect("equal")
    axins.tick_params(labelsize=8, labelleft=False, labelbottom=False)
    ax.indicate_inset_zoom(axins, edgecolor="0.3")


def _plane_panel(ax: Axes, g: Mapping[str, Any], title: str, circles: Sequence[tuple[str, str, str]],
                 centre_keys: Sequence[str], show_bisectors: bool) -> None:
    p = np.asarray(g["points"], float)
    ax.plot(p[:, 0], p[:, 1], "ko", zorder=5)
    for label, (x, y) in zip("ABCDEFGHIJ", p):
        ax.annotate(label, (x, y), textcoords="offset points", xytext=(6, 6))
    if show_bisectors:
        span = 1.3 * max(g["radii"].values())
        toward = np.asarray(g["centres"][centre_keys[0]], float)
        for m, d in zip(g["midpoints"], g["directions"]):
            d = d * np.sign((toward - m) @ d)  # draw each bisector towards the centre
            ax.plot([m[0] - 0.1 * span * d[0], m[0] + span * d[0]], [m[1] - 0.1 * span * d[1], m[1] + span * d[1]],
                    color="0.6", lw=0.8)
            ax.plot(*m, "s", color="0.4", ms=4)
    t = np.linspace(0, 2 * np.pi, 400)
    radii = []
    for ckey, rkey, style in circles:
        c, r = g["centres"][ckey], g["radii"][rkey]
        ax.plot(c[0] + r * np.cos(t), c[1] + r * np.sin(t), style, lw=1.2, label=rkey)
        kind = "dashed" if "--" in style else "dotted" if ":" in style else "dash-dot" if "-." in style else "solid"
        radii.append(f"{r:.3f} mm ({kind})")
    for key, marker in zip(centre_keys, "x+*^vD"):
        ax.plot(*g["centres"][key], marker, ms=9, label=f"centre: {key}")
    ax.set_aspect("equal")
    ax.set_xlabel("in-plane u (mm)")
    ax.set_ylabel("in-plane v (mm)")
    ax.set_title("\n".join([title] + [f"R = {r}" for r in radii]), fontsize=12)


@_readable
def in_plane_fits(panels: Sequence[PlanePanel], show_bisectors: bool = True) -> Figure:
    """Points, chord bisectors, centres and circles of each experiment in the plane of its points.

    Parameters
    ----------
    panels : sequence of mappings
        One panel each (one legend under all panels; each circle's radius is given in its panel's
        title, by line style): ``geometry`` (the dict of :func:`rotref.reproduce.circle.in_plane_geometry`:
        in-plane ``points``, ``midpoints`` and bisector ``directions``, named ``centres`` (2,) and
        ``radii``, all mm), ``title``, ``circles`` (sequence of ``(centre key, radius key, line
        style)``) and ``centres`` (keys of the centres to mark; the first also orients the bisectors);
        optional ``inset``: zoom onto the rims of the first two circles next to point B and mark the
        radial gap between them (mm).
    show_bisectors : bool
        Draw the perpendicular bisectors of adjacent chords (eq. 3) through the chord midpoints.
    """
    fig = _figure(figsize=(WIDTH, 5.6 * len(panels) + 1.6), layout="constrained")
    axes = np.atleast_1d(fig.subplots(len(panels), 1))
    for ax, p in zip(axes, panels):
        _plane_panel(ax, p["geometry"], p["title"], p["circles"], p["centres"], show_bisectors)
        if p.get("inset") and len(p["circles"]) >= 2:
            _gap_inset(ax, p["geometry"], p["circles"])
    _legend_below(fig, axes, ncol=1)
    return fig


# --- the weighted iteration (Tables 16-19) --------------------------------------------------------------

@_readable
def weighting_construction(measured: ArrayLike, ideal: ArrayLike, centre_image: ArrayLike, bisector: int) -> Figure:
    """The image-plane construction of eq. 14 for one bisector, under two readings of its direction.

    Parameters
    ----------
    measured, ideal : array_like, shape (n, 2)
        Measured image points (image-plane mm) and the distortion-free points (eqs. 12-13).
    centre_image : array_like, shape (2,)
        Image of the circle's centre (eq. 9), image-plane mm.
    bisector : int
        Index ``g`` of the chord between points ``g`` and ``g + 1``.

    Notes
    -----
    With ``h1``, ``H1`` the measured and ideal chord midpoints and ``o2`` the centre's image, ``o1`` is
    the point at distance ``|h1 o2|`` from ``h1`` along the ideal bisector direction, taken either as
    the shift ``H1 -> h1`` or as the perpendicular to the ideal chord; the thick segment ``|o1 o2|`` is
    the offset ``DOO`` of eq. 14, whose length is given in the legend.
    """
    a = np.asarray(measured, float)
    A = np.asarray(ideal, float)
    o2 = np.asarray(centre_image, float)
    g = int(bisector)
    h1 = 0.5 * (a[g] + a[g + 1])
    H1 = 0.5 * (A[g] + A[g + 1])
    L = np.linalg.norm(o2 - h1)
    chord = A[g + 1] - A[g]
    perpendicular = np.array([-chord[1], chord[0]])
    perpendicular *= np.sign(perpendicular @ (o2 - h1))

    fig = _figure(figsize=(WIDTH, 7.0), layout="constrained")
    ax = fig.subplots()
    ax.plot(*a[g:g + 2].T, "o-", color="tab:blue", label="measured $a, b$")
    ax.plot(*A[g:g + 2].T, "s--", color="tab:green", label="ideal $A, B$ (eqs. 12-13)")
    ax.plot(*h1, "o", color="tab:blue")
    ax.annotate("$h_1$", h1, xytext=(5, -12), textcoords="offset points")
    ax.plot(*H1, "s", color="tab:green")
    ax.annotate("$H_1$", H1, xytext=(5, 5), textcoords="offset points")
    ax.plot(*o2, "k*", ms=12, label="$o_2$: image of the centre (eq. 9)")
    ax.plot(*np.c_[h1, o2], "k:", lw=1)
    for name, direction, colour in ((r"distortion_shift ($H_1 \to h_1$)", h1 - H1, "tab:red"),
                                    ("ideal_perpendicular (to $AB$)", perpendicular, "tab:purple")):
        o1 = h1 + L * direction / np.linalg.norm(direction)
        ax.plot(*np.c_[h1, o1], "-", color=colour, lw=1)
        ax.plot(*np.c_[o1, o2], "-", color=colour, lw=3, alpha=0.6,
                label=f"$DOO$, {name}: {np.linalg.norm(o1 - o2):.3f} mm")
    ax.set_aspect("equal")
    ax.set_xlabel("x (image-plane mm)")
    ax.set_ylabel("y (image-plane mm)")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=1)
    return fig


@_readable
def centre_path(start: ArrayLike, paths: Mapping[str, ArrayLike], points: ArrayLike, normal: ArrayLike,
                start_label: str = "start") -> Figure:
    """Centres over the loops, in the plane of the points (left) and along its normal (right).

    Parameters
    ----------
    start : array_like, shape (3,)
        Starting centre (mm); every path is drawn relative to it and starts there.
    paths : mapping
        ``{label: centres}`` with ``centres`` of shape (k, 3) in mm, one row per loop.
    points : array_like, shape (n, 3)
        Fitting points (mm); the in-plane axis u is their first principal direction about their mean.
    normal : array_like, shape (3,)
        Unit normal of their plane; v = normal x u.
    start_label : str
        Legend entry of the starting centre.
    """
    start = np.asarray(start, float)
    pts = np.asarray(points, float)
    n = np.asarray(normal, float)
    u = np.linalg.svd(pts - pts.mean(axis=0))[2][0]
    v = np.cross(n, u)
    fig = _figure(figsize=(WIDTH, 8.2), layout="constrained")
    ax1, ax2 = fig.subplots(2, 1, height_ratios=(3, 2))
    k_max = 0
    for (label, centres), style in zip(paths.items(), ("o-", "s--", "^:", "v-.", "D-")):
        d = np.vstack([start, np.atleast_2d(centres)]) - start
        p = np.c_[d @ u, d @ v, d @ n]
        ax1.plot(p[:, 0], p[:, 1], style, label=label)
        ax2.plot(range(len(p)), p[:, 2], style, label=label)
        k_max = max(k_max, len(p))
    ax1.plot(0, 0, "k*", ms=12, label=start_label)
    ax1.set_xlabel("in-plane u (mm)")
    ax1.set_ylabel("in-plane v (mm)")
    ax1.set_aspect("equal", adjustable="datalim")  # the panel fills the width, the limits follow
    ax2.set_xticks(range(k_max), ["start"] + [f"loop {k}" for k in range(1, k_max)])
    ax2.set_ylabel("offset along the normal (mm)")
    _legend_below(fig, [ax1, ax2], ncol=2)
    return fig


# --- error comparison (Tables 20, 21; Figs. 18-19) -----------------------------------------------------

@_readable
def radius_errors(results: Mapping[str, Mapping[str, Any]], methods: Sequence[str],
                  figure_numbers: Sequence[int] = (18, 19), tables: Sequence[int] = (20, 21)) -> Figure:
    """Printed and recomputed absolute radius errors of each method, one panel per experiment.

    Parameters
    ----------
    results : mapping
        ``{experiment: r}`` with ``r["printed_errors"]`` and ``r["errors"]`` (one per method, mm) and
        ``r["true"]`` (mm), as returned by :func:`rotref.reproduce.circle.consistent_errors`.
    methods : sequence of str
        Method names, the bar labels.
    figure_numbers, tables : sequences of int
        The paper's figure and table of each experiment, for titles and legends.
    """
    fig = _figure(figsize=(WIDTH, 3.4 * len(results) + 0.8), layout="constrained")
    axes = np.atleast_1d(fig.subplots(len(results), 1))
    x = np.arange(len(methods))
    for ax, (experiment, r), fig_no, table in zip(axes, results.items(), figure_numbers, tables):
        ax.bar(x - 0.2, r["printed_errors"], 0.4, label="printed (Tables 20, 21)")
        ax.bar(x + 0.2, r["errors"], 0.4, label="radii consistent with the methods")
        ax.set_xticks(x, methods)
        ax.set_ylabel("absolute radius error (mm)")
        ax.set_title(f"{experiment} test, true R = {r['true']:g} mm\n(Table {table}, paper Fig. {fig_no})")
    _legend_below(fig, axes, ncol=1)
    return fig


# --- Monte Carlo study (rotref.study) --------------------------------------------------------------------

@_readable
def rmse_against_noise(summary: DataFrame, geometries: Mapping[str, Mapping[str, Any]], sigmas: Sequence[float]) -> Figure:
    """Radius RMSE against noise at each geometry, every estimator, with the CRB (thick grey).

    Parameters
    ----------
    summary : pandas.DataFrame
        Rows of :func:`rotref.study.paper_geometry_study` (``geometry``, ``sigma``, ``estimator``,
        ``rmse``, ``crb_std``; mm).
    geometries : mapping
        ``{name: g}`` of :func:`rotref.study.paper_geometries` (for ``radius`` and ``span_deg``).
    sigmas : sequence of float
        Noise levels (mm) for the x ticks.
    """
    fig = _figure(figsize=(WIDTH, 4.0 * len(geometries) + 2.2), layout="constrained")
    axes = fig.subplots(len(geometries), 1)
    for ax, (name, g) in zip(np.atleast_1d(axes), geometries.items()):
        sub = summary[summary.geometry == name]
        for k, (color, ls) in ESTIMATOR_STYLE.items():
            s = sub[sub.estimator == k]
            ax.plot(s.sigma, s.rmse, color=color, ls=ls, marker="o", ms=3, label=k)
        s = sub[sub.estimator == "geometric"]
        ax.plot(s.sigma, s.crb_std, color="black", lw=2, alpha=0.4, label="CRB")
        n = len(g["points"]) if "points" in g else len(g["angles"])
        ax.set(xscale="log", yscale="log", xlabel="noise σ (mm)", ylabel="RMSE of R (mm)",
               title=f"{name}\nR = {g['radius']:.0f} mm, {g['span_deg']:.0f} deg, {n} points")
        _log_ticks(ax, sigmas)
        ax.grid(alpha=0.3, which="both")
    _legend_below(fig, axes, ncol=2)
    return fig


@_readable
def grid_efficiency(grid: DataFrame, spans: Sequence[float], sigma: float = 1.0,
                    estimators: Sequence[str] | None = None) -> Figure:
    """Efficiency (RMSE over sqrt(CRB) of R, log scale) against the number of points, one panel per span.

    Panels are laid out two per row.

    Parameters
    ----------
    grid : pandas.DataFrame
        Rows of :func:`rotref.study.grid_study` (``sigma``, ``span_deg``, ``n``, ``estimator``,
        ``efficiency``).
    spans : sequence of float
        Arc spans (degrees), one panel each.
    sigma : float
        The noise level (mm) shown.
    estimators : sequence of str, optional
        Estimators drawn (default: those of :data:`ESTIMATOR_STYLE` present in ``grid``).
    """
    names = [k for k in ESTIMATOR_STYLE if k in set(grid.estimator)] if estimators is None else list(estimators)
    ncols = min(2, len(spans))
    nrows = -(-len(spans) // ncols)
    fig = _figure(figsize=(WIDTH, 2.8 * nrows + 2.0), layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrows, ncols, sharey=True, squeeze=False)).ravel()
    for ax in axes[len(spans):]:
        ax.set_visible(False)
    sub = grid[grid.sigma == sigma]
    for ax, span in zip(axes, spans):
        s = sub[sub.span_deg.round() == span]
        for k in names:
            color, ls = ESTIMATOR_STYLE[k]
            t = s[s.estimator == k]
            ax.plot(t.n, t.efficiency, color=color, ls=ls, marker="o", ms=3, label=k)
        ax.axhline(1.0, color="black", lw=0.8)
        ax.set(yscale="log", xlabel="points n", title=f"span {span} deg", ylim=(0.5, 300))
        ax.grid(alpha=0.3, which="both")
    for ax in axes[::ncols]:
        ax.set_ylabel("RMSE / √CRB of R")
    _legend_below(fig, axes[:len(spans)], ncol=2)
    return fig


HEAVY_TAIL_ESTIMATORS = ("geometric", "hyper", "kasa", "paper_equal_weight", "paper_classical")


@_readable
def heavy_tails(cells: DataFrame, sigmas: Sequence[float], title: str = "30 deg arc, 4 points",
                estimators: Sequence[str] = HEAVY_TAIL_ESTIMATORS) -> Figure:
    """RMSE-based and median-based efficiency against noise for one arc and number of points.

    Parameters
    ----------
    cells : pandas.DataFrame
        Rows of :func:`rotref.study.grid_study` for one span and ``n`` (``sigma``, ``estimator``,
        ``efficiency``, ``trimmed_efficiency``, ``robust_eff``).
    sigmas : sequence of float
        Noise levels (mm) for the x ticks.
    title : str
        Describes the cells, used in the panel titles.
    estimators : sequence of str
        Estimators drawn.

    Returns
    -------
    matplotlib.figure.Figure
        Left: RMSE (circles) and trimmed RMSE (crosses) over the CRB; right: median absolute error /
        0.6745 over the CRB.
    """
    fig = _figure(figsize=(WIDTH, 9.0), layout="constrained")
    axes = fig.subplots(2, 1)
    for k in estimators:
        color, ls = ESTIMATOR_STYLE[k]
        t = cells[cells.estimator == k]
        axes[0].plot(t.sigma, t.efficiency, color=color, ls=ls, marker="o", label=k)
        axes[0].plot(t.sigma, t.trimmed_efficiency, color=color, ls=ls, marker="x", alpha=0.5)
        axes[1].plot(t.sigma, t.robust_eff, color=color, ls=ls, marker="o", label=k)
    axes[0].set(xscale="log", yscale="log", xlabel="σ (mm)", ylabel="RMSE / √CRB\n(o; x: 5 %-trimmed)",
                title=f"{title}: RMSE")
    axes[1].set(xscale="log", yscale="log", xlabel="σ (mm)", ylabel="median |error| / 0.6745\nover √CRB",
                title=f"{title}: median-based")
    for ax in axes:
        ax.axhline(1.0, color="black", lw=0.8)
        ax.grid(alpha=0.3, which="both")
        _log_ticks(ax, sigmas)
        ax.yaxis.set_minor_formatter(NullFormatter())
    _legend_below(fig, axes, ncol=2)
    return fig


VERDICT_ESTIMATORS = ("paper_classical", "paper_sphere_plane", "paper_equal_weight", "paper_weighted", "kasa",
                      "hyper", "geometric")


@_readable
def verdict_bars(efficiency: DataFrame, trials: DataFrame, sigma: float = 1.0,
                 estimators: Sequence[str] = VERDICT_ESTIMATORS) -> Figure:
    """Bars of efficiency per estimator and geometry, with one Monte Carlo standard error.

    Parameters
    ----------
    efficiency : pandas.DataFrame
        Index estimators, one column per geometry (RMSE over sqrt(CRB) of R); the first column is drawn
        light, the second dark.
    trials : pandas.DataFrame
        Same shape, the number of draws behind each value; the standard error of an RMSE ratio is
        taken as ``value / sqrt(2 trials)``.
    sigma : float
        Noise level (mm), for the title.
    estimators : sequence of str
        Estimators drawn, in order.
    """
    labels = list(estimators)
    x = np.arange(len(labels))
    colours = [ESTIMATOR_STYLE[k][0] for k in labels]
    fig = _figure(figsize=(WIDTH, 4.8), layout="constrained")
    ax = fig.subplots()
    cols = list(efficiency.columns)
    width = 0.76 / len(cols)
    for j, name in enumerate(cols):
        e = efficiency[name].reindex(labels)
        err = e / np.sqrt(2 * trials[name].reindex(labels))
        ax.bar(x + (j - (len(cols) - 1) / 2) * width, e, width, yerr=err, capsize=2, label=f"{name} geometry",
               color=colours, alpha=0.55 + 0.4 * j / max(len(cols) - 1, 1), edgecolor="black")
    ax.axhline(1.0, color="black", lw=1)
    ax.set_xticks(x, [k.replace("paper_", "paper ").replace("_", " ") for k in labels], rotation=35, ha="right")
    ax.set(ylabel="RMSE / √CRB of R",
           title=f"σ = {sigma:g} mm, the paper's geometries\n(light: {cols[0]})")
    ax.grid(alpha=0.3, axis="y")
    return fig


@_readable
def short_arcs(short: DataFrame, column: str = "robust_eff") -> Figure:
    """Efficiency (``column`` of :func:`rotref.study.short_arc_study`, log scale) against the arc span
    (degrees, log), one line per estimator; 1 (thick grey) is the bound."""
    fig = _figure(figsize=(WIDTH, 6.4), layout="constrained")
    ax = fig.subplots()
    for k in dict.fromkeys(short.estimator):
        color, ls = ESTIMATOR_STYLE.get(k, ("black", "-"))
        t = short[short.estimator == k].sort_values("span_deg")
        ax.plot(t.span_deg, t[column], color=color, ls=ls, marker="o", ms=3, label=k)
    ax.axhline(1.0, color="0.5", lw=3, alpha=0.5)
    ax.set(xscale="log", yscale="log", xlabel="arc span (degrees)", ylabel="radius error scale / √CRB")
    ax.grid(True, which="both", alpha=0.3)
    _legend_below(fig, [ax], ncol=2)
    return fig


@_readable
def bench_speeds(doc: Mapping[str, Any]) -> Figure:
    """Fits per second against points per circle (log-log), every estimator and peer of a bench document
    (:func:`rotref.study.load_bench`): the project's estimators solid, the numpy batch Kasa thick dashed,
    per-fit loops dotted; the legend under the panel."""
    fig = _figure(figsize=(WIDTH, 11.0), layout="constrained")
    ax = fig.subplots()
    circles = doc["config"]["circles"]
    rows = [r for r in doc["rows"] if r["circles"] == circles]
    for m in dict.fromkeys(r["method"] for r in rows):
        at = sorted((r for r in rows if r["method"] == m), key=lambda r: r["n"])
        peer, kind = at[0]["peer"], at[0]["kind"]
        color, _ = ESTIMATOR_STYLE.get(m, ("black" if kind == "batch" else None, "-"))
        style = "-" if not peer else ("--" if kind == "batch" else ":")
        ax.plot([r["n"] for r in at], [r["fits_per_s"] for r in at], style, color=color, marker="o", ms=3,
                lw=2.5 if peer and kind == "batch" else 1.4, label=m)
    ax.set_xscale("log", base=2)
    ax.set_yscale("log")
    ax.set_xlabel("points per circle n")
    ax.set_ylabel(f"fits per second ({circles} circles)")
    ax.grid(True, which="both", alpha=0.3)
    _legend_below(fig, [ax], ncol=1)
    return fig


# --- equations (not a figure) -----------------------------------------------------------------------------

_TERM = r"-?(?:[A-Za-z_][\w.]*|\d[\w.]*|\((?:[^()]|\([^()]*\))*\))"
_SYMPY_EXPR = re.compile(rf"(?<![\w*^])({_TERM}(?:\s*(?:\*\*|\*|/|\s[-+]\s)\s*{_TERM})+)")
_CARET_TOKEN = re.compile(r"\S*\^\S*")


_METHODS = ("classical", "equal weight", "weighted")


class ErrorPanel(TypedDict):
    """One experiment of :func:`error_overview`: errors (mm) per method, in the order of :data:`_METHODS`."""

    title: str
    printed: Sequence[float]
    reading: Sequence[float]
    corrected: Sequence[float]
    low: Sequence[float]
    high: Sequence[float]


@_readable
def error_overview(panels: Sequence[ErrorPanel], stacked: bool = False) -> Figure:
    """Radius errors (mm) per method and experiment: as printed (Tables 20-21), under the reading that
    reproduces the printed tables, and with the method done right (the erratum), the latter with its range
    over the readings searched (``low`` to ``high``; equal to ``corrected`` where no reading is open).

    ``stacked``: the panels one above the other, :data:`WIDTH` wide (the phone's figure); else side by
    side, 7.2 in wide and 2.2 in high with smaller text (:data:`_WIDE`), the front page's figure at 1280 px."""
    with plt.rc_context({} if stacked else _WIDE):
        return _error_overview(panels, stacked)


def _error_overview(panels: Sequence[ErrorPanel], stacked: bool) -> Figure:
    if stacked:
        fig = _figure(figsize=(WIDTH, 2.6 * len(panels) + 1.0), layout="constrained")
        axes = fig.subplots(len(panels), 1, squeeze=False)[:, 0]
    else:
        fig = _figure(figsize=(7.2, 2.2), layout="constrained")
        axes = fig.subplots(1, len(panels), squeeze=False)[0]
    x = np.arange(len(_METHODS))
    for ax, p in zip(axes, panels):
        corrected = np.asarray(p["corrected"], float)
        low, high = np.asarray(p["low"], float), np.asarray(p["high"], float)
        ax.bar(x - 0.27, np.asarray(p["printed"], float), 0.25, color="0.35", label="printed")
        ax.bar(x, np.asarray(p["reading"], float), 0.25, color="tab:orange", label="reproducing reading")
        ax.bar(x + 0.27, corrected, 0.25, color="tab:blue", label="done right")
        spread = high > low
        ax.errorbar((x + 0.27)[spread], corrected[spread],
                    yerr=np.vstack([corrected - low, high - corrected])[:, spread], fmt="none", ecolor="k",
                    elinewidth=1.5, capsize=4, label="range over readings")
        ax.set_xticks(x, ["classical", "equal weight", "weighted"])
        ax.set_ylabel("radius error (mm)")
        ax.set_title(p["title"])
        ax.set_ylim(0, None)
    _legend_below(fig, axes, ncol=2 if stacked else 4)
    return fig


@_readable
def weighted_error_readings(by_reading: DataFrame) -> Figure:
    """The weighted method's error (mm) under every weighting reading of ``by_reading`` (the committed
    search ``weighted_errors``: columns ``<experiment>_<method> (mm)``), sorted, against the classical and
    equal-weight errors, one panel per experiment."""
    fig = _figure(figsize=(WIDTH, 6.4), layout="constrained")  # panels stacked: legible at 390 px
    axes = fig.subplots(2, 1)
    for ax, e in zip(axes, ("verification", "engineering")):
        w = np.sort(by_reading[f"{e}_weighted (mm)"].to_numpy(float))
        ax.plot(np.arange(1, len(w) + 1), w, ".", color="tab:purple", label="weighted, one reading each")
        ax.axhline(float(by_reading[f"{e}_classical (mm)"].iloc[0]), color="tab:red", label="classical (4 points)")
        ax.axhline(float(by_reading[f"{e}_equal (mm)"].iloc[0]), color="tab:orange", ls="--", label="equal weight")
        ax.set_xlabel("weighting reading (sorted by error)")
        ax.set_ylabel("radius error (mm)")
        ax.set_title(f"{e} test")
    _legend_below(fig, axes, ncol=1)
    return fig


STATUS_COLOURS: dict[str, str] = {"reproduced": "#1a9850", "within_rounding": "#a6d96a",
                                  "not_reproduced": "#f46d43", "contradicted": "#a50026"}
"""Colour of each status of the record in the book's pictures (green to red)."""


@_readable
def scoreboard_bars(counts: Mapping[str, DataFrame]) -> Figure:
    """Stacked bars of recomputed numbers per table and status, one panel per path: ``counts`` maps a
    panel title to a frame indexed by table number with one column per status (:data:`STATUS_COLOURS`)."""
    fig = _figure(figsize=(WIDTH, 1.6 + 2.2 * len(counts)), layout="constrained")  # narrow: legible at 390 px
    axes = fig.subplots(len(counts), 1, squeeze=False)[:, 0]
    for ax, (title, frame) in zip(axes, counts.items()):
        tables = [str(t) for t in frame.index]
        bottom = np.zeros(len(frame))
        for status, colour in STATUS_COLOURS.items():
            n = frame[status].to_numpy(float) if status in frame else np.zeros(len(frame))
            ax.bar(tables, n, bottom=bottom, color=colour, label=status.replace("_", " "))
            bottom += n
        ax.set_ylim(0, 1.08 * max(float(bottom.max()), 1.0))
        ax.set_ylabel("numbers")
        ax.set_xlabel("table of the paper")
        ax.set_title(title)
    _legend_below(fig, axes, ncol=2)
    return fig


@_readable
def joint_verdicts(verdicts: DataFrame, threshold: float = 0.01) -> Figure:
    """The joint verdict of every table, path and focal-length reading as its p-value on a log axis.

    ``verdicts``: the committed ``data/table_verdicts.csv`` (columns ``table``, ``path``, ``reading``,
    ``p_value`` as text, a bound ``<x`` where no draw of the count was as extreme). Bounds are drawn at
    the bound as open markers; ``threshold`` is the line below which a table is inconsistent.
    """
    fig = _figure(figsize=(WIDTH, 5.0), layout="constrained")
    ax = fig.subplots()
    tables = sorted({int(t) for t in verdicts["table"]})
    where = {t: k for k, t in enumerate(tables)}
    series = [("stage", ("fitted", "common"), "o", "tab:blue", "stage, fitted f (or no f)"),
              ("stage", ("stated",), "o", "tab:orange", "stage, stated f"),
              ("end_to_end", ("fitted",), "^", "tab:blue", "end to end, fitted f"),
              ("end_to_end", ("stated",), "^", "tab:orange", "end to end, stated f")]
    lowest = 1.0
    for k, (path, readings, marker, colour, label) in enumerate(series):
        sub = verdicts[(verdicts["path"] == path) & verdicts["reading"].isin(readings)]
        x = np.array([where[int(t)] + (k - 1.5) * 0.17 for t in sub["table"]])
        text = sub["p_value"].astype(str)
        bound = text.str.startswith("<").to_numpy()
        p = text.str.lstrip("<").astype(float).clip(lower=1e-300).to_numpy()
        lowest = min(lowest, float(p.min())) if len(p) else lowest
        ax.plot(x[~bound], p[~bound], marker, color=colour, ls="none", ms=7, label=label)
        ax.plot(x[bound], p[bound], marker, mfc="none", color=colour, ls="none", ms=7, mew=1.5)
    ax.axhline(threshold, color="k", ls="--", lw=1, label=f"inconsistent below p = {threshold:g}")
    ax.set_yscale("log")
    ax.set_ylim(lowest / 3, 2)
    ax.set_xticks(range(len(tables)), [str(t) for t in tables])
    ax.set_xlabel("table of the paper")
    ax.set_ylabel("joint p-value (open: upper bound)")
    _legend_below(fig, [ax], ncol=1)
    return fig


@_readable
def tolerance_ratios(rows: DataFrame, tables: Sequence[int] = (8, 9, 11, 12)) -> Figure:
    """Each printed number's miss in units of its tolerance (``abs_diff / tolerance``, log axis), one
    panel per table, both focal-length readings; 1 is the tolerance (below: within rounding).

    ``rows``: rows of the committed record (one path) with ``table``, ``row``, ``column``, ``reading``,
    ``abs_diff`` and ``tolerance`` (mm or rad, the same unit in both).
    """
    fig = _figure(figsize=(WIDTH, 2.6 * len(tables) + 0.8), layout="constrained")  # stacked: legible at 390 px
    axes = np.atleast_1d(fig.subplots(len(tables), 1)).ravel()
    def short(text: object) -> str:
        bare = re.sub(r"\s*\(.*?\)", "", str(text))
        return re.sub(r"(?i)^(left|right) photo$", lambda m: m.group(1)[0].upper(), bare)
    for ax, t in zip(axes, tables):
        sub = rows[rows["table"].astype(int) == t]
        labels: list[str] = []
        for reading, colour, marker in (("fitted", "tab:blue", "o"), ("stated", "tab:orange", "s")):
            r = sub[sub["reading"] == reading]
            if not len(r):
                continue
            ratio = r["abs_diff"].astype(float).to_numpy() / r["tolerance"].astype(float).to_numpy()
            labels = [f"{short(a)} {short(b)}" for a, b in zip(r["row"], r["column"])]
            ax.plot(np.arange(len(ratio)), np.clip(ratio, 1e-4, None), marker, color=colour, ms=6,
                    label=f"f {reading}")
        ax.axhline(1.0, color="k", ls="--", lw=1, label="tolerance")
        ax.set_yscale("log")
        ax.set_xticks(range(len(labels)), labels, rotation=90, fontsize=12)
        lo, hi = ax.get_ylim()
        ax.set_ylim(min(lo, 0.1), max(hi, 2.0))  # at least one decade each side of the tolerance
        ax.yaxis.set_minor_formatter(NullFormatter())
        ax.set_ylabel("|miss| / tolerance")
        ax.set_title(f"Table {t}")
    _legend_below(fig, axes, ncol=3)
    return fig


@_readable
def sensor_frames(images: Mapping[str, Mapping[str, ArrayLike]], width: float, height: float) -> Figure:
    """The image points of each photo inside the sensor frame, centred on the principal point (mm).

    ``images``: per photo title, ``{label: (x, y)}`` image coordinates (mm) as printed; ``width`` and
    ``height``: the sensor's long and short side (mm). The frame is drawn both ways, landscape (solid) and
    portrait (dashed), so that a point outside one of them shows (register entry P07).
    """
    n = len(images)
    cols = 2 if n > 1 else 1
    rows = -(-n // cols)
    fig = _figure(figsize=(WIDTH, 2.9 * rows + 1.0), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False).ravel())
    for ax, (title, points) in zip(axes, images.items()):
        ax.add_patch(plt.Rectangle((-width / 2, -height / 2), width, height, fill=False, lw=1.5, color="tab:blue",
                                   label="landscape frame"))
        ax.add_patch(plt.Rectangle((-height / 2, -width / 2), height, width, fill=False, lw=1.2, ls="--",
                                   color="tab:green", label="portrait frame"))
        xy = np.array([np.asarray(v, float) for v in points.values()])
        outside = (np.abs(xy[:, 0]) > width / 2) | (np.abs(xy[:, 1]) > height / 2)
        ax.plot(xy[~outside, 0], xy[~outside, 1], "ko", ms=5, label="inside the landscape frame")
        ax.plot(xy[outside, 0], xy[outside, 1], "o", color="tab:red", ms=7, label="outside the landscape frame")
        for label, (x, y) in zip(points, xy):
            ax.annotate(str(label), (x, y), textcoords="offset points", xytext=(4, 3), fontsize=12)
        ax.set_xlim(-width / 2 - 1, width / 2 + 1)
        ax.set_ylim(-width / 2 - 1, width / 2 + 1)
        ax.set_aspect("equal")
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ax.set_title(title)
    for ax in axes[n:]:
        ax.set_visible(False)
    _legend_below(fig, axes[:n], ncol=1)
    return fig


@_readable
def efficiency_heatmap(table: DataFrame, title: str = "", ylabel: str = "") -> Figure:
    """A table of efficiencies (rows: a grid cell such as (sigma, span); columns: estimators) as a heat
    map on a log colour scale, 1 (the bound) the lightest; ``table`` as a pivot of the Monte Carlo grid."""
    from matplotlib.colors import LogNorm

    values = table.to_numpy(float)
    fig = _figure(figsize=(WIDTH, 2.6 + 0.26 * len(table)), layout="constrained")
    ax = fig.subplots()
    finite = values[np.isfinite(values) & (values > 0)]
    top = max(float(finite.max()), 2.0) if finite.size else 2.0
    im = ax.imshow(np.where(np.isfinite(values), values, np.nan), aspect="auto", cmap="magma_r",
                   norm=LogNorm(vmin=1.0, vmax=top))
    ax.set_xticks(range(table.shape[1]), [str(c).replace("paper_", "paper ").replace("_", " ") for c in table.columns],
                  rotation=45, ha="right")
    rows = [", ".join(f"{v:g}" for v in (k if isinstance(k, tuple) else (k,))) for k in table.index]
    ax.set_yticks(range(len(rows)), rows)
    names = [n for n in (table.index.names or []) if n]
    ax.set_ylabel(ylabel or (", ".join(names) if names else "grid cell"))
    ax.set_xlabel("estimator")
    if title:
        ax.set_title(title)
    fig.colorbar(im, ax=ax, label="RMSE / CRB (1 = bound)", location="top", shrink=0.8)
    return fig


METHOD_SKETCH = "book/_static/method_geometry.svg"
"""Where :func:`write_method_sketch` puts the geometry sketch of the method chapter (``book/method.md``)."""


@_readable
def method_sketch(angles_deg: Sequence[float] = (20.0, 55.0, 95.0, 130.0),
                  offsets: Sequence[float] = (0.6, -0.5, 0.7, -0.4), radius: float = 10.0) -> Figure:
    """The equal-weight construction (eqs. 3-7) on four illustrative points: chords, their midpoints,
    the perpendicular bisectors and the point nearest to all of them (squared distances), with the true
    circle. ``angles_deg``: where the points lie on a circle of ``radius`` (arbitrary units);
    ``offsets``: their radial errors, large so that the bisectors visibly miss one another."""
    from rotref.circle import bisectors, meeting_point

    t = np.radians(np.asarray(angles_deg, float))
    r = radius + np.asarray(offsets, float)
    pts = np.stack([r * np.cos(t), r * np.sin(t), np.zeros_like(t)], axis=-1)
    feet, dirs = bisectors(pts, np.array([0.0, 0.0, 1.0]), through="midpoint")
    o = meeting_point(feet, dirs)
    fig = _figure(figsize=(WIDTH, 6.0), layout="constrained")
    ax = fig.subplots()
    u = np.linspace(0, 2 * np.pi, 400)
    ax.plot(radius * np.cos(u), radius * np.sin(u), color="0.75", lw=1, label="true circle")
    ax.plot(pts[:, 0], pts[:, 1], "-", color="tab:blue", lw=1.2, label="chords")
    ax.plot(pts[:, 0], pts[:, 1], "ko", ms=7, zorder=5)
    for label, (x, y, _) in zip("ABCD", pts):
        ax.annotate(label, (x, y), textcoords="offset points", xytext=(6, 4), fontsize=14)
    for g, (m, d) in enumerate(zip(feet, dirs)):
        d = d * np.sign((o - m) @ d)
        length = 1.25 * float(np.linalg.norm(o - m))
        ax.plot([m[0], m[0] + length * d[0]], [m[1], m[1] + length * d[1]], "--", color="tab:orange", lw=1.2,
                label="perpendicular bisectors (eq. 3)" if g == 0 else None)
        ax.plot(m[0], m[1], "s", color="tab:orange", ms=6, label="chord midpoints" if g == 0 else None)
        inward = (o - m)[:2] / np.linalg.norm((o - m)[:2])
        ax.annotate(f"M{g + 1}", (m[0], m[1]), textcoords="offset points", xytext=tuple(18 * inward - [6, 4]),
                    fontsize=13)
    ax.plot([o[0], pts[0, 0]], [o[1], pts[0, 1]], ":", color="tab:green", lw=1.5,
            label="centre to a point (eq. 7)")
    ax.plot([o[0], feet[0, 0]], [o[1], feet[0, 1]], ":", color="tab:purple", lw=1.5,
            label="centre to a midpoint (shorter)")
    ax.plot(o[0], o[1], "*", color="tab:red", ms=15, label="meeting point: centre (eqs. 4-5)", zorder=6)
    ax.plot(0, 0, "+", color="0.4", ms=10, label="true centre")
    ax.set_aspect("equal")
    ax.set_xlabel("x (arbitrary units)")
    ax.set_ylabel("y (arbitrary units)")
    _legend_below(fig, [ax], ncol=1)
    return fig


def write_method_sketch(path: str | None = None) -> str:
    """Write :func:`method_sketch` as SVG (default :data:`METHOD_SKETCH`, under the repository root);
    returns the path written. Refresh the committed file with
    ``python -c "from rotref.plots import write_method_sketch; write_method_sketch()"``."""
    from pathlib import Path

    out = Path(path) if path else Path(__file__).resolve().parents[1] / METHOD_SKETCH
    with plt.rc_context({"svg.hashsalt": "rotref", "svg.fonttype": "none"}):
        method_sketch().savefig(out, format="svg", metadata={"Date": None})
    return str(out)


def _to_latex(expr: str) -> str | None:
    """LaTeX of a SymPy-syntax expression such as ``-k2*x*(x**2 + y**2)**2`` (None if it does not parse)."""
    import sympy as sp
    from sympy.parsing.sympy_parser import parse_expr

    try:
        names = {w: sp.Symbol(w) for w in re.findall(r"[A-Za-z_]\w*", expr)}
        return sp.latex(parse_expr(expr, local_dict=names, evaluate=False))
    except Exception:  # noqa: BLE001 - any text that is not an expression stays text
        return None


def _caret_math(token: str) -> str:
    body = token.rstrip(",;:.")
    tail = token[len(body):]
    body = re.sub(r"\^\((-?[\w.]+)\)|\^(-?[\w.]+)", lambda m: "^{" + (m.group(1) or m.group(2)) + "}", body)
    body = re.sub(r"_(\w{2,})", r"_{\1}", body)
    body = body.replace("sum_", r"\sum_").replace("|", r"\vert ")
    return f"${body}${tail}"


def _escape_markdown(text: str) -> str:
    return re.sub(r"([\\`*<])", r"\\\1", text)


def prose_math(text: str) -> str:
    """Markdown for a sentence of the equation records, with its ASCII math typeset as LaTeX.

    SymPy-syntax expressions (``x**2 + y**2``, ``k1*x*(...)``) become ``$...$`` through
    :func:`sympy.latex`; other tokens with a caret (``r^2``, ``M^-1``, ``(3x^2+y^2)``) become inline math
    with braced exponents; every other character is escaped, so that no ``*`` or ``**`` is read as
    emphasis.
    """
    out, pos = [], 0
    for m in _SYMPY_EXPR.finditer(text):
        if "*" not in m.group(1):
            continue
        tex = _to_latex(m.group(1))
        if tex is None:
            continue
        out.append(("text", text[pos:m.start(1)]))
        out.append(("math", f"${tex}$"))
        pos = m.end(1)
    out.append(("text", text[pos:]))
    parts = []
    for kind, piece in out:
        if kind == "math":
            parts.append(piece)
            continue
        last = 0
        for m in _CARET_TOKEN.finditer(piece):
            parts.append(_escape_markdown(piece[last:m.start()]))
            parts.append(_caret_math(m.group(0)))
            last = m.end()
        parts.append(_escape_markdown(piece[last:]))
    return "".join(parts)


def equation_record_markdown(n: int) -> str:
    """Markdown of equation ``n``'s record (verdict, readings, counterexample, notes, findings).

    The record is the :class:`rotref.symbolic.Equation` of :func:`rotref.symbolic.equation` (its
    ``verdict``, ``printed_reading``, ``derived_summary``, ``counterexample``, ``notes``, ``garbled``
    and ``findings``, the latter with the ids of :func:`rotref.symbolic.findings`), each part under a
    label of its own and with the ASCII math of its text typeset (:func:`prose_math`).
    """
    from rotref import symbolic

    e = symbolic.equation(n)
    ids = {id(f): fid for fid, f in symbolic.findings()}
    lines = [f"**Verdict: {e.verdict}.**", "", f"**Printed, as read.** {prose_math(e.printed_reading)}", "",
             f"**Derived.** {prose_math(e.derived_summary)}"]
    if e.counterexample:
        lines += ["", f"**Counterexample.** {prose_math(e.counterexample)}"]
    if e.notes:
        lines += ["", f"**Notes.** {prose_math(e.notes)}"]
    if e.garbled:
        lines += ["", "**Garbled or misprinted parts:** " + "; ".join(prose_math(g) for g in e.garbled) + "."]
    if e.findings:
        lines += ["", "**Findings:**", ""]
        for f in e.findings:
            lines += [f"- {ids[id(f)]} ({f.kind.replace('_', ' ')}, severity {f.severity}): {prose_math(f.finding)} "
                      f"*Evidence:* {prose_math(f.evidence)}"]
    return "\n".join(lines)


EQUATION_TITLES = {
    4: "$DYD$, the sum of centre-to-bisector distances",
    5: "$dd_g$, distance from the equal-weight centre to bisector $g$",
    6: "$QO_g$, normalised bisector weights for the radius",
    7: "$R_{DQ}$, the weighted radius",
    8: "$QDYD$, weighted sum of centre-to-bisector distances",
    9: r"collinearity equations, $\varphi$-$\omega$-$\kappa$ rotation",
    14: "$|o_1 o_2|$ from the simplified triangle of paper Fig. 8",
    15: "$QL_g$, normalised inverse-sum weights",
    16: r"stopping rule $QDYD \le YZ_{RD}$",
}
"""Titles of the equations whose names in :mod:`rotref.symbolic` carry ASCII symbols, with LaTeX math."""


def equation_title(n: int, name: str) -> str:
    """The title of equation ``n`` for the book: :data:`EQUATION_TITLES` or its name as given."""
    return EQUATION_TITLES.get(int(n), name)


def equation_display(n: int) -> list[DisplayObject]:
    """IPython display objects for equation ``n``: printed form, derived form and its verdict record.

    The two forms are LaTeX from :func:`sympy.latex` (:meth:`rotref.symbolic.Equation.latex`), shown
    by :class:`IPython.display.Math` (display math: a wide one scrolls in its own box); the record is
    :func:`equation_record_markdown`. Imports :mod:`rotref.symbolic` (SymPy) and
    :mod:`IPython.display` when called, so importing :mod:`rotref.plots` loads neither. Use as
    ``display(*equation_display(n))``.
    """
    from IPython.display import Markdown, Math

    from rotref import symbolic

    e = symbolic.equation(n)
    return [Markdown("**As printed** (as the extraction reads it):"), Math(e.latex("printed")),
            Markdown("**Derived** from the geometry (SymPy):"), Math(e.latex("derived")),
            Markdown(equation_record_markdown(n))]


# ----------------------------------------------------------------------------------------------
# the whole measurement simulated (rotref.simulate, issue 21; notebooks/pipeline.md)

PIPELINE_STYLE: dict[str, tuple[str, str]] = {**ESTIMATOR_STYLE, "mahalanobis": ("black", "--"),
                                              "image_ml": ("black", "-")}
"""Colour and line style of every estimator of :data:`rotref.simulate.ESTIMATOR_NAMES`."""


def _pipeline_cells(frame: DataFrame, **where: Any) -> DataFrame:
    out = frame
    for key, value in where.items():
        out = out[out[key] == value]
    return out


@_readable
def pipeline_against(frame: DataFrame, x: str, where: Mapping[str, Any], estimators: Sequence[str],
                     xlabel: str, ratio: bool = False, log_x: bool = True) -> Figure:
    """Radius RMSE (mm, log) and bias (mm) of the simulated measurement against ``x``, one panel pair per
    experiment, the Cramer-Rao bound drawn (grey band).

    ``frame``: rows of :func:`rotref.simulate.run_task` (``read_csv`` of ``data/pipeline/*.csv``, units
    removed from the column names); ``where``: the other knobs held fixed (column -> value);
    ``ratio``: plot RMSE over the bound instead of the RMSE (the bound is then 1).
    """
    names = list(dict.fromkeys(frame.experiment))
    fig = _figure(figsize=(WIDTH, 5.6 * len(names) + 2.0), layout="constrained")
    axes = fig.subplots(2 * len(names), 1, squeeze=False)[:, 0].reshape(len(names), 2).T
    for j, name in enumerate(names):
        sub = _pipeline_cells(frame, experiment=name, **where)
        ax, bx = axes[0, j], axes[1, j]
        for k in estimators:
            color, ls = PIPELINE_STYLE.get(k, ("tab:gray", "-"))
            s = sub[sub.estimator == k].sort_values(x)
            y = s.radius_ratio if ratio else s.radius_rmse
            ax.plot(s[x], y, color=color, ls=ls, marker="o", ms=3, label=k)
            bx.errorbar(s[x], s.radius_bias, yerr=2 * s.radius_bias_se, color=color, ls=ls, marker="o", ms=3,
                        capsize=2, label=k)
        s = sub[sub.estimator == estimators[0]].sort_values(x)
        bound = np.ones(len(s)) if ratio else s.crb_radius
        ax.plot(s[x], bound, color="0.5", lw=6, alpha=0.35, label="Cramér-Rao bound", zorder=0)
        bx.axhline(0.0, color="0.5", lw=1)
        ax.set(yscale="log", ylabel="RMSE of R / bound" if ratio else "RMSE of R (mm)", title=name)
        bx.set(xlabel=xlabel, ylabel="bias of R (mm)\n±2 SE", title=f"{name}: bias")
        from matplotlib.ticker import ScalarFormatter

        for a in (ax, bx):
            if log_x:
                a.set_xscale("log")
                a.set_xticks(sorted(set(sub[x])))
                a.xaxis.set_major_formatter(ScalarFormatter())
                a.xaxis.set_minor_formatter(NullFormatter())
            a.grid(alpha=0.3, which="both")
    _legend_below(fig, axes, ncol=2)
    return fig


@_readable
def pipeline_heatmap(frame: DataFrame, estimator: str, sigma_px: float, distortion: str = "off",
                     reference: str | None = None) -> Figure:
    """Heat map of the radius RMSE over the bound (log colour scale) against the number of points and the
    arc span, one panel per experiment, at image noise ``sigma_px`` (px). With ``reference``: the ratio
    of ``estimator``'s RMSE to ``reference``'s instead (below 1: ``estimator`` wins)."""
    from matplotlib.colors import LogNorm

    names = list(dict.fromkeys(frame.experiment))
    fig = _figure(figsize=(WIDTH, 3.4 * len(names) + 1.6), layout="constrained")
    axes = fig.subplots(len(names), 1, squeeze=False)[:, 0]
    sub = _pipeline_cells(frame, sigma_px=sigma_px, distortion=distortion)
    im = None
    for ax, name in zip(axes, names):
        s = sub[sub.experiment == name]
        val = s[s.estimator == estimator].set_index(["n", "span_deg"])
        z = val.radius_ratio if reference is None else (
            val.radius_rmse / s[s.estimator == reference].set_index(["n", "span_deg"]).radius_rmse)
        table = z.unstack("span_deg")
        im = ax.imshow(table.to_numpy(), origin="lower", aspect="auto", cmap="viridis",
                       norm=LogNorm(vmin=0.8 if reference is None else 0.5, vmax=10.0 if reference is None else 2.0))
        ax.set_xticks(range(table.shape[1]), [f"{c:.0f}" for c in table.columns])
        ax.set_yticks(range(table.shape[0]), [str(i) for i in table.index])
        for (i, j), v in np.ndenumerate(table.to_numpy()):
            r, g, b_, _ = im.cmap(im.norm(v))  # dark text on a light cell, light on a dark one
            ax.text(j, i, f"{v:.2g}", ha="center", va="center", fontsize=12,
                    color="black" if 0.299 * r + 0.587 * g + 0.114 * b_ > 0.5 else "white")
        ax.set(xlabel="arc span (deg)", ylabel="points on the arc n", title=name)
    label = (f"RMSE of R / bound ({estimator})" if reference is None else f"RMSE of R, {estimator} / {reference}")
    if im is not None:
        fig.colorbar(im, ax=list(axes), label="ratio (log scale)", shrink=0.9, location="top")
    fig.suptitle(f"{label}:\nimage noise {sigma_px:g} px, distortion {distortion}")
    return fig
