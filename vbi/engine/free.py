"""Exact propagation of the free phase, after the vehicle has left the span.

Off the span the deck and its TMDs form a linear time-invariant system s' = A s, uncoupled
from the body (which rides on the rigid road). Its solution over one step is exact in the
eigenbasis: s = Re(sum_k w_k V_k q_k) with q_k(t + h) = exp(lambda_k h) q_k(t), keeping one
eigenvalue of each complex-conjugate pair (weight w = 2) and every real one (w = 1). The
kernel then samples the peaks at the free step without integrating anything, which is most
of the work of a fast crossing. A passive vehicle is linear too and advances by the matrix
exponential of its 2D x 2D first-order system on the rigid road.

A defective or nearly defective A (an ill-conditioned eigenvector matrix, measured in the
balanced state where every coordinate is a velocity) keeps the RK4 path for that
scenario: ``exact`` is False there.

Structure state s = [eta(n), eta'(n), z(m), z'(m)], the kernel's state without the vehicle.
Output rows (channels): displacement, velocity and acceleration at each of the P output
points, then the m TMD strokes, their rates and the m TMD displacements.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

from vbi.engine.kernel import Free

# A free phase whose eigenvector matrix is worse conditioned than this keeps RK4: the
# exact propagation would lose about log10(COND_LIMIT) of the 16 digits.
COND_LIMIT = 1e6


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


def output_matrix(mat: np.ndarray, phi_pts: np.ndarray, phi_t: np.ndarray, n: int,
                  m: int) -> np.ndarray:
    """C (B, 3P + 3m, N): the output channels as linear functions of the structure state;
    phi_pts (B, P, n) the mode shapes at the output points."""
    nb, size = mat.shape[0], mat.shape[1]
    p = phi_pts.shape[1]
    out = np.zeros((nb, 3 * p + 3 * m, size))
    for c in range(p):
        out[:, 3 * c, :n] = phi_pts[:, c]
        out[:, 3 * c + 1, n:2 * n] = phi_pts[:, c]
        out[:, 3 * c + 2, :] = np.einsum("bj,bji->bi", phi_pts[:, c], mat[:, n:2 * n, :])
    t = 3 * p
    for k in range(m):
        out[:, t + k, :n] = -phi_t[:, k, :]
        out[:, t + k, 2 * n + k] = 1.0
        out[:, t + m + k, n:2 * n] = -phi_t[:, k, :]
        out[:, t + m + k, 2 * n + m + k] = 1.0
        out[:, t + 2 * m + k, 2 * n + k] = 1.0
    return out


def _decompose(mat: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lambda, V, V^-1) of a stack of matrices. One that LAPACK cannot decompose or
    invert gives NaN (and so keeps RK4) instead of failing the whole batch."""
    try:
        lam, vec = np.linalg.eig(mat)
        return lam, vec, np.linalg.inv(vec)
    except np.linalg.LinAlgError:
        lam = np.full(mat.shape[:2], np.nan, dtype=complex)
        vec = np.full(mat.shape, np.nan, dtype=complex)
        vinv = np.full(mat.shape, np.nan, dtype=complex)
        for i, one in enumerate(mat):
            try:
                lam_i, vec_i = np.linalg.eig(one)
                vinv[i] = np.linalg.inv(vec_i)
            except np.linalg.LinAlgError:
                continue
            lam[i], vec[i] = lam_i, vec_i
        return lam, vec, vinv


