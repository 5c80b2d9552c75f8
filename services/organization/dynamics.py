"""Two-layer neural attractor dynamics (eqs. 1-9 of the paper), vectorized.

Index convention (row = receiver): A[i, j], H[i, j] and gamma[i, j] mean "j acts on i".

Behavioral layer (eqs. 1-5), for every neuron i:
    tau du_i = -u_i + h + s_beh_i + c_mot sig(m_i) + A_ii sig(u_i)
               + [sum_{j!=i, A_ij>0} A_ij sig(u_j)] * prod_{j!=i, A_ij>0} sig(u_j)
               + sum_{j!=i} H_ij sig(u_j) - sum_{j!=i} gamma_ij sig(u_j)
Motivational layer (eqs. 6-9):
    tau dm_i = -m_i + h + s_mot_i + M_ii sig(m_i) - M_ii sig(u_i)
               + 1 - prod_{k!=i} (1 - sign(A_ki) sig(m_k)) * prod_{k!=i} (1 - sign(H_ki) sig(m_k))
with sig(x) = 1 / (1 + exp(-beta x)). gamma is stored positive and subtracted; A, H >= 0.

One explicit Euler step per call. Both products are evaluated without logarithms by gathering the
factors of every row into one flat buffer and reducing it with ``np.multiply.reduceat`` (for large
N column by column, see ColumnProducts); a row without factors points at a constant 1.0 slot. The linear terms are one mat-vec (dense numpy for
small N, scipy CSR for large N). A small network is built from dense arrays and never imports
scipy (its import is a quarter of a second of every robot process's start-up).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    import scipy.sparse as sp

SPARSE_THRESHOLD = 500  # above this N, CSR mat-vecs beat dense ones (see bench_organization.py)
MAX_DT_OVER_TAU = 0.5  # above this Euler produces spurious switching (measured: dt/tau 1.1-1.7)
# steps of noise drawn at once (a draw per step cost more than the rest of a step's noise),
# fewer for a large network: a block holds at most NOISE_VALUES values (256 kB)
NOISE_BLOCK, NOISE_VALUES = 64, 32768


@dataclass(frozen=True)
class DynamicsParams:
    """Parameters of the neural attractor dynamics: time constant, resting level h, motivation
    coupling c_mot, sigmoid steepness beta, step, noise and its seed."""

    tau: float = 2.0
    h: float = -0.5
    c_mot: float = 0.35
    beta: float = 100.0
    dt: float = 1.0
    noise: float = 0.0  # std of the per-step noise on u and m, scaled by sqrt(dt)
    seed: int | None = 0

    def check(self) -> None:
        if not self.tau > 0 or not self.dt > 0:
            raise ValueError(f"tau and dt must be positive (tau={self.tau}, dt={self.dt})")
        if self.dt / self.tau > MAX_DT_OVER_TAU:
            raise ValueError(
                f"dt/tau = {self.dt / self.tau:g} exceeds {MAX_DT_OVER_TAU}: Euler steps that large "
                "produce spurious switching; lower dt or raise tau"
            )
        if self.h >= 0:
            raise ValueError(f"h must be negative (resting level), got {self.h}")
        if self.noise < 0:
            raise ValueError(f"noise must be >= 0, got {self.noise}")


def _as_csr(mat) -> sp.csr_matrix:
    import scipy.sparse as sp  # large networks only

    return mat.tocsr() if sp.issparse(mat) else sp.csr_matrix(np.asarray(mat, dtype=float))


def _as_dense(mat) -> np.ndarray:
    """A float array of a coupling matrix given dense or as a scipy sparse matrix."""
    return mat.toarray() if hasattr(mat, "toarray") else np.array(mat, dtype=float)


def _nonzero_rows(mat: Any, n: int) -> list[np.ndarray]:
    """Per row the columns of its non-zero entries, ascending (CSR's indices, or a dense row's)."""
    if isinstance(mat, np.ndarray):
        return [np.flatnonzero(mat[i]) for i in range(n)]
    return [mat.indices[mat.indptr[i] : mat.indptr[i + 1]] for i in range(n)]


class ColumnProducts:
    """Row products of gathered factors, one column at a time: for large N.

    ``reduceat`` pays per segment, which dominates at N=10,000 (about 3/4 of a step). Here the
    rows are sorted by their number of factors, longest first, so the j-th factors of every row
    that has one form one contiguous slice: a product over K factors is K vector multiplies. Each
    row multiplies its factors in the same order as ``reduceat`` does, so the results are equal
    bit for bit."""

    def __init__(self, gather: np.ndarray, starts: np.ndarray):
        lengths = np.diff(np.append(starts, gather.size))
        order = np.argsort(-lengths, kind="stable")
        self._unsort = np.empty_like(order)
        self._unsort[order] = np.arange(order.size)
        counts = [int((lengths > j).sum()) for j in range(int(lengths.max()))]
        self._gather = np.concatenate([gather[starts[order[:c]] + j] for j, c in enumerate(counts)])
        self._values = np.empty(self._gather.size)
        self._sorted = np.empty(order.size)
        offsets = np.cumsum([0, *counts])
        self._columns = [
            (self._values[o : o + c], self._sorted[:c])
            for o, c in zip(offsets, counts, strict=False)
        ]

    def __call__(self, sig: np.ndarray, out: np.ndarray) -> None:
        np.take(sig, self._gather, out=self._values)
        first, whole = self._columns[0]
        whole[:] = first
        for factors, rows in self._columns[1:]:
            np.multiply(rows, factors, out=rows)
        np.take(self._sorted, self._unsort, out=out)


def _segments(rows: list[np.ndarray], dummy: int | list[int]) -> tuple[np.ndarray, np.ndarray]:
    """Flat gather index and reduceat starts; an empty row gathers its constant slot
    (``dummy``: one for every row, or each row's own)."""
    flat: list[np.ndarray] = []
    starts = np.empty(len(rows), dtype=np.intp)
    pos = 0
    for r, idx in enumerate(rows):
        if idx.size == 0:
            idx = np.array([dummy if isinstance(dummy, int) else dummy[r]], dtype=np.intp)
        starts[r] = pos
        pos += idx.size
        flat.append(idx.astype(np.intp))
    return np.concatenate(flat), starts


def _check_couplings(n: int, A: Any, H: Any, G: Any) -> None:
    """A, H and gamma (all CSR, or all dense) are n x n and non-negative; gamma has no diagonal."""
    for name, mat in (("A", A), ("H", H), ("gamma", G)):
        if mat.shape != (n, n):
            raise ValueError(f"{name} has shape {mat.shape}, expected ({n}, {n})")
        values = mat if isinstance(mat, np.ndarray) else mat.data
        if values.size and values.min() < 0:
            raise ValueError(
                f"{name} has negative entries; inhibition belongs in gamma (stored positive)"
            )
    if np.any(G.diagonal() != 0):
        raise ValueError("gamma has a non-zero diagonal (no self-inhibition)")


@dataclass(frozen=True)
class Wiring:
    """What a step reads of the couplings, and nothing it writes: the stacked weight matrix
    and the products' gather (see Dynamics). Nothing writes its arrays, so the Dynamics of
    every run of one network in a process share one Wiring (building it is most of a
    network's set-up). They stay writeable: numpy's calls on read-only operands cost a step
    ~5 k instructions more."""

    n: int
    sparse: bool
    W: Any  # [linear behavioral input ; AND sum] weights: dense, or CSR (sparse)
    gather: np.ndarray
    starts: np.ndarray

    @classmethod
    def of(cls, A, H, gamma, *, sparse: bool | None = None) -> Wiring:
        """The wiring of coupling matrices A, H, gamma (dense or scipy sparse), checked."""
        n = np.shape(A)[0]
        sparse = n > SPARSE_THRESHOLD if sparse is None else sparse
        convert = _as_csr if sparse else _as_dense
        A, H, G = convert(A), convert(H), convert(gamma)
        _check_couplings(n, A, H, G)
        if sparse:
            W, a_off, h_off = _sparse_weights(A, H, G)
            gather, starts = _gather(n, a_off, h_off.tocsc().T, a_off.tocsc().T)
        else:
            W, a_off, h_off = _dense_weights(A, H, G)
            gather, starts = _gather(n, a_off, h_off.T, a_off.T)
        return cls(n, sparse, W, gather, starts)


def _sparse_weights(A, H, G) -> tuple[sp.csr_matrix, sp.csr_matrix, sp.csr_matrix]:
    """The stacked weight matrix (CSR), and the off-diagonal A and H the gather needs."""
    import scipy.sparse as sp  # large networks only

    a_diag = A.diagonal()
    a_off = (A - sp.diags(a_diag)).tocsr()
    a_off.eliminate_zeros()
    h_off = (H - sp.diags(H.diagonal())).tocsr()  # H_ii is ignored (j != i)
    h_off.eliminate_zeros()
    g_off = G.tocsr()
    g_off.eliminate_zeros()
    # One mat-vec gives [linear behavioral input ; AND sum]: rows 0..n-1 and n..2n-1.
    linear = (sp.diags(a_diag) + h_off - g_off).tocsr()
    return sp.vstack([linear, a_off]).tocsr(), a_off, h_off


def _dense_weights(A, H, G) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The stacked weight matrix (dense: the same values as the CSR one's, each the sum of the
    same terms), and the off-diagonal A and H the gather needs."""
    a_diag = np.diag(A).copy()
    a_off, h_off = A.copy(), H.copy()
    np.fill_diagonal(a_off, 0.0)
    np.fill_diagonal(h_off, 0.0)  # H_ii is ignored (j != i)
    linear = np.diag(a_diag) + h_off - G
    return np.vstack([linear, a_off]), a_off, h_off


def _gather(n: int, a_off, h_by_column, a_by_column) -> tuple[np.ndarray, np.ndarray]:
    """Which sigmoid entries each product of eqs. 4 and 8 multiplies (``*_by_column``: the
    off-diagonal H and A transposed, so that a row lists who a neuron excites): the flat
    gather index and the reduceat starts.

    Segments: eq. 8's rows first, then eq. 4's (the step's buffers want them so). Eq. 8's
    factors are sig(m_k) - 1 = -(1 - sig(m_k)) exactly, and a row with an even number of
    them (none included) gets one factor -1.0 more: every row gives -prod exactly
    (rounding is symmetric in sign), which the step adds instead of subtracting prod."""
    # Gather layout of the sigmoid buffer: [sig(u) | sig(m) | sig(m) - 1 | 1.0 | -1.0].
    one, minus_one = 3 * n, 3 * n + 1
    and_rows = _nonzero_rows(a_off, n)
    a_cols, h_cols = _nonzero_rows(a_by_column, n), _nonzero_rows(h_by_column, n)
    mot_rows = []
    for i in range(n):  # eq. 8 reads column i: every k that neuron i excites
        k = 2 * n + np.concatenate([a_cols[i], h_cols[i]]).astype(np.intp)
        mot_rows.append(np.append(k, minus_one) if k.size % 2 == 0 else k)
    return _segments(mot_rows + and_rows, one)


class Dynamics:
    """State u, m and stimuli s_beh, s_mot of N neurons; ``step()`` advances one Euler step."""

    def __init__(self, A, H, gamma, M, params: DynamicsParams, *, sparse: bool | None = None):
        params.check()  # before the couplings, as their errors came before
        self._start(Wiring.of(A, H, gamma, sparse=sparse), M, params)

    @classmethod
    def wired(cls, wiring: Wiring, M, params: DynamicsParams) -> Dynamics:
        """Dynamics on a wiring built before (shared: nothing here writes it)."""
        params.check()
        dyn = cls.__new__(cls)
        dyn._start(wiring, M, params)
        return dyn

    def _start(self, wiring: Wiring, M, params: DynamicsParams) -> None:
        """State and step on ``wiring``, with ``params`` checked already."""
        n = wiring.n
        self.n = n
        self.params = params
        self.sparse = wiring.sparse
        self._k = params.dt / params.tau
        self._half_beta = 0.5 * params.beta
        self._noise_scale = params.noise * math.sqrt(params.dt)
        self._rng = np.random.default_rng(params.seed)

        M = np.asarray(M, dtype=float).reshape(-1)
        if M.shape != (n,) or np.any(M < 0):
            raise ValueError(f"M must be a non-negative vector of length {n} (its diagonal)")
        self.M = M.copy()

        self._W, self._gather, self._starts = wiring.W, wiring.gather, wiring.starts
        # Few neurons: two calls (take, reduceat) beat K multiplies; many: the other way round.
        self._columns = ColumnProducts(self._gather, self._starts) if self.sparse else None
        self._allocate_buffers()

    def _allocate_buffers(self) -> None:
        """State, stimuli and the step's scratch buffers, allocated once."""
        n, params = self.n, self.params
        self.x = np.full(2 * n, params.h)  # [u ; m]
        self.u = self.x[:n]
        self.m = self.x[n:]
        # Stimuli live in one buffer; s_beh and s_mot are views (assign in place: s_beh[:] = ...).
        self._stim = np.zeros(2 * n)
        self.s_beh = self._stim[:n]
        self.s_mot = self._stim[n:]
        # Constant terms: h for both layers, plus the "1 -" of eq. 8 for the motivational one.
        self._const = np.concatenate([np.full(n, params.h), np.full(n, params.h + 1.0)])
        self._sig = np.empty(3 * n + 2)
        self._sig[3 * n :] = (1.0, -1.0)  # the gather's constant entries
        self._g = np.empty(self._gather.size)
        # [linear | AND sum | sig(m) - sig(u)]: the mat-vec writes the first two thirds
        self._e = np.empty(3 * n)
        # [c_mot sig(m) | -prod of eq. 8 | prod of eq. 4 | M]: the products write the middle
        self._f = np.empty(4 * n)
        self._f[3 * n :] = self.M
        self._r = np.empty(2 * n)
        self._c_mot = float(params.c_mot)
        self._noise_block = np.empty((max(1, min(NOISE_BLOCK, NOISE_VALUES // (2 * n))), 2 * n))
        self._noise_rows: list[np.ndarray] = []
        self._ops = self._step_ops()

    def _step_ops(self) -> tuple[Callable[[], object], ...]:
        """The step's numpy calls with their operands bound once (at N ~ 100 a call's overhead,
        not its arithmetic, is the cost: each call of a Python float operand converts it, so
        constants are 0-d arrays; every slice is made here, not per step).

        The terms are those of eqs. 1-9 in the order the equations add them; two calls each
        do the same operation on both layers at once ([AND sum | sig(m) - sig(u)] times [AND
        product | M], then + [c_mot sig(m) | -prod]). Where a -0.0 may now be +0.0 (the -prod
        of a factor 1 - 1, a zero row's sum) it is before + h (or + h + 1), which is non-zero
        and so gives the same value for either zero: the state is the same bit for bit."""
        n, x, sig, e, f, r = self.n, self.x, self._sig, self._e, self._f, self._r
        mul, add, sub, P = np.multiply, np.add, np.subtract, functools.partial
        s2, sig_u, sig_m = sig[: 2 * n], sig[:n], sig[n : 2 * n]
        const = {c: np.array(c) for c in (self._half_beta, 0.5, 1.0, self._c_mot, self._k)}
        # sig(v) = (1 + tanh(beta v / 2)) / 2: tanh is several times cheaper than exp here.
        ops: list[Callable[[], object]] = [
            P(mul, x, const[self._half_beta], s2),
            P(np.tanh, s2, s2),
            P(mul, s2, const[0.5], s2),
            P(add, s2, const[0.5], s2),
            P(sub, sig_m, const[1.0], sig[2 * n : 3 * n]),
        ]
        prods = f[n : 3 * n]
        if self._columns is not None:
            ops.append(P(self._columns, sig, prods))
        else:
            ops.append(P(sig.take, self._gather, None, self._g))
            ops.append(P(np.multiply.reduceat, self._g, self._starts, out=prods))
        if self.sparse:
            ops.append(P(_sparse_matvec, self._W, sig_u, e[: 2 * n]))
        else:
            ops.append(P(np.dot, self._W, sig_u, e[: 2 * n]))
        ops += [
            P(sub, sig_m, sig_u, e[2 * n :]),  # eqs. 7 and 9
            P(mul, sig_m, const[self._c_mot], f[:n]),
            P(mul, e[n:], f[2 * n :], r),  # eq. 4: AND sum times AND product; (eq. 7) times M
            P(add, r[:n], e[:n], r[:n]),  # + self-excitation + OR - inhibition
            P(add, r, f[: 2 * n], r),  # + c_mot sig(m); eq. 8 (its "1 -" sits in the drive)
            P(add, r, self._stim, r),
            P(add, r, self._const, r),
            P(sub, r, x, r),  # r is now the right-hand side tau * dx/dt
            P(mul, r, const[self._k], r),
            P(add, x, r, x),
        ]
        return tuple(ops)

    # -- state -------------------------------------------------------------------------
    def reset(self, mask: np.ndarray | None = None) -> None:
        """Put u and m of the masked neurons (all if None) back to rest (h)."""
        if mask is None:
            self.x[:] = self.params.h
        else:
            self.u[mask] = self.params.h
            self.m[mask] = self.params.h

    def sigmoid(self, values: np.ndarray) -> np.ndarray:
        return 0.5 + 0.5 * np.tanh(self._half_beta * np.asarray(values))

    # -- one Euler step --------------------------------------------------------------------
    def step(self) -> None:
        for op in self._ops:
            op()
        if self._noise_scale:
            rows = self._noise_rows
            if not rows:
                self._draw_noise()
            np.add(self.x, rows.pop(), self.x)

    def _draw_noise(self) -> None:
        """The noise of the next steps (NOISE_BLOCK, or fewer) in one draw: the generator
        gives the same stream in one call as in many (each value takes its bits in turn), and
        the scaling is the same multiply per value."""
        block = self._noise_block
        self._rng.standard_normal(out=block)
        block *= self._noise_scale
        self._noise_rows[:] = list(block[::-1])  # pop() takes them first to last


def _sparse_matvec(W: Any, v: np.ndarray, out: np.ndarray) -> None:
    out[:] = W @ v
