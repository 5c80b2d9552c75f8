"""The dynamics' wiring (weights and the products' gather) is built once per network and shared
by every run's Dynamics: read-only, and a run on it steps exactly as on a wiring of its own."""

import pytest

from nad.services.organization import DEFAULT_NETWORK
from nad.services.organization.core import OrganizationCore
from nad.services.organization.dynamics import Dynamics, DynamicsParams, Wiring
from nad.services.organization.harness import run_task
from nad.services.organization.network import Couplings, load_network
from tests.organization.test_org_dynamics import random_net


def test_cores_of_one_network_share_one_wiring():
    net = load_network(DEFAULT_NETWORK)
    first, second = OrganizationCore(net), OrganizationCore(net, seed=3)
    wiring = net.couplings.wiring()
    assert first.dyn._W is second.dyn._W is wiring.W
    assert first.dyn._gather is second.dyn._gather is wiring.gather
    assert first.dyn._starts is second.dyn._starts is wiring.starts


def _same_wiring(one: Wiring, other: Wiring) -> bool:
    """The same weights (dense, or CSR's values) and gather, bit for bit."""
    weights = [w.toarray() if hasattr(w, "toarray") else w for w in (one.W, other.W)]
    return weights[0].tobytes() == weights[1].tobytes() and all(
        getattr(one, name).tobytes() == getattr(other, name).tobytes()
        for name in ("gather", "starts")
    )


def _fresh_core() -> OrganizationCore:
    """A core whose Dynamics builds a wiring of its own from the network's matrices."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(Couplings, "wiring", lambda self: Wiring.of(*self.for_dynamics()))
        core = OrganizationCore(load_network(DEFAULT_NETWORK))
    assert core.dyn._W is not core.net.couplings.wiring().W
    return core


@pytest.mark.parametrize("task", ["1A", "2B"])
def test_runs_on_the_shared_wiring_equal_a_run_on_its_own(task):
    alone = run_task(task, 400, core=_fresh_core())
    net = load_network(DEFAULT_NETWORK)
    shared = [run_task(task, 400, core=OrganizationCore(net)) for _ in range(2)]
    for run in shared:  # the second after the first in this process, as an evaluation worker
        assert run.u.tobytes() == alone.u.tobytes()
        assert run.m.tobytes() == alone.m.tobytes()
        assert run.transitions == alone.transitions
    # nothing the runs did wrote the shared wiring
    assert _same_wiring(net.couplings.wiring(), Wiring.of(*net.couplings.for_dynamics()))


@pytest.mark.parametrize("sparse", [False, True])
def test_dynamics_on_one_wiring_step_as_dynamics_built_alone(sparse):
    rng, A, H, G, M = random_net(751, 17)
    params = DynamicsParams(noise=0.01, seed=752)
    wiring = Wiring.of(A, H, G, sparse=sparse)
    alone = Dynamics(A, H, G, M, params, sparse=sparse)
    wired = [Dynamics.wired(wiring, M, params) for _ in range(2)]
    for _ in range(200):
        s_beh = rng.uniform(-0.4, 0.8, 17) * (rng.random(17) < 0.6)
        s_mot = rng.uniform(0.0, 0.8, 17) * (rng.random(17) < 0.2)
        for dyn in (alone, *wired):
            dyn.s_beh[:], dyn.s_mot[:] = s_beh, s_mot
            dyn.step()
        for dyn in wired:
            assert dyn.x.tobytes() == alone.x.tobytes()
    assert _same_wiring(wiring, Wiring.of(A, H, G, sparse=sparse))
