"""The fused dynamics step gives the state of the step it replaced bit for bit: numpy calls in
the equations' order, one per term, a noise draw per step (the reference below)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from nad.services.organization.core import OrganizationCore
from nad.services.organization.dynamics import Dynamics, DynamicsParams
from tests.organization.test_org_dynamics import random_net


class Reference:
    """The step as it was: every term its own call, products left to right, noise per step."""

    def __init__(self, A, H, G, M, params: DynamicsParams, W):
        n = len(M)
        a_off, h_off = A.copy(), H.copy()
        np.fill_diagonal(a_off, 0.0)
        np.fill_diagonal(h_off, 0.0)
        self.and_rows = [np.flatnonzero(a_off[i]) for i in range(n)]
        self.mot_rows = [
            np.concatenate([np.flatnonzero(a_off[:, i]), np.flatnonzero(h_off[:, i])])
            for i in range(n)
        ]
        self.W, self.M, self.p, self.n = W, np.asarray(M, dtype=float), params, n
        self.const = np.concatenate([np.full(n, params.h), np.full(n, params.h + 1.0)])
        self.rng = np.random.default_rng(params.seed)

    def step(self, x: np.ndarray, stim: np.ndarray) -> None:
        n, p = self.n, self.p
        s = np.tanh(x * (0.5 * p.beta)) * 0.5 + 0.5
        su, sm = s[:n], s[n:]
        prod = np.ones(2 * n)
        for i in range(n):
            for a, j in enumerate(self.and_rows[i]):
                prod[i] = prod[i] * su[j] if a else su[j]
            for a, k in enumerate(self.mot_rows[i]):
                prod[n + i] = prod[n + i] * (1.0 - sm[k]) if a else 1.0 - sm[k]
        ws = self.W @ su  # dense: np.dot; CSR: scipy's mat-vec
        r = np.empty(2 * n)
        r[:n] = ws[n:] * prod[:n] + ws[:n] + sm * p.c_mot
        r[n:] = (sm - su) * self.M - prod[n:]
        r = (((r + stim) + self.const) - x) * (p.dt / p.tau)
        x += r
        if p.noise:
            x += self.rng.standard_normal(2 * n) * (p.noise * np.sqrt(p.dt))


def _compare(dyn: Dynamics, ref: Reference, rng, steps: int) -> None:
    n = dyn.n
    x = dyn.x.copy()
    for _ in range(steps):
        dyn.s_beh[:] = rng.uniform(-0.4, 0.8, n) * (rng.random(n) < 0.6)
        dyn.s_mot[:] = rng.uniform(0.0, 0.8, n) * (rng.random(n) < 0.2)
        ref.step(x, np.concatenate([dyn.s_beh, dyn.s_mot]))
        dyn.step()
        assert dyn.x.tobytes() == x.tobytes()


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    n=st.integers(1, 30),
    sparse=st.booleans(),
    noise=st.sampled_from([0.0, 0.01]),
)
def test_fused_step_equals_the_step_term_by_term(seed, n, sparse, noise):
    rng, A, H, G, M = random_net(seed, n)
    params = DynamicsParams(noise=noise, seed=seed)
    dyn = Dynamics(A, H, G, M, params, sparse=sparse)
    dyn.x[:] = rng.uniform(-0.7, 0.7, 2 * n) * (rng.random(2 * n) < 0.7)
    _compare(dyn, Reference(A, H, G, M, params, dyn._W), rng, 70)  # past a noise block


def test_the_shipped_network_steps_as_before_with_its_noise():
    core = OrganizationCore.from_file()
    A, H, G = (np.asarray(m, dtype=float) for m in core.net.couplings.for_dynamics())
    rng = np.random.default_rng(11)
    core.dyn.x[:] = rng.uniform(-0.7, 0.7, 2 * core.dyn.n)
    ref = Reference(A, H, G, core.net.M, core.dyn.params, core.dyn._W)
    _compare(core.dyn, ref, rng, 200)


def test_a_large_network_draws_its_noise_in_smaller_blocks_with_the_same_stream():
    rng, A, H, G, M = random_net(5, 400)
    params = DynamicsParams(noise=0.01, seed=5)
    dyn = Dynamics(A, H, G, M, params)
    assert len(dyn._noise_block) == 40  # 32768 values of 800 a step
    _compare(dyn, Reference(A, H, G, M, params, dyn._W), rng, 45)
