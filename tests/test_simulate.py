"""The simulated measurement (rotref.simulate, issue 21): exactness, the bound, the sweep, the record."""

import io

import numpy as np
import pytest

from rotref import estimators as E, paper, simulate as S
from rotref.reproduce.compare import compare_text

PIPE = paper.DATA_DIR / "pipeline"


@pytest.mark.parametrize("name", paper.EXPERIMENTS)
def test_configuration_from_the_experiment(name):
    s = S.configuration(name)
    e = paper.experiment(name)
    assert s.radius == e.true_radius
    assert s.focal_length == e.fitted_focal_length.value
    assert s.pixel == pytest.approx(4.14e-3)
    # the printed test points lie near the true circle (their radius errs by up to the paper's 12 %)
    pts = np.array(e.test_points.values)
    rel = pts - s.centre
    assert np.all(np.abs(rel @ s.normal) < 0.05 * s.radius)
    assert np.all(np.abs(np.linalg.norm(rel - np.outer(rel @ s.normal, s.normal), axis=1) - s.radius) < 0.12 * s.radius)
    assert np.isclose(s.span_deg, np.degrees(S.arc_angles(s, 4)[-1] - S.arc_angles(s, 4)[0]))


@pytest.mark.parametrize("name", paper.EXPERIMENTS)
@pytest.mark.parametrize("n, span", [(4, None), (3, 60.0), (8, 180.0), (12, 360.0)])
def test_zero_noise_returns_the_true_circle(name, n, span):
    s = S.configuration(name)
    chain = S.simulate(s, S.Knobs(sigma_px=0.0, n=n, span_deg=span), 3, np.random.default_rng(0))
    np.testing.assert_allclose(chain.points, np.broadcast_to(chain.truth, chain.points.shape), atol=1e-9 * s.radius)
    for est, (c, r) in S.estimate(chain).items():
        assert np.all(np.abs(r - s.radius) <= 1e-9 * s.radius), est
        assert np.all(np.linalg.norm(c - s.centre, axis=-1) <= 1e-9 * s.radius), est


def test_bad_knobs_are_refused():
    for bad in (dict(sigma_px=-1.0), dict(n=2), dict(n=33), dict(n=4.5), dict(span_deg=0.0), dict(control_sigma=np.nan)):
        with pytest.raises(ValueError):
            S.Knobs(**bad)
    with pytest.raises(ValueError, match="experiment"):
        S.configuration("nonsense")


def test_propagated_covariance_matches_the_scatter():
    # first-order propagation (image and control-point noise through both resections and the
    # intersection) against the empirical covariance of the intersected points at small noise
    s = S.configuration("verification")
    chain = S.simulate(s, S.Knobs(sigma_px=0.2, control_sigma=0.2), 4000, np.random.default_rng(5))
    X = chain.points.reshape(len(chain.points), -1)
    emp = np.cov(X.T)
    prop = chain.covariance.mean(axis=0)
    d = np.sqrt(np.diag(prop))
    # variances within 10 % (the standard error of a variance from 4000 draws is about 2 %);
    # correlations within 0.06 (standard error about 0.016)
    np.testing.assert_allclose(np.diag(emp), np.diag(prop), rtol=0.1)
    np.testing.assert_allclose(emp / np.outer(d, d), prop / np.outer(d, d), atol=0.06)


@pytest.mark.parametrize("name", paper.EXPERIMENTS)
def test_batched_weighting_equals_the_loop(name):
    s = S.configuration(name)
    chain = S.simulate(s, S.Knobs(sigma_px=1.0, distortion=True), 5, np.random.default_rng(3))
    X = chain.points
    c, r = S.paper_weighted(X, chain.test_images, chain.orientation, s.focal_length, s.principal_point,
                            s.distortion, E.paper_equal_weight(X)[0])
    for b in range(len(X)):
        cams = [paper.camera(chain.orientation[b, t, :3], chain.orientation[b, t, 3:], s.focal_length,
                             s.principal_point, s.distortion) for t in range(2)]
        cb, rb, why = E.paper_weighted(X[b:b + 1], chain.test_images[b:b + 1], cams, s.distortion)
        assert why[0] == ""
        assert abs(rb[0] - r[b]) <= 1e-9 * s.radius
        np.testing.assert_allclose(cb[0], c[b], atol=1e-9 * s.radius)


