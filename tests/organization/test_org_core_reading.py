"""The organization core's per-step readings (patience counts, active motors, bindings) agree
with the loops they replaced: each neuron's own count, kept step by step."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from nad.bus_schemas import GoalRequest
from nad.services.organization.core import OrganizationCore

CORE = OrganizationCore.from_file()


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), p_on=st.sampled_from([0.02, 0.3, 0.9, 0.99]))
def test_patience_fires_at_the_step_the_per_neuron_counts_say(seed, p_on):
    core = OrganizationCore(CORE.net)
    core.request(GoalRequest(action="set", goal="deliver", params={}))
    core._apply_pending([])
    rng = np.random.default_rng(seed)
    counts = [0] * len(core._patient)
    for _ in range(300):
        ons = tuple(int(on) for on in rng.random(len(counts)) < p_on)
        counts = [c + 1 if on else 0 for c, on in zip(counts, ons, strict=True)]
        core._count_on(ons)
        expected = [j for j, (c, p) in enumerate(zip(counts, core._patience, strict=True)) if c > p]
        events: list = []
        restarted = core._check_progress(events)
        assert restarted == bool(expected)
        if expected:
            names = ", ".join(core.net.labels[core._patient[j]] for j in expected)
            assert names in events[0].reason
            counts = [0] * len(counts)  # regenerated or failed: the counts start again
            if core.goal is None:
                return


def test_a_step_reads_motors_and_bindings_as_the_activations_say():
    core = OrganizationCore(CORE.net)
    rng = np.random.default_rng(1)
    for _ in range(20):
        core.dyn.x[:] = rng.choice([-0.2, 0.0, -0.0, 0.3], 2 * core.net.n)
        result = core.step()
        motors = [i for i, c in enumerate(core.net.categories) if c == "motor"]
        u = core.dyn.u
        assert result.active == [(i, core.net.labels[i], float(u[i])) for i in motors if u[i] > 0]
        on = [(b.variable, b.value) for b in core.net.bindings if u[b.neuron] > 0]
        assert core._reading.bound == on
