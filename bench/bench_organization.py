"""Step time of the organization dynamics (both layers), fast path vs. the literal loop.

Prints microseconds per step (median of batches) for the Khepera network (N=106, dense), synthetic
random networks of N=1,000 (dense and sparse) and N=10,000 (sparse), the literal per-neuron loop
of eqs. (1)-(9) measured in the same run, and the ratios. Targets (issue 15): <= 15 us at N=106, <= 0.5 ms at
N=10,000. Run: python bench/bench_organization.py [--quick]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "organization"))
from org_literal import literal_step  # noqa: E402

from nad.services.organization.core import OrganizationCore  # noqa: E402
from nad.services.organization.dynamics import Dynamics, DynamicsParams  # noqa: E402


def synthetic(n: int, seed: int = 0):
    """About 3 AND, 1 OR and 1 inhibition entry per row, forward-only (acyclic), like the notes."""
    rng = np.random.default_rng(seed)

    def band(per_row: float, values) -> sp.csr_matrix:
        nnz = int(per_row * n)
        rows = rng.integers(1, n, nnz)
        cols = (rows - rng.integers(1, 50, nnz)).clip(0)
        keep = rows != cols
        return sp.csr_matrix(
            (rng.choice(values, keep.sum()), (rows[keep], cols[keep])), shape=(n, n)
        )

    A = band(3, [0.15, 0.2, 0.25]) + sp.diags(rng.choice([0.0, 0.25, 0.75], n))
    H = band(1, [0.25])
    G = band(1, [0.3, 0.5])
    G = G - G.multiply((A + H) > 0)  # (A + H) * gamma = 0
    G.eliminate_zeros()
    M = (rng.random(n) < 0.05) * 0.75
    return A.tocsr(), H.tocsr(), G.tocsr(), M


def time_steps(dyn: Dynamics, steps: int, batches: int) -> float:
    dyn.s_beh[:] = 0.3
    dyn.s_mot[::20] = 0.75
    per_batch = []
    for _ in range(batches):
        t0 = time.perf_counter()
        for _ in range(steps):
            dyn.step()
        per_batch.append((time.perf_counter() - t0) / steps)
    return statistics.median(per_batch) * 1e6


def time_literal(A, H, G, M, steps: int) -> float:
    n = A.shape[0]
    dense = [np.asarray(x.toarray() if sp.issparse(x) else x) for x in (A, H, G)]
    lists = [d.tolist() for d in dense]
    u, m = np.full(n, -0.5), np.full(n, -0.5)
    s_beh, s_mot = np.full(n, 0.3), np.zeros(n)
    t0 = time.perf_counter()
    for _ in range(steps):
        u, m = literal_step(
            u, m, *lists, list(M), s_beh, s_mot, tau=2.0, h=-0.5, c_mot=0.35, beta=100.0, dt=1.0
        )
    return (time.perf_counter() - t0) / steps * 1e6


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer batches (smoke run)")
    args = parser.parse_args()
    batches = 5 if args.quick else 25
    params = DynamicsParams(noise=0.0)
    rows = []

    core = OrganizationCore.from_file()
    net = core.net
    khepera = Dynamics(net.A, net.H, net.gamma, net.M, params)
    fast = time_steps(khepera, 2000, batches)
    lit = time_literal(net.A, net.H, net.gamma, net.M, 3 if args.quick else 10)
    rows.append(("N=106 khepera, dense", fast, lit, "measured"))

    A, H, G, M = synthetic(1000)
    dense = time_steps(Dynamics(A, H, G, M, params, sparse=False), 200, batches)
    sparse = time_steps(Dynamics(A, H, G, M, params, sparse=True), 200, batches)
    lit1k = time_literal(A, H, G, M, 1)
    rows.append(("N=1,000 synthetic, dense", dense, lit1k, "measured"))
    rows.append(("N=1,000 synthetic, sparse", sparse, lit1k, "measured"))

    A, H, G, M = synthetic(10_000)
    sparse10k = time_steps(Dynamics(A, H, G, M, params, sparse=True), 50, batches)
    lit10k = lit1k * 100.0  # the literal loop is O(N^2): minutes per step, not run
    rows.append(("N=10,000 synthetic, sparse", sparse10k, lit10k, "estimated N^2 from N=1,000"))

    # The node calls the whole core step (stimulus mapping + dynamics + bookkeeping).
    from nad.services.organization.harness import run_task

    t0 = time.perf_counter()
    run = run_task("1A", 300, core=OrganizationCore(net), settle=10**9)
    core_us = (time.perf_counter() - t0) / len(run.u) * 1e6

    print(f"{'case':32s} {'fast us/step':>13s} {'literal us/step':>16s} {'speed-up':>10s}  literal")
    for name, f, lit_us, how in rows:
        print(f"{name:32s} {f:13.1f} {lit_us:16.0f} {lit_us / f:9.0f}x  {how}")
    print(
        f"targets: N=106 <= 15 us -> {rows[0][1]:.1f} us ({'met' if rows[0][1] <= 15 else 'MISSED'}, "
        f"ratio {rows[0][1] / 15:.2f}); N=10,000 <= 500 us -> {sparse10k:.0f} us "
        f"({'met' if sparse10k <= 500 else 'MISSED'}, ratio {sparse10k / 500:.2f})"
    )
    print(f"whole OrganizationCore.step + scripted world (task 1A): {core_us:.0f} us/step")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
