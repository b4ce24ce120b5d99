"""Every figure function of rotref.plots returns a Figure on the paper's data (Agg backend, no display)."""

import re

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from rotref import paper, plots, study  # noqa: E402
from rotref.camera import project  # noqa: E402
from rotref.reproduce import circle as rc  # noqa: E402
from rotref.reproduce import photogrammetry as P  # noqa: E402
from rotref.reproduce import weighted as W  # noqa: E402
from rotref.weighting import ideal_image_points  # noqa: E402


def check(fig, phone=True):
    assert isinstance(fig, Figure)
    assert fig.axes
    fig.canvas.draw()  # renders without error
    assert not plt.get_fignums(), "plot functions leave no open pyplot figures"
    if phone:
        phone_legible(fig)


def phone_legible(fig, least_px=10.0):
    """Shown on a 390 px phone (scaled to the column of plots.PHONE_COLUMN_PX px, never enlarged), the
    figure's smallest text is at least ``least_px`` px: its width as saved (tight box, at 100 dpi) and
    its smallest font size decide."""
    width_px = fig.get_tightbbox().width * fig.dpi
    scale = min(1.0, plots.PHONE_COLUMN_PX / width_px)
    sizes = [t.get_fontsize() for t in fig.findobj(matplotlib.text.Text) if t.get_text() and t.get_visible()]
    smallest = min(sizes) * fig.dpi / 72.0 * scale
    assert smallest >= least_px, f"smallest text {smallest:.1f} px on a phone (figure {width_px:.0f} px wide)"


def test_test_fields_and_reprojection():
    fields = {e: dict(objects=paper.table(n).to_numpy(float), **P.end_to_end(e),
                      printed_cameras=P.printed_cameras(e)["cameras"])
              for e, n in (("verification", 1), ("engineering", 2))}
    check(plots.test_fields(fields))
    check(plots.reprojection_residuals({e: P.printed_reprojection(e) for e in P.EXPERIMENTS}))


def test_focal_scan():
    f = np.array([55.0, 57.3, 52.59])
    check(plots.focal_scan(f, P.focal_scan("verification", f), printed_focal=57.30))


@pytest.mark.parametrize("show_bisectors", [True, False])
def test_in_plane_fits(show_bisectors):
    key = "equal weight (ours)"
    panels = [dict(geometry=rc.in_plane_geometry(e), title=e,
                   circles=[(key, "equal weight to points (eq. 7)", "C0-")], centres=[key])
              for e in rc.EXPERIMENTS]
    check(plots.in_plane_fits(panels, show_bisectors=show_bisectors))


def test_weighting_figures():
    values, _, unpack = W.printed_inputs("verification")
    points, images, cameras, distortion = unpack(values)
    cam = cameras[0]
    start = paper.table(14).iloc[0, :3].to_numpy()
    o2 = project(start, cam["position"], cam["angles"], cam["focal_length"], cam["principal_point"])
    check(plots.weighting_construction(images[0], ideal_image_points(images[0], distortion), o2, bisector=1))
    centred = points - points.mean(axis=0)
    normal = np.linalg.svd(centred)[2][-1]
    paths = {"printed (Table 17)": paper.table(17).iloc[:, :3].to_numpy(),
             "stage": W.stage_results("verification")[:, :3]}
    check(plots.centre_path(start, paths, points, normal, start_label="Table 14"))


def test_radius_errors():
    res = {e: rc.consistent_errors(e) for e in rc.EXPERIMENTS}
    check(plots.radius_errors(res, ["classical", "equal weight", "weighted"]))


def test_monte_carlo_figures():
    geometries = study.paper_geometries()
    summary, paired, kept = study.paper_geometry_study(geometries, [0.5, 1.0], trials=40, trials_weighted=3)
    assert set(paired.versus) == {"paper_equal_weight", "geometric"} and set(kept) == set(geometries)
    check(plots.rmse_against_noise(summary, geometries, [0.5, 1.0]))
    at1 = summary[summary.sigma == 1.0].set_index(["geometry", "estimator"])
    cols = list(geometries)
    check(plots.verdict_bars(at1.efficiency.unstack("geometry")[cols], at1.trials.unstack("geometry")[cols]))
    grid = study.grid_study([0.5, 1.0], [30, 90], [4, 6], trials=40)
    check(plots.grid_efficiency(grid, [30, 90], sigma=1.0))
    check(plots.heavy_tails(grid[(grid.span_deg.round() == 30) & (grid.n == 4)], [0.5, 1.0]))


def test_study_is_seeded():
    geometries = study.paper_geometries()
    a = study.grid_study([1.0], [60], [4], trials=30, seed=5)
    b = study.grid_study([1.0], [60], [4], trials=30, seed=5)
    assert a.equals(b)
    p1 = study.premise_study(geometries, (1.0,), trials=3, seed=7)[0]
    p2 = study.premise_study(geometries, (1.0,), trials=3, seed=7)[0]
    assert p1.equals(p2)
    assert 0.0 <= study.chance_as_printed([1.0, 3.0], [2.0, 2.0], 2.0, 0.5, 0.1) <= 1.0


def test_equation_display():
    pytest.importorskip("IPython")
    shown = plots.equation_display(7)
    assert len(shown) == 5 and all(hasattr(s, "_repr_markdown_") or hasattr(s, "_repr_latex_") for s in shown)


