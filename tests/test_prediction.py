import numpy as np
import pytest

from mpc_depth.control.prediction import prediction_matrices


@pytest.mark.parametrize("p,m", [(80, 8), (10, 3), (5, 5), (1, 1)])
def test_prediction_matches_direct_simulation(paper_model, rng, p, m):
    """Y_p = S_x Δx + I_c y + S_u ΔU against stepping the velocity-form model (eqs. 3-4)."""
    pred = prediction_matrices(paper_model, p, m)
    A, B, C = paper_model.A, paper_model.B.ravel(), paper_model.C.ravel()
    for _ in range(5):
        dx = rng.normal(size=2) * [0.1, 0.05]
        y = rng.normal()
        dU = rng.normal(size=m) * 3.0
        expected = np.empty(p)
        x, yk = dx.copy(), y
        for i in range(p):
            du = dU[i] if i < m else 0.0
            x = A @ x + B * du
            yk = C @ x + yk
            expected[i] = yk
        predicted = pred.S_x @ dx + pred.I_c.ravel() * y + pred.S_u @ dU
        np.testing.assert_allclose(predicted, expected, rtol=0, atol=1e-12)


def test_structure(paper_model):
    pred = prediction_matrices(paper_model, 80, 8)
    assert pred.S_u.shape == (80, 8) and pred.S_x.shape == (80, 2)
    np.testing.assert_array_equal(pred.I_delta, np.tril(np.ones((8, 8))))
    assert np.all(np.triu(pred.S_u[:8], 1) == 0)  # causal: a move cannot act before it is made
    # U = u(k-1) 1 + I_Δ ΔU: the cumulative sum
    dU = np.arange(1.0, 9.0)
    np.testing.assert_allclose(pred.I_delta @ dU, np.cumsum(dU))


@pytest.mark.parametrize("p,m", [(5, 6), (5, 0)])
def test_invalid_horizons(paper_model, p, m):
    with pytest.raises(ValueError, match="control_horizon"):
        prediction_matrices(paper_model, p, m)


def test_prediction_is_frozen(paper_model):
    import dataclasses

    with pytest.raises(dataclasses.FrozenInstanceError):
        prediction_matrices(paper_model, 10, 3).S_u = None
