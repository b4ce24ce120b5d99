"""rotref.codegen and rotref/_generated.py: in step, deterministic, numpy-only, and numerically equal
to the derived SymPy expressions evaluated at 50 significant digits (mpmath).

Accuracy criterion: every output element within 1e-12 relative of the 50-digit value.
"""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

sp = pytest.importorskip("sympy")
import mpmath  # noqa: E402

from rotref import _generated as gen  # noqa: E402
from rotref import codegen, symbolic  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
N = 12          # samples per domain
RTOL = 1e-12


def test_check_in_step(capsys):
    assert codegen.main(["--check"]) == 0


def test_check_names_modified_function(monkeypatch, capsys):
    from rotref.symbolic import camera
    original = camera.derived_depth
    monkeypatch.setattr(camera, "derived_depth", lambda *a, **k: 2 * original(*a, **k))
    assert codegen.main(["--check"]) == 1
    out = capsys.readouterr().out
    assert "collinearity_depth" in out
    assert "collinearity_xy" not in out and "rotation_matrix" not in out


def test_check_reports_missing_file(tmp_path):
    assert "header" in codegen.out_of_step(tmp_path / "absent.py")


def test_bad_arguments():
    with pytest.raises(ValueError):
        codegen.main(["--bogus"])


def test_generation_deterministic_across_hash_seeds():
    code = "import sys; from rotref import codegen; sys.stdout.write(codegen.render(codegen.generate_blocks()))"
    committed = (ROOT / "rotref" / "_generated.py").read_text(encoding="utf-8")
    for seed in ("1", "12345"):
        env = dict(os.environ, PYTHONHASHSEED=seed)
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
        assert out.stdout == committed


def test_runtime_does_not_import_sympy():
    code = "import rotref, rotref._generated, sys; assert 'sympy' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_generated_file_imports_numpy_only_and_has_header():
    text = (ROOT / "rotref" / "_generated.py").read_text(encoding="utf-8")
    assert text.startswith('"""GENERATED FILE - DO NOT EDIT.')
    assert f"SymPy {sp.__version__}" in text and "rotref.symbolic" in text
    mods = set()
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.Import):
            mods |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            mods.add(node.module)
    assert mods == {"numpy", "numpy.typing"}


REQUIRED = {
    "rotation_matrix": ["phi", "omega", "kappa"],
    "collinearity_xy": ["X", "Y", "Z", "Xs", "Ys", "Zs", "phi", "omega", "kappa", "f"],
    "collinearity_depth": ["X", "Y", "Z", "Xs", "Ys", "Zs", "phi", "omega", "kappa"],
    "collinearity_jacobian": ["X", "Y", "Z", "Xs", "Ys", "Zs", "phi", "omega", "kappa", "f"],
    "distortion_offset_printed": ["x", "y", "k1", "k2", "q1", "q2", "s1", "s2"],
    "distortion_offset_brown": ["x", "y", "k1", "k2", "p1", "p2", "s1", "s2"],
}


def test_required_signatures():
    import inspect
    assert sorted(REQUIRED) == [s.name for s in symbolic.codegen_specs()]
    for name, args in REQUIRED.items():
        assert list(inspect.signature(getattr(gen, name)).parameters) == args, name
        assert "Paper:" in getattr(gen, name).__doc__


# ---------------------------------------------------------------- samplers
def _angles(rng, n, scale=np.pi):
    return rng.uniform(-scale, scale, n)


def _sample(name, rng, paper):
    """Inputs for ``name``; ``paper`` = coordinates ~1e4 mm with spans ~1e2 mm (cancellation regime)."""
    u = rng.uniform
    if name == "rotation_matrix":
        return [_angles(rng, N, 0.3 if paper else np.pi) for _ in range(3)]
    if name in ("collinearity_xy", "collinearity_jacobian", "collinearity_depth"):
        base = u(-1.5e4, 1.5e4, 3) if paper else np.zeros(3)
        span = 1e2 if paper else 10.0
        P = base + u(-span, span, (N, 3))
        S = base + np.array([0.0, 0.0, 8 * span]) + u(-span / 10, span / 10, (N, 3))
        ang = [_angles(rng, N, 0.2) for _ in range(3)]
        f = u(50, 70, N) if paper else u(1, 100, N)
        return [P[:, 0], P[:, 1], P[:, 2], S[:, 0], S[:, 1], S[:, 2], *ang] + ([] if name == "collinearity_depth"
                                                                             else [f])
    if name in ("distortion_offset_printed", "distortion_offset_brown"):
        lim = 18.0 if paper else 1.0
        xy = [u(-lim, lim, N), u(-lim, lim, N)]
        if paper:
            coef = [np.full(N, -0.1097 / 57.3 ** 2), np.full(N, -0.0137 / 57.3 ** 4)] + [u(-1e-5, 1e-5, N) for _ in range(4)]
        else:
            coef = [u(-0.2, 0.2, N) for _ in range(6)]
        return xy + coef
    raise KeyError(name)


def _reference(spec, inputs):
    f = sp.lambdify(spec.args, list(spec.outputs), modules="mpmath")
    rows = []
    with mpmath.workdps(50):
        for j in range(N):
            vals = f(*[mpmath.mpf(float(a[j])) for a in inputs])
            rows.append([mpmath.mpf(v) for v in vals])
    return rows


def _as_rows(spec, out):
    if spec.kind == "scalar":
        return np.asarray(out)[:, None]
    if spec.kind == "tuple":
        return np.stack(out, axis=-1)
    return np.asarray(out).reshape(N, -1)


SPECS = {s.name: s for s in symbolic.codegen_specs()}


