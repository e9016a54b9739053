"""The reduced stage elimination of a model with ``x = (q, s)``, ``q' = v(p) s``.

:class:`SecondOrderStages` eliminates the position stages and solves the velocity stages'
Schur complement (a quarter of the unknowns of the stage Jacobian), factorized by LAPACK
interval by interval; :class:`InvertedStages` is the same elimination with the Schur
complements' inverses given by the compiled Schur kernel
(:func:`cranksynth.core.collocation.kernels.schur_function`).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg.lapack


class SecondOrderStages:
    """Stage elimination of a model with ``x = (q, s)``, ``q' = v(p) * s``.

    With ``f_x = [[0, V], [F_q, F_s]]`` at stage i (V = diag v) the stage
    Jacobian is ``RK = [[I, -X], [-Y, Z]]`` in (position, velocity) stages,
    ``X_il = P h a_il V``, ``Y_il = P h a_il F_q,i``, ``Z_il = delta_il I - P h
    a_il F_s,i``.  The position stages follow from the velocity stages
    (``dK_q = r_q + X dK_s``), which solve the Schur complement
    ``S = Z - Y X``, ``S_ik = delta_ik I - P h a_ik F_s,i - P^2 h^2 (A^2)_ik F_q,i V``:
    a (d m) x (d m) system instead of (2 d m) x (2 d m), an eighth of the
    factorization.

    Parameters
    ----------
    fx : (J, m, n, n) ndarray
        The right-hand side's state Jacobian at the stage points.
    A : (m, m) ndarray
        The collocation matrix.
    Ph : (J,) ndarray
        Period times interval width.
    d : int
        Position states (n = 2 d).
    """

    def __init__(self, fx: np.ndarray, A: np.ndarray, Ph: np.ndarray, d: int) -> None:
        J, m = fx.shape[:2]
        self._check(fx, d)
        self.A, self.Ph, self.d, self.m, self.J = A, Ph, d, m, J
        self.Fq = fx[:, :, d:, :d]
        # S_ik = delta_ik I - c A_ik F_s,i - c^2 (A^2)_ik F_q,i V (c = P h): for each
        # stage i the m blocks are combinations of the same two matrices, one
        # batched product (m x 2) @ (2 x d^2) instead of m^2 passes over them
        M2 = np.empty((J, m, 2, d, d))
        M2[:, :, 0] = fx[:, :, d:, d:]
        np.multiply(self.Fq, self.v[None, None, None, :], out=M2[:, :, 1])
        c = Ph[:, None, None]
        W = np.stack(np.broadcast_arrays(-c * A[None], -c * c * (A @ A)[None]), axis=-1)   # (J, m, m, 2)
        S = (W @ M2.reshape(J, m, 2, d * d)).reshape(J, m, m, d, d).transpose(0, 1, 3, 2, 4)
        S = S.reshape(J, m * d, m * d)           # a copy in (stage, row, stage, column) order
        S[:, np.arange(m * d), np.arange(m * d)] += 1.0
        self.S = S
        self._lu: list | None = None

    def _check(self, fx: np.ndarray, d: int) -> None:
        """Set ``v`` from the position rows of f_x, which must be ``q' = v s``."""
        top = fx[:, :, :d]
        self.v = fx[0, 0, np.arange(d), d + np.arange(d)].copy()
        if np.any(top[..., :d] != 0) or np.any(top[..., d:] != self.v * np.eye(d)):
            raise ValueError("the model declares position_states but its position rows are not q' = v s")

    def factors(self) -> list:
        """The LU factors of the Schur complements, one (lu, piv) per interval,
        computed on the first call and kept: the linearization's batched solve
        and a Newton-chord corrector's many single solves share them.

        Raises
        ------
        numpy.linalg.LinAlgError
            A singular Schur complement.
        """
        if self._lu is None:
            # LAPACK directly: scipy's wrappers cost more than these small solves
            getrf = scipy.linalg.lapack.dgetrf
            lus = []
            for Sj in self.S:
                lu, piv, info = getrf(Sj)
                if info != 0:
                    raise np.linalg.LinAlgError("singular stage Jacobian")
                lus.append((lu, piv))
            self._lu = lus
        return self._lu

    def _schur_solve(self, rho: np.ndarray, trans: int = 0) -> np.ndarray:
        """S_j^-1 rho_j (trans=1: S_j^-T) for every interval, rho (J, d m[, C])."""
        getrs = scipy.linalg.lapack.dgetrs
        return np.stack([getrs(lu, piv, rj, trans=trans)[0]
                         for (lu, piv), rj in zip(self.factors(), rho, strict=True)])

    def solve(self, r: np.ndarray) -> np.ndarray:
        """RK^-1 r for r of shape (J, n m, C) (stage-major rows)."""
        J, m, d = self.J, self.m, self.d
        C = r.shape[2]
        r4 = r.reshape(J, m, 2 * d, C)
        rq, rs = r4[:, :, :d], r4[:, :, d:]
        c1 = self.Ph[:, None, None, None]
        # batched matmuls, not einsum: BLAS, and most of the elimination's work
        # besides the factorization (A acts on the stage index of (J, m, d C))
        Arq = (self.A @ rq.reshape(J, m, d * C)).reshape(J, m, d, C)
        rho = rs + c1 * (self.Fq @ Arq)
        zs = self._schur_solve(rho.reshape(J, m * d, C)).reshape(J, m, d, C)
        zq = rq + c1 * self.v[None, None, :, None] * (self.A @ zs.reshape(J, m, d * C)).reshape(J, m, d, C)
        return np.concatenate([zq, zs], axis=2).reshape(J, 2 * m * d, C)

    def solve_vector(self, r: np.ndarray) -> np.ndarray:
        """RK^-1 r for one right-hand side per interval, r of shape (J, n m),
        with the kept LU factors (:meth:`factors`)."""
        return self.solve(r[:, :, None])[:, :, 0]

    def solve_transposed(self, g: np.ndarray) -> np.ndarray:
        """RK^-T g for g of shape (J, n m, C): ``S^T w = g_s + X^T g_q``,
        ``y_q = g_q + Y^T w``, ``y_s = w``."""
        J, m, d = self.J, self.m, self.d
        C = g.shape[2]
        g4 = g.reshape(J, m, 2 * d, C)
        gq, gs = g4[:, :, :d], g4[:, :, d:]
        c1 = self.Ph[:, None, None, None]
        At = self.A.T
        # batched matmuls, as in solve (the three-operand einsum runs as a slow plain loop)
        xg = c1 * self.v[None, None, :, None] * (At @ gq.reshape(J, m, d * C)).reshape(J, m, d, C)
        w = self._schur_solve((gs + xg).reshape(J, m * d, C), trans=1).reshape(J, m, d, C)
        FtW = np.swapaxes(self.Fq, 2, 3) @ w                                    # (J, m, d, C)
        yq = gq + c1 * (At @ FtW.reshape(J, m, d * C)).reshape(J, m, d, C)
        return np.concatenate([yq, w], axis=2).reshape(J, 2 * m * d, C)


