"""The distributed rod's stage blocks at many stage points, assembled by BLAS.

The collocation of a periodic orbit evaluates, at each of its ``count`` stage
points, the block ``[f | df/dx | df/dp[:, columns] | df/dt]`` (n rows).  For the
distributed rod most of that work is the assembly of the two force Jacobians
from the per-node ones, ``F_q = sum_k B_k^T H_k B_k + B_G^T H_G B_G`` (the
quadrature nodes k, the constant maps ``B_k`` of :func:`~.distributed.structure`
from the coordinates to a node's local coordinates).  As per-point sparse
products in compiled CasADi code that assembly runs at well under 1 GFlop/s
(13 ms of the 14 ms of a block for the 96 stage points of 24 intervals at
degree 10); written as matrix products over all stage points at once it is a
few BLAS calls.

The coordinates split into fields (delta, the axial a, the transverse b, the
shear g) whose local coordinates see only that field's columns.  For a pair of
fields (I, J) the block of every point s is, with the column-wise Kronecker
(Khatri-Rao) product of the basis values,

    vec F_q[s][I, J] = sum_{r in I, c in J, k} (B_k[r, I] (x) B_k[c, J]) H_k[s][r, c],

one product of a constant ``(n_I n_J) x (|I| |J| nq)`` matrix with the
``(|I| |J| nq) x count`` matrix of the points' node Jacobians: 16 GEMMs of
about 8e6 multiply-adds in all for the shipped one-mode rod, against the
compiled graph's sparse products.  The rest of the block (node functions,
boundary terms, the outer map and the parameter and time columns) comes from
one compiled CasADi function (:func:`~.distributed.stage_parts_function`).
"""

from __future__ import annotations

from functools import cache

import casadi as ca
import numpy as np

from .._compile import compiled
from . import distributed as D
from .slider import SliderForce


