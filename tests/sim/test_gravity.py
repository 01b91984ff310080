"""EGM96 spherical-harmonic field against satkit.gravity (Montenbruck–Gill, Rust) at random points."""
import sys
from pathlib import Path

import numpy as np
import pytest

from sim.forces.gravity import GravityField, load_gfc
from sim.forces.j2 import J2Gravity

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "physics"))
from satkit_oracle import oracle  # noqa: E402


def _points(n=50, seed=3):
    rng = np.random.default_rng(seed)
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    return u * rng.uniform(6.6e6, 7.5e6, size=(n, 1))


@pytest.mark.skipif(oracle() is None, reason="satkit not installed")
def test_egm96_20x20_matches_satkit():
    sk = oracle()
    field = GravityField(20, 20)
    worst = 0.0
    for r in _points():
        ref = np.asarray(sk.gravity(r, model=sk.gravmodel.egm96, degree=20, order=20))
        worst = max(worst, np.linalg.norm(field.acceleration(r) - ref))
    # notes: ~2e-15 m/s^2 expected (float rounding); 1e-12 m/s^2 moves a LEO orbit < 1 mm/week
    assert worst < 1e-12


def test_degree2_zonal_equals_j2_model():
    gm, radius, cbar, _ = load_gfc()
    field = GravityField(2, 0)
    j2 = J2Gravity(gm, -np.sqrt(5.0) * cbar[2, 0], radius)
    for r in _points(10):
        # identical formula in two forms: agreement to float rounding (1e-14 of 9 m/s^2)
        assert np.allclose(field.acceleration(r), j2.acceleration(r), rtol=0, atol=1e-13)


def test_bad_degree_rejected():
    with pytest.raises(ValueError, match="force_model.gravity.degree"):
        GravityField(40, 40)