def _unique_rows(keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(first, index): one representative row of each distinct key row, and each row's
    representative, so that work is done once per distinct row."""
    _, first, index = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    return first, index.reshape(-1).astype(np.int64)


def _condition(vec: np.ndarray, vinv: np.ndarray, a: dict[str, np.ndarray], n: int,
               m: int) -> np.ndarray:
    """||W|| ||W^-1|| of the eigenvectors in the balanced state (displacements times their
    own frequency, so every coordinate is a velocity) with unit columns: how close A is to
    defective, independent of the units and of the stiffest mode's frequency."""
    scale = np.concatenate([np.sqrt(a["km"] * a["inv_n"]), np.ones((len(vec), n)),
                            np.sqrt(a["kt"] / a["mt"]), np.ones((len(vec), m))], axis=1)
    w = vec * scale[:, :, None]
    norms = np.linalg.norm(w, axis=1)  # (U, N) column norms
    w = w / norms[:, None, :]
    winv = vinv * norms[:, :, None] / scale[:, None, :]
    return np.linalg.norm(w, axis=(1, 2)) * np.linalg.norm(winv, axis=(1, 2))


def conjugate_halves(lam: np.ndarray, vec: np.ndarray, vinv: np.ndarray):
    """Reorder each structure's eigen data so that one eigenvalue of each conjugate pair
    (dgeev returns them exactly conjugate) and every real one come first.

    Returns (lam, vec, vinv, keep, weight, n_keep): ``keep`` marks the kept eigenvalues,
    ``weight`` is 2 for a kept complex one (its conjugate's share), 1 for a real one and 0
    for a dropped one; ``n_keep`` counts them per structure.
    """
    order = np.argsort(np.where(lam.imag >= 0.0, 0, 1), axis=1, kind="stable")
    lam = np.take_along_axis(lam, order, axis=1)
    vec = np.take_along_axis(vec, order[:, None, :], axis=2)
    vinv = np.take_along_axis(vinv, order[:, :, None], axis=1)
    keep = lam.imag >= 0.0
    weight = np.where(lam.imag > 0.0, 2.0, 1.0) * keep
    n_keep = keep.sum(axis=1).astype(np.int64)
    return lam, vec, vinv, keep, weight, n_keep


def free_propagators(a: dict[str, np.ndarray], n: int, m: int, dt_free: np.ndarray,
                     n_sub: np.ndarray) -> Free:
    """Eigen-decompose each distinct free phase of a batch once (a sweep's speeds share it).

    ``a`` holds the kernel's Deck and Car arrays by field name (Assembled.arrays). The
    eigen arrays are per distinct structure (``index`` maps each scenario to its row), so
    a chunk of 2,000 speeds holds one copy; the vehicle's propagator is per scenario.
    """
    nb = dt_free.shape[0]
    keys = np.concatenate(
        [a[k].reshape(nb, -1) for k in ("inv_n", "cm", "km", "phi_t", "mt", "kt", "ct",
                                        "phi_pts")] + [dt_free[:, None]], axis=1)
    first, index = _unique_rows(keys)
    u = {k: v[first] for k, v in a.items()}
    mat = structure_matrix(u, n, m)
    lam, vec, vinv = _decompose(mat)
    with np.errstate(all="ignore"):
        cond = _condition(vec, vinv, u, n, m)
    exact = np.isfinite(cond) & (cond < COND_LIMIT) & np.all(np.isfinite(lam), axis=1)
    lam, vec, vinv, keep, weight, n_keep = conjugate_halves(lam, vec, vinv)
    h = dt_free[first][:, None]
    with np.errstate(all="ignore"):
        mu = np.where(keep, np.exp(lam * h), 0.0)
        vw = vec * weight[:, None, :]
        gain = output_matrix(mat, u["phi_pts"], u["phi_t"], n, m).astype(complex) @ vw
    vinv = np.where(exact[:, None, None], vinv * keep[:, :, None], 0.0)
    h_sub = dt_free / np.maximum(n_sub, 1)
    with np.errstate(all="ignore"):  # the structure between free steps, for history rows
        mu_sub = np.where(keep[index], np.exp(lam[index] * h_sub[:, None]), 0.0)
    veh = vehicle_matrix(a)
    d2 = veh.shape[1]
    if d2:
        vkeys = np.concatenate([veh.reshape(nb, -1), h_sub[:, None]], axis=1)
        vfirst, vindex = _unique_rows(vkeys)
        veh = expm(veh[vfirst] * h_sub[vfirst, None, None])[vindex]
    return Free(
        index=index, exact=exact, n_keep=n_keep, mu=np.ascontiguousarray(mu),
        vinv=np.ascontiguousarray(vinv), vw=np.ascontiguousarray(vw),
        gain=np.ascontiguousarray(gain), vehicle=np.ascontiguousarray(veh),
        mu_sub=np.ascontiguousarray(mu_sub),
    )


def vehicle_matrix(a: dict[str, np.ndarray]) -> np.ndarray:
    """(B, 2D, 2D): the passive vehicle alone on the rigid road, d/dt [q, q'] = A [q, q']."""
    inv_m = a["inv_mass"]
    nb, d = inv_m.shape
    kk = a["k_int"] + np.einsum("ba,bai,baj->bij", a["kc"], a["contact"], a["contact"])
    cc = a["c_int"] + np.einsum("ba,bai,baj->bij", a["cc"], a["contact"], a["contact"])
    mat = np.zeros((nb, 2 * d, 2 * d))
    mat[:, :d, d:] = np.eye(d)
    mat[:, d:, :d] = -inv_m[:, :, None] * kk
    mat[:, d:, d:] = -inv_m[:, :, None] * cc
    return mat