class Assembly:
    """``sum_k B_k^T H_k B_k`` for many points by field-pair products.

    Parameters
    ----------
    B : (nl nq, n) ndarray
        Node-major map of the coordinates to the nl local coordinates of each
        of the nq nodes (:attr:`~.distributed.Structure.B`).  A field's local
        coordinates and its columns must be consecutive (as the distributed
        rod's layout has them).
    nl : int
        Local coordinates per node.
    """

    def __init__(self, B: np.ndarray, nl: int) -> None:
        nq, n = B.shape[0] // nl, B.shape[1]
        Bk = B.reshape(nq, nl, n)
        # fields: local coordinates joined while their column supports overlap
        fields: list[tuple[list[int], set[int]]] = []
        for r in range(nl):
            cols = set(np.nonzero(np.any(Bk[:, r, :] != 0.0, axis=0))[0].tolist())
            hit = [f for f in fields if f[1] & cols]
            for f in hit:
                fields.remove(f)
            fields.append((sorted(sum((f[0] for f in hit), [r])), cols.union(*(f[1] for f in hit))))
        spans = []
        for rows, cols in fields:
            cs = sorted(cols)
            if rows != list(range(rows[0], rows[-1] + 1)) or cs != list(range(cs[0], cs[-1] + 1)):
                raise ValueError("a field's local coordinates or columns are not consecutive")
            spans.append((slice(rows[0], rows[-1] + 1), slice(cs[0], cs[-1] + 1)))
        self.nl, self.nq, self.n = nl, nq, n
        self.pairs = []
        for ri, ci in spans:
            for rj, cj in spans:
                A, C = Bk[:, ri, ci], Bk[:, rj, cj]           # (nq, |I|, n_I), (nq, |J|, n_J)
                # rows in the order (k, c, r) of a point's column-major node Jacobians
                kr = np.einsum("kri,kcj->kcrij", A, C).reshape(-1, A.shape[2] * C.shape[2])
                self.pairs.append((ri, rj, ci, cj, np.ascontiguousarray(kr)))

    def __call__(self, H: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Add the assembled matrices of ``H`` to ``out``.

        Parameters
        ----------
        H : (count, nq, nl, nl) ndarray
            ``H[s, k, c, r]``: entry (r, c) of node k's Jacobian at point s (each
            point's node Jacobians column-major, as CasADi returns them).
        out : (count, n, n) ndarray
            Receives ``out[s] += sum_k B_k^T H_k(s) B_k``.
        """
        count = H.shape[0]
        for ri, rj, ci, cj, kr in self.pairs:
            w = H[:, :, rj, ri].reshape(count, -1) @ kr              # (count, n_I n_J)
            out[:, ci, cj] += w.reshape(count, ci.stop - ci.start, cj.stop - cj.start)
        return out


@cache
def _parts(disc: D.Discretization, order: tuple[str, ...], shear_damping: bool,
           columns: tuple[int, ...] | None, name: str, force: SliderForce | None = None) -> ca.Function:
    return compiled(D.stage_parts_function(disc, order, shear_damping, columns, name, force))


@cache
def _assembly(disc: D.Discretization) -> Assembly:
    return Assembly(D.structure(disc).B, len(D.NODE_COORDINATES))


class StageBlocks:
    """The stage blocks of the distributed rod at ``count`` points.

    Called as ``blocks(t, x, p)`` with t (count,), x (count, n) and the
    parameter vector p it returns a fresh (count, n, 2 + n + nc) array,
    ``[point, row, column]`` with the columns ``[f | df/dx | df/dp[:, columns] |
    df/dt]``: the block of :func:`~.distributed.stage_block_function` to
    rounding (tests/test_distributed_response.py).

    Parameters
    ----------
    disc : Discretization
    order : tuple of str
        The order of the parameter vector.
    shear_damping : bool
    columns : tuple of int or None
        Parameters whose derivatives are computed (None: all).
    count : int
        Stage points per call, >= 1.
    name : str
        Name of the compiled function (the disk cache's key includes its graph).
    force : SliderForce, optional
        The slider force the rod carries (dimensionless), if any.
    """

    def __init__(self, disc: D.Discretization, order: tuple[str, ...], shear_damping: bool,
                 columns: tuple[int, ...] | None, count: int, name: str,
                 force: SliderForce | None = None) -> None:
        self.d = d = disc.n_dof
        self.n = n = 2 * d
        self.nc = nc = len(order) if columns is None else len(columns)
        self.nl = len(D.NODE_COORDINATES)
        self.nq = len(disc.basis.x)
        self.count = count
        self.layout = D.stage_parts_layout(disc, nc)
        size = self.layout["v"][1]
        fun = _parts(disc, order, shear_damping, columns, name, force).map(f"{name}_{count}", "serial", count,
                                                                     [2], [])
        self.assemble = _assembly(disc)
        st = D.structure(disc)
        self.BG = st.BG
        self._buf, self._trigger = fun.buffer()
        self.t = np.zeros(count)
        self.x = np.zeros((count, n))          # column-major (n, count)
        self.p = np.zeros(len(order))
        self.parts = np.zeros((count, size))   # column-major (size, count)
        for i, a in enumerate((self.t, self.x, self.p)):
            self._buf.set_arg(i, memoryview(a))
        self._buf.set_res(0, memoryview(self.parts))
        self._width = 2 + n + nc

    def _part(self, key: str) -> np.ndarray:
        a, b = self.layout[key]
        return self.parts[:, a:b]

    def __call__(self, t: np.ndarray, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        self.t[...] = t
        self.x[...] = x
        self.p[...] = p
        self._trigger()
        count, n, d, nc, nl, nq = self.count, self.n, self.d, self.nc, self.nl, self.nq
        out = np.zeros((count, n, self._width))
        out[:, :, 0] = self._part("f")
        out[:, :, -1] = self._part("ft")
        v = self._part("v")[0]
        idx = np.arange(d)
        out[:, idx, 1 + d + idx] = v
        # the node Jacobians column-major (node k's (r, c) entry of dE/dY at [k, c, r]),
        # the other matrices row-major
        BG = self.BG
        Fq = np.zeros((count, d, d))
        Fqd = np.zeros((count, d, d))
        for key, F, gkey in (("EY", Fq, "GY"), ("EYd", Fqd, "GYd")):
            self.assemble(self._part(key).reshape(count, nq, nl, nl), F)
            F += BG.T @ (self._part(gkey).reshape(count, 5, 5) @ BG)
        aF = self._part("aF").reshape(count, d, d)
        np.matmul(aF, Fq, out=out[:, d:, 1:1 + d])
        np.matmul(aF, Fqd * v[None, None, :], out=out[:, d:, 1 + d:1 + n])
        # the parameter columns: f_p = [dq'/dp; a_F (F_p0 + F_q' dq'/dp) + a_p]
        sdinv = self._part("sdinv").reshape(count, d, nc)
        Fp = self._part("Fp0").reshape(count, d, nc) + Fqd @ sdinv
        out[:, :d, 1 + n:1 + n + nc] = sdinv
        out[:, d:, 1 + n:1 + n + nc] = aF @ Fp + self._part("ap").reshape(count, d, nc)
        return out