@pytest.mark.parametrize("name, n, control", [("verification", 4, 0.0), ("engineering", 4, 0.0),
                                              ("engineering", 8, 0.0), ("verification", 4, 0.5)])
def test_optimal_estimators_reach_the_bound_at_small_noise(name, n, control):
    task = S.Task(name, S.Knobs(sigma_px=0.1, control_sigma=control, n=n), 1000, 77)
    rows = {r["estimator"]: r for r in S.run_task(task)}
    # the covariance-weighted 3D fit is optimal given the points; with noisy control points the test
    # images also inform the orientations, which only the image-space adjustment uses
    for est in ("mahalanobis", "image_ml") if control == 0 else ("image_ml",):
        r = rows[est]
        assert r["failures"] == 0
        # RMSE / sqrt(CRB) is 1 within four Monte Carlo standard errors (about 2.3 % each)
        assert abs(r["radius_ratio"] - 1) <= 4 * r["radius_ratio_se"], (est, r["radius_ratio"], r["radius_ratio_se"])
        assert abs(r["centre_ratio"] - 1) <= 4 * r["centre_ratio_se"], (est, r["centre_ratio"], r["centre_ratio_se"])
    # no estimator beats the bound by more than the Monte Carlo error
    for est, r in rows.items():
        assert r["radius_ratio"] >= 1 - 4 * r["radius_ratio_se"], est


def _whitened_residuals(chain, b, p, k, free_c):
    """The circle-constrained adjustment's whitened residuals of member ``b`` at the parameters ``p``
    ``(eo_1, eo_2, c, a, b, R, t, [C])`` (the plane tilted from the member's start frame by ``a, b``)."""
    s, cs = chain.setup, chain.knobs.control_sigma
    eo = p[:12].reshape(1, 2, 6)
    u, v = S._tilt(_FRAME[0][b:b + 1], _FRAME[1][b:b + 1], p[15:16], p[16:17])
    t = p[18:18 + k]
    P = p[12:15] + p[17] * (np.cos(t)[:, None] * u + np.sin(t)[:, None] * v)
    C = p[18 + k:].reshape(-1, 3) if free_c else chain.control[b]
    r = [(chain.control_images[b] - S._project(C[None], eo[0][:, None], s.focal_length)).ravel() / chain.weight_sigma,
         (chain.test_images[b] - S._project(P[None], eo[0][:, None], s.focal_length)).ravel() / chain.weight_sigma]
    if free_c:
        r.append((chain.control[b] - C).ravel() / cs)
    return np.concatenate(r)


_FRAME = [None, None]


def _dense_jacobian(eo, c, u, v, R, t, ctrl, f, sigma, control_sigma):
    """The adjustment's whole whitened Jacobian, dense (B, rows, parameters), assembled row by row from
    the analytic pieces: parameters ``(eo_1, eo_2, c, a, b, R, t, [C])``, rows ``(control images, arc
    images, [control coordinates])`` (the form the reduced normal equations must equal)."""
    B, k = t.shape
    m = ctrl.shape[1]
    free_c = control_sigma > 0
    npar = 18 + k + (3 * m if free_c else 0)
    rows = 4 * m + 4 * k + (3 * m if free_c else 0)
    P = S._on_circle(c, u, v, R, t)
    Jc_full = S._jacobian(ctrl[:, None], eo[:, :, None], f)                    # (B, 2, m, 2, 9)
    Jt_full = S._jacobian(P[:, None], eo[:, :, None], f)                        # (B, 2, k, 2, 9)
    model = np.concatenate([S._project(ctrl[:, None], eo[:, :, None], f).reshape(B, -1),
                            S._project(P[:, None], eo[:, :, None], f).reshape(B, -1)], axis=-1)
    J = np.zeros((B, rows, npar))
    for cam in range(2):
        J[:, 2 * m * cam:2 * m * (cam + 1), 6 * cam:6 * cam + 6] = Jc_full[:, cam, ..., :6].reshape(B, 2 * m, 6)
        r0 = 4 * m + 2 * k * cam
        J[:, r0:r0 + 2 * k, 6 * cam:6 * cam + 6] = Jt_full[:, cam, ..., :6].reshape(B, 2 * k, 6)
    dP, dPt = S._circle_jacobian(u, v, R, t)
    J[:, 4 * m:4 * m + 4 * k, 12:18] = (Jt_full[..., 6:] @ dP[:, None]).reshape(B, 4 * k, 6)
    jt = (Jt_full[..., 6:] @ dPt[:, None, :, :, None])[..., 0]                # (B, 2, k, 2)
    J[:, 4 * m:4 * m + 4 * k, 18:18 + k] = (jt[..., None] * np.eye(k)[:, None, :]).reshape(B, 4 * k, k)
    if free_c:
        blk = Jc_full[..., 6:][:, :, :, :, None, :] * np.eye(m)[None, None, :, None, :, None]
        J[:, :4 * m, 18 + k:] = blk.reshape(B, 4 * m, 3 * m)
        J[:, 4 * m + 4 * k:, 18 + k:] = np.eye(3 * m)
    J[:, :4 * m + 4 * k] /= sigma
    if free_c:
        J[:, 4 * m + 4 * k:] /= control_sigma
    return model, J


