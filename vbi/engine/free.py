"""Exact propagation of the free phase, after the vehicle has left the span.

Off the span the deck and its TMDs form a linear time-invariant system s' = A s, uncoupled
from the body (which rides on the rigid road). Its solution over one step is exact in the
eigenbasis: s = Re(sum_k w_k V_k q_k) with q_k(t + h) = exp(lambda_k h) q_k(t), keeping one
eigenvalue of each complex-conjugate pair (weight w = 2) and every real one (w = 1). The
kernel then samples the peaks at the free step without integrating anything, which is most
of the work of a fast crossing. A passive body is linear too and advances by its 2x2
matrix exponential.

A defective or nearly defective A (an ill-conditioned eigenvector matrix) keeps the RK4
path for that scenario: ``exact`` is False there.

Structure state s = [eta(n), eta'(n), z(m), z'(m)], the kernel's state without the body.
Output rows (channels): mid-span displacement, velocity and acceleration, then the m TMD
strokes, their rates and the m TMD displacements.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

# A free phase whose eigenvector matrix is worse conditioned than this keeps RK4: the
# exact propagation would lose about log10(COND_LIMIT) of the 16 digits.
COND_LIMIT = 1e6


@dataclass(frozen=True)
class FreePropagators:
    """Per-scenario kernel inputs for the exact free phase (P = kept eigenvalues <= N)."""

    exact: np.ndarray  # (B,) bool
    n_keep: np.ndarray  # (B,) int64: P
    mu: np.ndarray  # (B, N) complex: exp(lambda h_free), kept entries first
    vinv: np.ndarray  # (B, N, N) complex: rows of V^-1 for the kept eigenvalues
    vw: np.ndarray  # (B, N, N) complex: w_k V[:, k] for the kept eigenvalues
    gain: np.ndarray  # (B, 3 + 3m, N) complex: w_k (C V)[:, k], the output channels
    body: np.ndarray  # (B, 2, 2): expm of the passive body over one sub-step


def structure_matrix(a: dict[str, np.ndarray], n: int, m: int) -> np.ndarray:
    """A (B, N, N), N = 2n + 2m, of the deck and TMDs off the span, from kernel arrays."""
    nb = a["speed"].shape[0]
    size = 2 * n + 2 * m
    mat = np.zeros((nb, size, size))
    phi = a["phi_t"]  # (B, m, n)
    kt, ct, mt = a["kt"], a["ct"], a["mt"]
    inv_n = a["inv_n"][:, :, None]
    eye_n = np.eye(n)
    ptk = np.einsum("bkj,bk->bjk", phi, kt)  # P^T diag(kt): (B, n, m)
    ptc = np.einsum("bkj,bk->bjk", phi, ct)
    deck, rate, z, zd = slice(0, n), slice(n, 2 * n), slice(2 * n, 2 * n + m), slice(2 * n + m, size)
    mat[:, deck, rate] = eye_n
    mat[:, rate, deck] = -inv_n * (a["km"][:, :, None] * eye_n + ptk @ phi)
    mat[:, rate, rate] = -inv_n * (a["cm"][:, :, None] * eye_n + ptc @ phi)
    mat[:, rate, z] = inv_n * ptk
    mat[:, rate, zd] = inv_n * ptc
    if m:
        eye_m = np.eye(m)
        inv_t = (1.0 / mt)[:, :, None]
        mat[:, z, zd] = eye_m
        mat[:, zd, deck] = inv_t * (kt[:, :, None] * phi)
        mat[:, zd, rate] = inv_t * (ct[:, :, None] * phi)
        mat[:, zd, z] = -inv_t * kt[:, :, None] * eye_m
        mat[:, zd, zd] = -inv_t * ct[:, :, None] * eye_m
    return mat


def output_matrix(mat: np.ndarray, phi_mid: np.ndarray, phi_t: np.ndarray, n: int,
                  m: int) -> np.ndarray:
    """C (B, 3 + 3m, N): the output channels as linear functions of the structure state."""
    nb, size = mat.shape[0], mat.shape[1]
    out = np.zeros((nb, 3 + 3 * m, size))
    out[:, 0, :n] = phi_mid
    out[:, 1, n:2 * n] = phi_mid
    out[:, 2, :] = np.einsum("bj,bji->bi", phi_mid, mat[:, n:2 * n, :])
    for k in range(m):
        out[:, 3 + k, :n] = -phi_t[:, k, :]
        out[:, 3 + k, 2 * n + k] = 1.0
        out[:, 3 + m + k, n:2 * n] = -phi_t[:, k, :]
        out[:, 3 + m + k, 2 * n + m + k] = 1.0
        out[:, 3 + 2 * m + k, 2 * n + k] = 1.0
    return out


def _inverse(vec: np.ndarray) -> np.ndarray:
    """Batched inverse; a singular matrix gives NaN (and so keeps RK4) instead of raising."""
    try:
        return np.linalg.inv(vec)
    except np.linalg.LinAlgError:
        out = np.full_like(vec, np.nan)
        for i, v in enumerate(vec):
            try:
                out[i] = np.linalg.inv(v)
            except np.linalg.LinAlgError:
                pass
        return out


def free_propagators(a: dict[str, np.ndarray], n: int, m: int, dt_free: np.ndarray,
                     n_sub: np.ndarray) -> FreePropagators:
    """Eigen-decompose each distinct free phase of a batch once (a sweep's speeds share it)."""
    nb = dt_free.shape[0]
    keys = np.concatenate(
        [a[k].reshape(nb, -1) for k in ("inv_n", "cm", "km", "phi_t", "mt", "kt", "ct",
                                        "phi_mid", "mv", "kv", "cv")]
        + [dt_free[:, None], n_sub[:, None].astype(float)], axis=1)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    u = {k: v[first] for k, v in a.items()}
    mat = structure_matrix(u, n, m)
    lam, vec = np.linalg.eig(mat)
    with np.errstate(all="ignore"):
        vinv = _inverse(vec)
        cond = np.linalg.norm(vec, axis=(1, 2)) * np.linalg.norm(vinv, axis=(1, 2))
    exact = np.isfinite(cond) & (cond < COND_LIMIT) & np.all(np.isfinite(lam), axis=1)
    # one of each conjugate pair (dgeev returns them exactly conjugate) and the real ones
    order = np.argsort(np.where(lam.imag >= 0.0, 0, 1), axis=1, kind="stable")
    lam = np.take_along_axis(lam, order, axis=1)
    vec = np.take_along_axis(vec, order[:, None, :], axis=2)
    vinv = np.take_along_axis(vinv, order[:, :, None], axis=1)
    keep = lam.imag >= 0.0
    weight = np.where(lam.imag > 0.0, 2.0, 1.0) * keep
    n_keep = keep.sum(axis=1).astype(np.int64)
    h = dt_free[first][:, None]
    mu = np.where(keep, np.exp(lam * h), 0.0)
    vw = vec * weight[:, None, :]
    gain = output_matrix(mat, u["phi_mid"], u["phi_t"], n, m).astype(complex) @ vw
    vinv = np.where(exact[:, None, None], vinv * keep[:, :, None], 0.0)
    h_sub = dt_free[first] / np.maximum(n_sub[first], 1)
    body = np.zeros((len(first), 2, 2))
    body[:, 0, 1] = 1.0
    body[:, 1, 0] = -u["kv"] / u["mv"]
    body[:, 1, 1] = -u["cv"] / u["mv"]
    body = expm(body * h_sub[:, None, None])
    return FreePropagators(
        exact=exact[inverse], n_keep=n_keep[inverse],
        mu=np.ascontiguousarray(mu[inverse]), vinv=np.ascontiguousarray(vinv[inverse]),
        vw=np.ascontiguousarray(vw[inverse]), gain=np.ascontiguousarray(gain[inverse]),
        body=np.ascontiguousarray(body[inverse]),
    )
