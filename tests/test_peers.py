"""rotref.peers: the harness that runs third-party circle fits through the checker (the verdicts
themselves are asserted by the book's peers chapter)."""

import os

import numpy as np
import pytest

from rotref import peers


def test_captured_stderr_catches_file_descriptor_writes():
    sink = []
    with peers.captured_stderr(sink):
        os.write(2, b" ** On entry to DLASCL parameter number 4 had an illegal value\n")
        os.write(1, b"from fortran\n")
    assert "DLASCL" in "".join(sink) and "from fortran" in "".join(sink)


def test_project_to_plane_keeps_distances():
    rng = np.random.default_rng(1)
    pts = rng.normal(size=(6, 3)) * [10, 10, 0] + [100, -50, 20]
    c, e1, e2, uv = peers.project_to_plane(pts)
    assert np.allclose(c + uv[:, :1] * e1 + uv[:, 1:] * e2, pts, atol=1e-9)


def test_origin_shift_zero_for_invariant_fit():
    xy = [[0.0, 10.0], [10.0, 0.0], [0.0, -10.0], [-7.0, 7.1]]
    taubin = peers.fit_function("taubinSVD")
    assert peers.origin_shift(taubin, np.asarray(xy) + 5000.0) < 1e-9


def test_reason_refuses_unknown_failures():
    class O:
        id, detail, worst_field = "x", "something new", "radius"

    with pytest.raises(ValueError, match="no reason known"):
        peers.reason(peers.PEERS[3], O())
