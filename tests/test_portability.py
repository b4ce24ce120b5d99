"""The record does not depend on the machine, the seed or a tie (issue 17).

- the propagation is deterministic and its quantile is computed, not sampled;
- ``reproduce --check`` compares numbers within stated tolerances and texts exactly, and fails on a
  real change;
- under other seeds of the null draws, no status and no verdict changes except those labelled
  borderline.
"""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from rotref.reproduce import compare, record as R

# the record is computed once per worker: keep the tests that need it together
pytestmark = pytest.mark.xdist_group("record")


# ---------------------------------------------------------------------------------------------------
# the propagation


def test_design_moves_each_rounded_input_alone_to_both_ends():
    x0, e = R.rounding_design([1.0, 2.0, 3.0], [0.5, 0.0, 0.05])
    assert e.shape == (4, 3)
    assert np.array_equal(e, [[0.5, 0, 0], [-0.5, 0, 0], [0, 0, 0.05], [0, 0, -0.05]])
    with pytest.raises(ValueError, match="half units"):
        R.rounding_design([1.0], [-1.0])


def test_linear_function_is_propagated_exactly():
    a = np.array([[1.0, 0.0], [2.0, -1.0], [0.5, 3.0]])  # outputs y = x @ a
    h = np.array([0.1, 0.2, 0.05])
    _, d = R.propagate(lambda x: x @ a, np.zeros(3), h)
    assert np.allclose(R.sensitivities(d), a * h[:, None])
    assert np.allclose(d[0::2] + d[1::2], 0.0)  # no second-order part
    assert np.allclose(R.covariance_of(d), (a * h[:, None]).T @ (a * h[:, None]) / 3)


def test_a_failing_design_point_is_an_error_not_a_dropped_draw():
    def f(x):
        if x[0] > 0:
            raise ValueError("boom")
        return x
    with pytest.raises(ValueError, match="input 0"):
        R.propagate(f, np.zeros(2), [1.0, 1.0])


def test_quantile_of_one_uniform_is_exact():
    assert R.abs_quantile([2.0]) == pytest.approx(1.9, rel=1e-10)
    assert R.abs_quantile([0.0, -3.0]) == pytest.approx(2.85, rel=1e-10)
    assert R.abs_quantile([]) == 0.0


def test_quantile_of_two_equal_uniforms_is_the_triangle_quantile():
    # |U1 + U2| has density (2 - x) / 2 on [0, 2]: P(|X| <= x) = x - x^2 / 4 = 0.95 at x = 2 - 2 sqrt(0.05)
    assert R.abs_quantile([1.0, 1.0]) == pytest.approx(2 - 2 * np.sqrt(0.05), rel=1e-7)


def test_quantile_of_many_uniforms_tends_to_the_normal_one():
    a = np.ones(400)
    assert R.abs_quantile(a) == pytest.approx(1.959964 * np.sqrt(400 / 3), rel=2e-3)


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(0.01, 10.0), min_size=1, max_size=8), st.integers(0, 2**31))
def test_quantile_agrees_with_a_large_monte_carlo(coefs, seed):
    """Property: the computed quantile lies within the Monte Carlo error of 200 000 draws."""
    a = np.array(coefs)
    rng = np.random.default_rng(seed)
    x = np.abs(rng.uniform(-1, 1, size=(200_000, len(a))) @ a)
    q = R.abs_quantile(a)
    frac = np.mean(x <= q)
    assert abs(frac - 0.95) < 5 * np.sqrt(0.95 * 0.05 / len(x))


# ---------------------------------------------------------------------------------------------------
# the check


def _record_text(recomputed="100.0004", status="reproduced", tol="0.0005"):
    head = ",".join(R.COLUMNS)
    vals = dict(table="10", row="fit", column="R (mm)", printed="100.000", recomputed=recomputed,
                abs_diff=f"{abs(float(recomputed) - 100):.6f}", tolerance=tol, tolerance_half_units="1.0",
                status=status, kind="recomputed", reading="common", fitted="", variant="v", path="stage",
                repeats="", finding="", tolerance_method=R.TOLERANCE_METHOD,
                check_tolerance="5e-07", borderline="", note="n")
    return head + "\n" + ",".join(f'"{vals[c]}"' for c in R.COLUMNS) + "\n"


def test_check_accepts_noise_and_rejects_a_change():
    old = _record_text()
    assert compare.compare_text("reproduction.csv", old, old).ok
    moved = compare.compare_text("reproduction.csv", old, _record_text("100.0004002"))
    assert moved.ok and moved.moved >= 1
    bad = compare.compare_text("reproduction.csv", old, _record_text("100.0010"))
    assert not bad.ok and "recomputed" in bad.differences[0]
    status = compare.compare_text("reproduction.csv", old, _record_text(status="within_rounding"))
    assert not status.ok and "status" in status.differences[0]


def test_check_compares_the_register_exactly():
    assert not compare.compare_text("inconsistencies.csv", "a\n1\n", "a\n2\n").ok
    assert compare.compare_text("inconsistencies.csv", "a\n1\n", "a\n1\n").ok