@pytest.mark.parametrize("paper", [False, True], ids=["random", "paper_scale"])
@pytest.mark.parametrize("name", sorted(SPECS))
def test_generated_matches_50_digit_sympy(name, paper):
    spec = SPECS[name]
    rng = np.random.default_rng(sorted(SPECS).index(name) + 100 * paper)
    inputs = _sample(name, rng, paper)
    got = _as_rows(spec, getattr(gen, name)(*inputs))
    ref = _reference(spec, inputs)
    worst = 0.0
    for j in range(N):
        for c, r in enumerate(ref[j]):
            err = abs(mpmath.mpf(float(got[j, c])) - r)
            rel = float(err / abs(r)) if r != 0 else float(err)
            worst = max(worst, rel)
    assert worst <= RTOL, f"{name}: worst relative error {worst:.3g}"


def test_vectorised_over_batch_axes():
    phi = np.zeros((2, 3))
    R = gen.rotation_matrix(phi, 0.1, np.array([0.0, 0.2, 0.4]))
    assert R.shape == (2, 3, 3, 3)
    assert np.allclose(R[1, 2], gen.rotation_matrix(0.0, 0.1, 0.4))
    J = gen.collinearity_jacobian(np.ones((4, 1)), 2.0, 3.0, 0.0, 0.0, 100.0, 0.1, 0.2, np.zeros(5), 50.0)
    assert J.shape == (4, 5, 2, 9)
    x, y = gen.collinearity_xy(1.0, 2.0, 3.0, 0.0, 0.0, 100.0, 0.0, 0.0, 0.0, 50.0)
    assert np.shape(x) == () and np.isclose(x, -50 * 1 / (3 - 100))
    w = gen.collinearity_depth(np.arange(6.0).reshape(2, 3), 0, 0, 0, 0, 0, 0, 0, 0)
    assert w.shape == (2, 3) and np.all(w == 0)


def test_handwritten_camera_module_agrees_with_generated():
    """rotref.camera (hand-written) against the generated reference functions, same conventions."""
    cam = pytest.importorskip("rotref.camera")
    rng = np.random.default_rng(7)
    ang = rng.uniform(-0.5, 0.5, (20, 3))
    R = cam.rotation_matrix(ang[:, 0], ang[:, 1], ang[:, 2])
    assert np.allclose(R, gen.rotation_matrix(ang[:, 0], ang[:, 1], ang[:, 2]), rtol=1e-14, atol=1e-15)
    P = rng.uniform(-1e3, 1e3, (20, 3))
    S = np.array([100.0, -50.0, 5000.0])
    xy = cam.project(P, S, ang, 57.3, principal_point=(0.0, 0.0))
    gx, gy = gen.collinearity_xy(*P.T, *S, *ang.T, 57.3)
    assert np.allclose(xy, np.stack([gx, gy], -1), rtol=1e-12, atol=1e-12)
    pts = rng.uniform(-0.3, 0.3, (20, 2))
    coef = dict(k1=-0.1097, k2=-0.0137, q1=1e-3, q2=-2e-3, s1=5e-4, s2=-5e-4)
    for model, fn in (("printed", gen.distortion_offset_printed), ("brown", gen.distortion_offset_brown)):
        got = cam.distortion_offset(pts, model=model, **coef)
        want = np.stack(fn(*pts.T, *coef.values()), -1)
        assert np.allclose(got, want, rtol=1e-13, atol=1e-16), model


def test_the_runtime_uses_every_generated_kernel():
    """Each generated function is called by a runtime module (none is kept for the tests alone)."""
    text = "".join(p.read_text(encoding="utf-8") for p in (ROOT / "rotref").rglob("*.py")
                   if p.name != "_generated.py" and "symbolic" not in p.parts)
    for s in symbolic.codegen_specs():
        assert f"_generated.{s.name}(" in text, s.name


def test_projection_is_the_generated_collinearity():
    """photogrammetry._project is eq. 9 from the generated kernels, with the camera-frame depth w."""
    from rotref import camera, photogrammetry

    rng = np.random.default_rng(11)
    P = rng.uniform(-500, 500, (7, 3))
    S, ang = np.array([100.0, -50.0, 3000.0]), np.array([0.1, -0.2, 0.3])
    xy, w = photogrammetry._project(P, S, ang, 57.3, np.array([0.5, -0.25]))
    assert np.allclose(xy, camera.project(P, S, ang, 57.3, (0.5, -0.25), "plus"), rtol=1e-13, atol=1e-13)
    assert np.allclose(w, camera.camera_coordinates(P, S, ang)[..., 2], rtol=1e-13)


hyp = pytest.importorskip("hypothesis")
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_f = st.integers(-10 ** 7, 10 ** 7).map(lambda k: k / 1000.0)   # mm with 1 um steps, no subnormals
_ang = st.floats(-np.pi, np.pi, allow_nan=False)


@settings(max_examples=40, deadline=None)
@given(_ang, _ang, _ang)
def test_property_rotation_orthonormal(phi, omega, kappa):
    R = gen.rotation_matrix(phi, omega, kappa)
    assert np.allclose(R.T @ R, np.eye(3), atol=1e-14) and np.isclose(np.linalg.det(R), 1.0)


@settings(max_examples=40, deadline=None)
@given(st.lists(_f, min_size=6, max_size=6), _ang, _ang, _ang)
def test_property_depth_is_the_distance_along_the_optical_axis(v, phi, omega, kappa):
    P, S = np.array(v[:3]), np.array(v[3:])
    w = gen.collinearity_depth(*P, *S, phi, omega, kappa)
    R = gen.rotation_matrix(phi, omega, kappa)
    assert abs(w - R[:, 2] @ (P - S)) <= 1e-13 * (np.abs(P - S).sum() + 1.0)