@pytest.mark.parametrize("control", [0.0, 0.5])
def test_reduced_normal_equations_are_the_dense_ones(control):
    # the adjustment's reduced (Schur) normal equations give the Gauss-Newton step of the full dense
    # problem and its information matrix; the dense Jacobian's columns are the central differences of
    # the whitened residuals
    s = S.configuration("verification")
    chain = S.simulate(s, S.Knobs(sigma_px=0.5, control_sigma=control), 3, np.random.default_rng(8))
    c, u, v, R, t = S._mahalanobis(chain.points, chain.covariance)
    _FRAME[:] = [u, v]
    k = t.shape[1]
    free_c = control > 0
    weight = (chain.weight_sigma / control) ** 2 if free_c else None
    Sr, g, back = S._ml_normal(chain.orientation, (c, u, v, R, t), chain.control, chain.control_images,
                               chain.test_images, chain.control, s.focal_length, weight)
    glob = np.linalg.solve(Sr, g[..., None])[..., 0]
    dt, dC = back(glob)
    _, Jd = _dense_jacobian(chain.orientation, c, u, v, R, t, chain.control, s.focal_length, chain.weight_sigma,
                            control)
    for b in range(len(c)):
        p0 = np.concatenate([chain.orientation[b].ravel(), c[b], [0.0, 0.0], [R[b]], t[b]]
                            + ([chain.control[b].ravel()] if free_c else []))
        scale = np.maximum(1e-3, np.abs(p0)) * 1e-5
        for j in range(p0.size):
            e = np.zeros_like(p0)
            e[j] = scale[j]
            fd = -(_whitened_residuals(chain, b, p0 + e, k, free_c)
                   - _whitened_residuals(chain, b, p0 - e, k, free_c)) / (2 * scale[j])
            assert np.abs(fd - Jd[b, :, j]).max() <= 1e-6 * np.abs(Jd[b, :, j]).max(), j
        r = _whitened_residuals(chain, b, p0, k, free_c)
        dense = np.linalg.lstsq(Jd[b], r, rcond=None)[0]
        step = np.concatenate([glob[b], dt[b]] + ([dC[b].ravel()] if free_c else []))
        np.testing.assert_allclose(step, dense, rtol=1e-8, atol=1e-10 * np.abs(dense).max())
        # the reduced matrix is the information of the global parameters (the bound's)
        cov = np.linalg.inv(Jd[b].T @ Jd[b])[:18, :18]
        np.testing.assert_allclose(np.linalg.inv(Sr[b] / chain.weight_sigma**2), cov, rtol=1e-7,
                                   atol=1e-9 * np.abs(cov).max())


def _small_tasks():
    return S.sweep_tasks((0.5,), (3, 4), (None,), trials=40, seed=5, experiments=paper.EXPERIMENTS)


def test_local_pool_and_dask_cluster_agree_exactly():
    from distributed import LocalCluster

    tasks = _small_tasks()
    local = S.rows_csv(S.run_sweep(tasks, workers=1))
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        remote = S.rows_csv(S.run_sweep(tasks, scheduler=cluster.scheduler_address))
    assert remote == local


