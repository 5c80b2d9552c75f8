"""Plain per-neuron loop of eqs. (1)-(9), written straight from the paper for cross-checking."""

from __future__ import annotations

import math

import numpy as np


def sigma(x: float, beta: float) -> float:
    z = -beta * x
    if z > 700:  # exp would overflow; the limit is exactly representable as ~0
        return 0.0
    return 1.0 / (1.0 + math.exp(z))


def sign(x: float) -> float:
    return float(x > 0) - float(x < 0)


def literal_step(u, m, A, H, G, M, s_beh, s_mot, *, tau, h, c_mot, beta, dt, noise=None):
    """One Euler step; A, H, G dense n x n (row = receiver), M the diagonal as a vector."""
    n = len(u)
    su = [sigma(u[j], beta) for j in range(n)]
    sm = [sigma(m[j], beta) for j in range(n)]
    new_u = np.empty(n)
    new_m = np.empty(n)
    for i in range(n):
        selfexc = A[i][i] * su[i]  # eq. 3
        and_sum, and_prod, has_and = 0.0, 1.0, False
        or_sum, inh = 0.0, 0.0
        for j in range(n):
            if j == i:
                continue
            if A[i][j] > 0:  # eq. 4: only entries with A_ij > 0 take part
                has_and = True
                and_sum += A[i][j] * su[j]
                and_prod *= sign(A[i][j]) * su[j]
            or_sum += H[i][j] * su[j]
            inh += G[i][j] * su[j]  # eq. 5
        exc = (and_sum * and_prod if has_and else 0.0) + or_sum
        du = -u[i] + h + s_beh[i] + c_mot * sm[i] + selfexc + exc - inh  # eq. 1
        p_a, p_h = 1.0, 1.0
        for k in range(n):
            if k == i:
                continue
            p_a *= 1.0 - sign(A[k][i]) * sm[k]  # eq. 8 reads columns
            p_h *= 1.0 - sign(H[k][i]) * sm[k]
        dm = -m[i] + h + s_mot[i] + M[i] * sm[i] + (1.0 - p_a * p_h) - M[i] * su[i]  # eqs. 6, 7, 9
        new_u[i] = u[i] + dt / tau * du
        new_m[i] = m[i] + dt / tau * dm
    if noise is not None:
        new_u += noise[:n]
        new_m += noise[n:]
    return new_u, new_m
