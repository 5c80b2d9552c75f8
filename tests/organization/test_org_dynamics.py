"""The vectorized dynamics agree with the literal per-neuron loop of eqs. (1)-(9)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nad.services.organization.dynamics import Dynamics, DynamicsParams
from tests.organization.org_literal import literal_step

PALETTE = [0.15, 0.2, 0.25, 0.5, 0.75]


def random_net(seed: int, n: int):
    rng = np.random.default_rng(seed)
    A = (rng.random((n, n)) < 0.25) * rng.choice(PALETTE, (n, n))
    H = (rng.random((n, n)) < 0.15) * rng.choice(PALETTE, (n, n))
    G = (rng.random((n, n)) < 0.2) * rng.choice([0.3, 0.5], (n, n))
    G[(A + H) > 0] = 0.0  # (A + H) * gamma = 0
    np.fill_diagonal(G, 0.0)
    M = (rng.random(n) < 0.3) * 0.75
    return rng, A, H, G, M


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    n=st.integers(1, 24),
    sparse=st.booleans(),
    noise=st.sampled_from([0.0, 0.01]),
    tau=st.sampled_from([2.0, 4.0]),
)
def test_fast_matches_literal_loop(seed, n, sparse, noise, tau):
    rng, A, H, G, M = random_net(seed, n)
    params = DynamicsParams(tau=tau, h=-0.5, c_mot=0.35, beta=100.0, dt=1.0, noise=noise, seed=seed)
    dyn = Dynamics(A, H, G, M, params, sparse=sparse)
    assert dyn.sparse is sparse
    dyn.x[:] = rng.uniform(-0.7, 0.7, 2 * n)
    noise_rng = np.random.default_rng(seed)  # the same stream the fast path draws from
    moved = 0.0
    for _ in range(15):
        dyn.s_beh[:] = rng.uniform(-0.4, 0.8, n)
        dyn.s_mot[:] = rng.uniform(0.0, 0.8, n)
        draw = noise_rng.standard_normal(2 * n) * noise if noise else None
        before = dyn.x.copy()
        dyn.step()
        # Each step from the same state: over many steps the steep sigmoid (slope beta / 4 = 25)
        # amplifies round-off of the different summation orders beyond any fixed tolerance.
        u, m = literal_step(
            before[:n].copy(),
            before[n:].copy(),
            A,
            H,
            G,
            M,
            dyn.s_beh,
            dyn.s_mot,
            tau=tau,
            h=-0.5,
            c_mot=0.35,
            beta=100.0,
            dt=1.0,
            noise=draw,
        )
        np.testing.assert_allclose(dyn.u, u, rtol=0, atol=1e-12)
        np.testing.assert_allclose(dyn.m, m, rtol=0, atol=1e-12)
        moved = max(moved, float(np.abs(dyn.x - before).max()))
    assert moved > 1e-3  # the comparison saw real dynamics, not a frozen state


def test_sparse_and_dense_paths_agree_on_a_large_net():
    _, A, H, G, M = random_net(7, 120)
    params = DynamicsParams(noise=0.0)
    dense, sparse = (
        Dynamics(A, H, G, M, params, sparse=False),
        Dynamics(A, H, G, M, params, sparse=True),
    )
    for d in (dense, sparse):
        d.s_beh[:] = np.linspace(0, 0.8, 120)
        d.s_mot[::7] = 0.75
    for _ in range(30):
        dense.step()
        sparse.step()
    np.testing.assert_allclose(dense.x, sparse.x, rtol=0, atol=1e-12)
    assert (dense.u > 0).any() and (dense.m > 0).any()


def test_sparse_path_is_chosen_above_the_threshold():
    n = 600
    eye = np.zeros((n, n))
    assert Dynamics(eye, eye, eye, np.zeros(n), DynamicsParams()).sparse
    assert not Dynamics(
        eye[:10, :10], eye[:10, :10], eye[:10, :10], np.zeros(10), DynamicsParams()
    ).sparse


def test_a_single_neuron_relaxes_to_its_fixed_point():
    # tau du = -u + h + s  ->  u* = h + s (below threshold, no self-excitation)
    z = np.zeros((1, 1))
    dyn = Dynamics(z, z, z, np.zeros(1), DynamicsParams(tau=2.0, dt=1.0, h=-0.5))
    dyn.s_beh[:] = 0.3
    for _ in range(80):
        dyn.step()
    assert dyn.u[0] == pytest.approx(-0.2, abs=1e-9)
    assert dyn.m[0] == pytest.approx(-0.5, abs=1e-9)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"tau": 1.0, "dt": 1.0}, "dt/tau"),
        ({"h": 0.1}, "negative"),
        ({"noise": -1.0}, "noise"),
    ],
)
def test_bad_parameters_are_rejected(kwargs, match):
    z = np.zeros((2, 2))
    with pytest.raises(ValueError, match=match):
        Dynamics(z, z, z, np.zeros(2), DynamicsParams(**kwargs))


def test_negative_coupling_and_self_inhibition_are_rejected():
    z = np.zeros((2, 2))
    with pytest.raises(ValueError, match="negative"):
        Dynamics(np.array([[0, -0.2], [0, 0]]), z, z, np.zeros(2), DynamicsParams())
    with pytest.raises(ValueError, match="diagonal"):
        Dynamics(z, z, np.eye(2) * 0.5, np.zeros(2), DynamicsParams())


@pytest.mark.parametrize("dt", [0.25, 0.04])
def test_noise_is_scaled_by_the_square_root_of_dt(dt):
    """Euler-Maruyama: per step the noise has std noise * sqrt(dt), so refining dt keeps the
    noise per unit time (the test above runs at dt = 1, where the scaling is invisible)."""
    rng, A, H, G, M = random_net(3, 10)
    start = rng.uniform(-0.5, 0.5, 20)
    moved = {}
    for noise in (0.0, 0.02):
        dyn = Dynamics(A, H, G, M, DynamicsParams(dt=dt, noise=noise, seed=11))
        dyn.x[:] = start
        dyn.step()
        moved[noise] = dyn.x.copy()
    draw = np.random.default_rng(11).standard_normal(20)
    np.testing.assert_allclose(
        moved[0.02] - moved[0.0], draw * 0.02 * math.sqrt(dt), rtol=0, atol=1e-12
    )


def test_column_products_equal_reduceat_bit_for_bit():
    from nad.services.organization.dynamics import ColumnProducts, _segments

    rng = np.random.default_rng(3)
    sig = np.append(rng.uniform(0, 1, 200), 1.0)  # the last slot is the constant 1.0
    rows = [rng.integers(0, 200, rng.integers(0, 12)) for _ in range(300)]  # some rows empty
    gather, starts = _segments(rows, 200)
    expected = np.multiply.reduceat(sig[gather], starts)
    out = np.empty(len(rows))
    ColumnProducts(gather, starts)(sig, out)
    assert np.array_equal(out, expected)
    assert (out == 1.0).sum() == sum(r.size == 0 for r in rows)