def _outside_math(markdown):
    return re.sub(r"\$[^$]*\$", "", markdown)


def test_prose_math_typesets_ascii_math():
    md = plots.prose_math("radial -k2*x*(x**2 + y**2)**2, decentering 0; M^-1 v and r^2 + 1")
    assert r"$- k_{2} x \left(x^{2} + y^{2}\right)^{2}$" in md
    assert "$M^{-1}$" in md and "$r^{2}$" in md
    rest = _outside_math(md)
    assert "**" not in rest and "^" not in rest


def test_equation_records_have_no_ascii_math_outside_latex():
    for n in range(1, 17):
        rest = _outside_math(plots.equation_record_markdown(n))
        rest = re.sub(r"\*\*[A-Z][^*]*\*\*", "", rest)   # the bold labels
        assert "**" not in rest and "^" not in rest and "sqrt(" not in rest, (n, rest)


def test_figures_use_readable_fonts():
    fig = plots.focal_scan(np.array([55.0, 57.3, 52.59]), np.array([1.0, 0.5, 0.2]), printed_focal=57.30)
    ax = fig.axes[0]
    assert ax.xaxis.label.get_fontsize() >= 11 and min(t.get_fontsize() for t in ax.get_xticklabels()) >= 10


def _labelled(fig):
    """Every panel names its axes (or is a category axis with tick labels) and has no text under 10 pt."""
    for ax in fig.axes:
        assert ax.get_ylabel(), ax.get_title()
    sizes = [t.get_fontsize() for t in fig.findobj(matplotlib.text.Text) if t.get_text()]
    assert min(sizes) >= 10


def test_error_overview_and_weighted_error_readings():
    import pandas as pd

    panels = [plots.ErrorPanel(title="verification test", printed=[8.268, 2.358, 1.114], reading=[8.3, 1.4, 2.6],
                               corrected=[2.72, 2.66, 2.40], low=[2.72, 2.66, 0.8], high=[2.72, 2.66, 5.0])]
    fig = plots.error_overview(panels)
    check(fig, phone=False)  # the front page's wide form (1280 px); a phone shows the stacked one
    _labelled(fig)
    fig = plots.error_overview(panels, stacked=True)
    check(fig)
    _labelled(fig)
    frame = pd.DataFrame({f"{e}_{m} (mm)": np.linspace(1, 3, 5) for e in ("verification", "engineering")
                          for m in ("classical", "equal", "weighted")})
    fig = plots.weighted_error_readings(frame)
    check(fig)
    _labelled(fig)


def test_scoreboard_bars():
    import pandas as pd

    counts = {"stage": pd.DataFrame({"reproduced": [5, 0], "within_rounding": [7, 12], "not_reproduced": [0, 0],
                                     "contradicted": [0, 0]}, index=[8, 9])}
    fig = plots.scoreboard_bars(counts)
    check(fig)
    _labelled(fig)


def test_record_and_photogrammetry_pictures():
    from rotref.reproduce import committed

    record = committed.load_record()
    fig = plots.joint_verdicts(committed.load_verdicts())
    check(fig)
    _labelled(fig)
    rows = record[(record.path == "stage") & record.table.isin([8, 9, 11, 12])]
    fig = plots.tolerance_ratios(rows)
    check(fig)
    _labelled(fig)
    images = {"engineering left": {k: (r["x-left (mm)"], r["y-left (mm)"]) for k, r in paper.table(7).iterrows()}}
    fig = plots.sensor_frames(images, 35.97, 23.98)
    check(fig)
    _labelled(fig)
    grid = committed.load_monte_carlo("grid")
    pivot = grid.pivot_table(index=["sigma", "span_deg"], columns="estimator", values="efficiency", aggfunc="median")
    fig = plots.efficiency_heatmap(pivot, ylabel="sigma (mm), span (deg)")
    check(fig)


def test_method_sketch_is_the_committed_svg(tmp_path):
    # the committed image of the method chapter is what the script draws: the same texts (the
    # coordinates are not compared as bytes; they may differ in the last digit between platforms)
    from pathlib import Path

    fig = plots.method_sketch()
    check(fig)
    _labelled(fig)
    out = plots.write_method_sketch(str(tmp_path / "sketch.svg"))
    committed_svg = Path(__file__).resolve().parents[1] / plots.METHOD_SKETCH

    def texts(path):
        return sorted(re.findall(r"<text[^>]*>([^<]+)</text>", Path(path).read_text(encoding="utf-8")))
    assert texts(out) == texts(committed_svg)
    assert {"A", "B", "C", "D", "M1", "M2", "M3"} <= set(texts(out))


def test_short_arc_bench_and_pipeline_figures_read_on_a_phone():
    from rotref.reproduce import committed

    short = committed.load_monte_carlo("short_arcs")
    check(plots.short_arcs(short))
    _labelled(plots.short_arcs(short))
    check(plots.bench_speeds(study.load_bench()))
    import pandas as pd

    sweep = pd.read_csv(paper.DATA_DIR / "pipeline" / "quick.csv")
    sweep.columns = [re.sub(r"\s*\(.*\)$", "", c) for c in sweep.columns]
    for fig in (plots.pipeline_heatmap(sweep, "geometric", float(sweep.sigma_px.iloc[0])),):
        check(fig)