def test_deciding_directions_compare_by_component():
    same = compare._same_deciding("-0.71 X (mm) D, +0.50 X (mm) B", "-0.72 X (mm) D, +0.49 X (mm) B")
    assert same and not compare._same_deciding("-0.71 X (mm) D, +0.50 X (mm) B", "+0.50 X (mm) B, -0.71 X (mm) D")


def test_deciding_ties_are_broken_by_the_rounded_value_then_the_name():
    load = np.array([0.5000000001, -0.4999999999, 0.3, 0.1])
    text = R._deciding(load, ["b", "a", "c", "d"])
    assert text == "-0.50 a, +0.50 b, +0.30 c"


def test_check_tolerance_is_a_small_fraction_of_the_rounding_tolerance():
    assert R.check_tolerance(2.7, 7570.24) == pytest.approx(2.7e-3)
    assert R.check_tolerance(1e-9, 1e4) == pytest.approx(1e-6)  # the conditioning bound


def test_the_check_never_tells_the_user_to_overwrite_the_record(capsys, monkeypatch):
    from rotref import reproduce
    monkeypatch.setattr(reproduce, "outputs", lambda seed=R.SEED: {
        reproduce.DATA_DIR / "inconsistencies.csv": "changed\n"})
    assert reproduce.main(["--check", "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "DIFFERS" in err and "run python -m rotref reproduce" not in err


# ---------------------------------------------------------------------------------------------------
# seeds


def test_no_status_or_verdict_depends_on_the_seed():
    """Three other seeds of the null draws: every status and finding is the same, and every verdict
    too, except those labelled borderline under either seed."""
    from rotref.reproduce import _verdicts, record_rows
    base_rows = [(r.status, r.finding) for r in record_rows()]
    base = dict(_verdicts())
    for seed in (1, 2, 3):
        assert [(r.status, r.finding) for r in record_rows(seed)] == base_rows, seed
        for key, v in _verdicts(seed):
            b = base[key]
            assert v["seed"] == seed
            if "borderline" in (v["verdict"], b["verdict"]):
                continue
            assert v["verdict"] == b["verdict"], (seed, key, v["p_value"], b["p_value"])
            assert v["misses"] == b["misses"]


# ---------------------------------------------------------------------------------------------------
# the Monte Carlo cross-check of the linearisation (data/linearity.csv)


def test_cross_check_covers_the_nonlinear_stages_with_enough_draws():
    from rotref.reproduce import crosscheck as C
    rows = C.load_linearity()
    assert {(r["reading"]) for r in rows} == {"stated", "fitted"}
    assert {int(r["table"]) for r in rows} == {8, 9, 11, 12, 16, 17, 18, 19}
    assert all(int(r["draws"]) >= 10_000 and int(r["failed_draws"]) == 0 for r in rows)
    ratio = np.array([float(r["ratio"]) for r in rows if r["ratio"]])
    # the linear spread is the Monte Carlo one to within a few per cent for most rows
    assert 0.9 < np.median(ratio) < 1.1


def test_every_row_the_cross_check_would_change_is_labelled_borderline():
    from rotref.reproduce import crosscheck as C, record_rows
    labels = {(str(r.table), r.row, r.column, r.path, r.reading): r.borderline for r in record_rows()}
    for r in C.load_linearity():
        key = (r["table"], r["row"], r["column"], r["path"], r["reading"])
        if r["agrees"] != "yes":
            assert "Monte Carlo" in labels[key], key
        else:
            assert "Monte Carlo" not in labels[key], key


def test_a_fresh_small_cross_check_agrees_with_the_committed_one():
    """The committed file is not a dead number: 150 fresh draws (another seed) of one task give spreads
    within their joint Monte Carlo error of the committed 10 000."""
    from rotref.reproduce import crosscheck as C
    committed = {(r["table"], r["row"], r["column"], r["path"], r["reading"]): r for r in C.load_linearity()}
    fresh = C.cross_check(draws=150, seed=7, workers=1, tasks=(("verification", "fitted"),))
    assert len(fresh) == 57
    for r in fresh:
        c = committed[(str(r["table"]), r["row"], r["column"], r["path"], r["reading"])]
        se = np.hypot(float(r["spread_mc_se"]), float(c["spread_mc_se"]))
        assert abs(float(r["spread_mc"]) - float(c["spread_mc"])) <= 5 * se + 1e-9, (r, c)


def test_quantile_standard_error_matches_its_definition():
    from rotref.reproduce.crosscheck import quantile_with_se
    x = np.random.default_rng(3).uniform(0, 1, 10_000)
    q, se = quantile_with_se(x)
    # uniform on [0, 1]: the 0.95 quantile is 0.95 with SE sqrt(0.95 * 0.05 / n) / density 1
    assert abs(q - 0.95) < 5 * se and se == pytest.approx(np.sqrt(0.95 * 0.05 / 1e4), rel=0.15)


def test_a_malformed_line_is_a_difference_not_a_crash():
    old = _record_text()
    bad = compare.compare_text("reproduction.csv", old, old + "x\n")
    assert not bad.ok and "fewer fields" in bad.differences[0]