class InvertedStages(SecondOrderStages):
    """The reduced stage elimination of :class:`SecondOrderStages` with the Schur
    complements' inverses given (computed in compiled code by the Schur kernel,
    :func:`schur_function`): its solves are batched products with them, no
    factorization and no loop over the intervals.

    Parameters
    ----------
    fx, A, Ph, d
        As for :class:`SecondOrderStages`.
    Sinv : (J, d m, d m) ndarray
        The inverses of the Schur complements ``S_j`` (stage-major rows and columns).
    check : bool
        Whether the position rows of ``fx`` are checked to be ``q' = v s`` (a System
        checks its model's on its first linearization: they are the model's structure).
    """

    def __init__(self, fx: np.ndarray, A: np.ndarray, Ph: np.ndarray, d: int, Sinv: np.ndarray,
                 check: bool = True) -> None:
        J, m = fx.shape[:2]
        if check:
            self._check(fx, d)
        else:
            self.v = fx[0, 0, np.arange(d), d + np.arange(d)].copy()
        self.A, self.Ph, self.d, self.m, self.J = A, Ph, d, m, J
        self.Fq = fx[:, :, d:, :d]
        self.Sinv = Sinv
        self._lu = None

    def factors(self) -> list:
        """The Schur complements' inverses (J, d m, d m): the factorization this elimination keeps."""
        return self.Sinv

    def _schur_solve(self, rho: np.ndarray, trans: int = 0) -> np.ndarray:
        return (np.swapaxes(self.Sinv, 1, 2) if trans else self.Sinv) @ rho