def test_study_pipeline_quick(tmp_path):
    from rotref.study import main

    assert main(["pipeline", "--quick", "--workers", "1", "--quiet", "--out", str(tmp_path)]) == 0
    text = (tmp_path / "quick.csv").read_text(encoding="utf-8")
    frame = S.read_csv(io.StringIO(text))
    assert set(frame.estimator) == set(S.ESTIMATOR_NAMES)
    assert len(frame) == len(S.quick_tasks()) * len(S.ESTIMATOR_NAMES)
    result = compare_text("quick.csv", (PIPE / "quick.csv").read_text(encoding="utf-8"), text)
    assert result.ok, result.differences[:3]


def test_cli_bad_input_is_one_line_exit_2(capsys):
    from rotref.__main__ import main

    assert main(["study", "pipeline", "--quick", "--workers", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "workers" in err[0]
    assert main(["study", "nonsense"]) == 2


@pytest.mark.parametrize("file", ["sweep.csv", "distortion.csv", "control.csv"])
def test_committed_sweeps_are_what_the_code_computes(file):
    tasks = S.SWEEPS()[file]
    text = (PIPE / file).read_text(encoding="utf-8")
    frame = S.read_csv(io.StringIO(text))
    assert list(frame.seed.unique()) == [t.seed for t in tasks]
    assert len(frame) == len(tasks) * len(S.ESTIMATOR_NAMES)
    # re-run the cheapest task of the sweep and compare its rows within the Monte Carlo tolerance
    task = min(tasks, key=lambda t: (t.knobs.n, t.seed))
    fresh = S.rows_csv(S.run_task(task))
    lines = text.splitlines()
    committed = "\n".join([lines[0]] + [ln for ln in lines[1:] if f",{task.seed}," in ln]) + "\n"
    result = compare_text("quick.csv", committed, fresh)
    assert result.ok, result.differences[:3]


# ----------------------------------------------------------------------------------------------
# the chapter's claims (notebooks/pipeline.md), on the committed sweeps


@pytest.fixture(scope="module")
def committed():
    return {n: S.read_csv(PIPE / f"{n}.csv") for n in ("sweep", "distortion", "control", "table20", "table20_chance")}


def test_chapter_the_image_space_optimum_sits_on_the_bound(committed):
    # without distortion the circle-constrained image adjustment is at the bound in every cell, within
    # four Monte Carlo standard errors plus 5 % for the nonlinearity at 2 px on short arcs
    # (where the bound is below a tenth of the radius: beyond, on short arcs at 2 px, the errors are
    # heavy-tailed and the adjustment diverges on some draws)
    for name in ("sweep", "control"):
        ml = _linear(committed[name][committed[name].estimator == "image_ml"])
        assert len(ml) >= 0.9 * (committed[name].estimator == "image_ml").sum()
        assert (ml.failures == 0).all()
        assert np.all(np.abs(ml.radius_ratio - 1) <= 4 * ml.radius_ratio_se + 0.05), name


def _linear(frame):
    radius = frame.experiment.map({n: paper.experiment(n).true_radius for n in paper.EXPERIMENTS})
    return frame[frame.crb_radius < 0.1 * radius]


def test_chapter_three_points_of_four_lose(committed):
    f = committed["sweep"]
    cl = f[(f.estimator == "paper_classical") & (f.n == 4) & (f.span == "paper")]
    assert (cl.radius_ratio > 2).all()


def test_chapter_the_weighting_hurts_in_the_engineering_geometry(committed):
    from rotref import study

    eff = study.weighting_effect(_linear(committed["sweep"]))
    eng = eff[eff.experiment == "engineering"]
    assert (eng.verdict == "hurts").mean() > 0.5
    assert (eff.verdict == "helps").sum() < (eff.verdict == "hurts").sum()
    # the weighted iteration is never better than the image-space optimum by more than the noise
    assert eff.ratio_to_optimum.min() > 0.75


def test_chapter_distortion_biases_every_estimator(committed):
    f = committed["distortion"]
    low = f[(f.sigma_px == 0.05) & (f.estimator == "image_ml")]
    # at small noise the uncorrected distortion leaves a bias many standard errors away from zero
    assert np.all(np.abs(low.radius_bias) > 10 * low.radius_bias_se)
