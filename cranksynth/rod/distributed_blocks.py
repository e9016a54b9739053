"""The distributed rod's stage blocks at many stage points, assembled by BLAS.

The collocation of a periodic orbit evaluates, at each of its ``count`` stage
points, the block ``[f | df/dx | df/dp[:, columns] | df/dt]`` (n rows).  For the
distributed rod most of that work is the assembly of the two force Jacobians
from the per-node ones, ``F_q = sum_k B_k^T H_k B_k + B_G^T H_G B_G`` (the
quadrature nodes k, the constant maps ``B_k`` of :func:`~.distributed.structure`
from the coordinates to a node's local coordinates).  As per-point sparse
products in compiled CasADi code that assembly runs at well under 1 GFlop/s
and is nearly all of a block's time; written as matrix products over all stage
points at once it is a few BLAS calls (docs/distributed.md section 8.2).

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

:class:`StageSeconds` gives the sensitivities' second derivatives the same way:
the gradient of ``W : df/dx`` at every point from a node-level function mapped over
all nodes, its weights ``B_k A B_k^T`` by the transposed field-pair products
(:meth:`Assembly.transpose`).
"""

from __future__ import annotations

from functools import cache

import casadi as ca
import numpy as np

from cranksynth.core._compile import compiled
from cranksynth.rod import distributed as D
from cranksynth.rod.slider import SliderForce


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

    def transpose(self, A: np.ndarray, W: np.ndarray) -> np.ndarray:
        """The node weights of ``A``: ``W[s, k] = B_k A(s) B_k^T``, so that
        ``A(s) : sum_k B_k^T H_k B_k = sum_k W[s, k] : H_k`` (the adjoint of the call).

        Parameters
        ----------
        A : (count, n, n) ndarray
        W : (count, nq, nl, nl) ndarray
            Receives ``W[s, k, c, r]``, entry (r, c) of node k's weight (each
            node's weight column-major, the layout of the call's ``H``).
        """
        count = A.shape[0]
        for ri, rj, ci, cj, kr in self.pairs:
            w = A[:, ci, cj].reshape(count, -1) @ kr.T               # (count, nq |J| |I|)
            W[:, :, rj, ri] = w.reshape(count, self.nq, rj.stop - rj.start, ri.stop - ri.start)
        return W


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
        self.disc, self.order, self.shear_damping = disc, order, shear_damping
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

    def evaluate(self, t: np.ndarray, x: np.ndarray, p: np.ndarray) -> None:
        """Evaluate the parts at the points (read them with :meth:`part`)."""
        self.t[...] = t
        self.x[...] = x
        self.p[...] = p
        self._trigger()

    def part(self, key: str) -> np.ndarray:
        """(count, size) view of one part of the last :meth:`evaluate` (keys of
        :func:`~.distributed.stage_parts_layout`)."""
        a, b = self.layout[key]
        return self.parts[:, a:b]

    def force_jacobians(self) -> tuple[np.ndarray, np.ndarray]:
        """(F_q, F_q') at the points of the last :meth:`evaluate`, each (count, n_dof, n_dof)."""
        count, d, nl, nq = self.count, self.d, self.nl, self.nq
        # the node Jacobians column-major (node k's (r, c) entry of dE/dY at [k, c, r]),
        # the other matrices row-major
        BG = self.BG
        Fq = np.zeros((count, d, d))
        Fqd = np.zeros((count, d, d))
        for key, F, gkey in (("EY", Fq, "GY"), ("EYd", Fqd, "GYd")):
            self.assemble(self.part(key).reshape(count, nq, nl, nl), F)
            F += BG.T @ (self.part(gkey).reshape(count, 5, 5) @ BG)
        return Fq, Fqd

    def __call__(self, t: np.ndarray, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        self.evaluate(t, x, p)
        count, n, d, nc = self.count, self.n, self.d, self.nc
        out = np.zeros((count, n, self._width))
        out[:, :, 0] = self.part("f")
        out[:, :, -1] = self.part("ft")
        v = self.part("v")[0]
        idx = np.arange(d)
        out[:, idx, 1 + d + idx] = v
        Fq, Fqd = self.force_jacobians()
        aF = self.part("aF").reshape(count, d, d)
        np.matmul(aF, Fq, out=out[:, d:, 1:1 + d])
        np.matmul(aF, Fqd * v[None, None, :], out=out[:, d:, 1 + d:1 + n])
        # the parameter columns: f_p = [dq'/dp; a_F (F_p0 + F_q' dq'/dp) + a_p]
        sdinv = self.part("sdinv").reshape(count, d, nc)
        Fp = self.part("Fp0").reshape(count, d, nc) + Fqd @ sdinv
        out[:, :d, 1 + n:1 + n + nc] = sdinv
        out[:, d:, 1 + n:1 + n + nc] = aF @ Fp + self.part("ap").reshape(count, d, nc)
        return out


@cache
def _second(kind: str, disc: D.Discretization, order: tuple[str, ...], shear_damping: bool,
            name: str) -> ca.Function:
    """The compiled node ("node"), boundary ("boundary") or outer-map ("outer") gradient
    function of :class:`StageSeconds`."""
    if kind == "node":
        return compiled(D.node_second_function(order, shear_damping, f"{name}_node"))
    if kind == "boundary":
        return compiled(D.boundary_second_function(order, f"{name}_boundary"))
    return compiled(D.outer_second_function(disc, order, f"{name}_outer"))


class _InPlace:
    """A CasADi function evaluated on numpy arrays in place (converting arrays of ~10^5
    entries to CasADi matrices and back costs more than the evaluation).  An input of
    CasADi shape (r, c) is a C-order array of c r entries: column after column."""

    def __init__(self, fun: ca.Function, inputs: tuple[tuple[int, ...], ...],
                 output: tuple[int, ...]) -> None:
        self._buf, self._trigger = fun.buffer()
        self.args = [np.zeros(shape) for shape in inputs]
        self.out = np.zeros(output)
        for i, a in enumerate(self.args):
            self._buf.set_arg(i, memoryview(a))
        self._buf.set_res(0, memoryview(self.out))

    def __call__(self) -> np.ndarray:
        self._trigger()
        return self.out


class StageSeconds:
    """Gradients of weighted stage Jacobians of the distributed rod at ``count`` points.

    Called as ``seconds(t, x, p, W)`` with t (count,), x (count, n), the
    parameter vector p and weights W (count, n, n) it returns a fresh
    (count, 2 + n + np) array ``[psi | dpsi/dx | dpsi/dp | dpsi/dt]`` of
    ``psi = W : df/dx(t, x, p)`` at each point: what the reverse derivative of
    :func:`~.distributed.stage_block_function`'s graph gives
    (``cranksynth.core.sensitivity.stage_second_function``), to rounding
    (tests/test_distributed_response.py).

    With ``df/dx = [[0, V], [a_F F_q, a_F F_q' V]]`` (V = diag v(p), a_F = da/dF
    a function of (t, p) only: the accelerations are linear in the forces)

        psi = W_tr : V + (a_F^T W_bl) : F_q + (a_F^T W_br V) : F_q',

    and each force-Jacobian term is ``sum_k (B_k A B_k^T) : H_k`` over the
    quadrature nodes (plus the boundary terms'): the node weights are the
    transposed Khatri-Rao products of :class:`Assembly`, and the gradient is one
    compiled node function (:func:`~.distributed.node_second_function`) mapped
    over all nodes of all points, chained in numpy through ``Y_k = B_k q``,
    ``Y_k' = B_k V s``, a_F(t, p) (:func:`~.distributed.outer_second_function`)
    and v(p): an order of magnitude less CPU than the graph's reverse sweep
    (docs/distributed.md section 8.2 measures both).

    Parameters
    ----------
    blocks : StageBlocks
        The rod's stage blocks at the ``count`` points (its discretization,
        parameter order and shear damping; any parameter columns: only the
        force Jacobians and the outer map are used).
    name : str
        Prefix of the compiled functions' names (the disk cache's key includes their graphs).
    """

    def __init__(self, blocks: StageBlocks, name: str) -> None:
        disc, order, shear_damping = blocks.disc, blocks.order, blocks.shear_damping
        self.blocks = blocks
        self.count = count = blocks.count
        self.d, self.n, self.np = disc.n_dof, disc.n_state, len(order)
        d, npar = self.d, self.np
        self.nl, self.nq = nl, nq = blocks.nl, blocks.nq
        st = D.structure(disc)
        self.B, self.BG = st.B, st.BG
        self._velocity = D.velocity_function(disc, order, None)
        nodes = count * nq
        gw = 2 * nl + 1 + npar
        node = _second("node", disc, order, shear_damping, name).map(f"{name}_nodes_{nodes}", "serial",
                                                                      nodes, [4], [])
        # (Y, Y', c, t, p, W, W'), each node's weights column-major as Assembly.transpose writes them
        self._node = _InPlace(node, ((count, nq, nl), (count, nq, nl), (count, nq, 6), (count, nq), (npar,),
                                     (count, nq, nl, nl), (count, nq, nl, nl)), (count, nq, gw))
        self._node.args[2][...] = st.consts.T[None]
        bnd = _second("boundary", disc, order, shear_damping, name).map(f"{name}_boundary_{count}", "serial",
                                                                         count, [3], [])
        self._bnd = _InPlace(bnd, ((count, 5), (count, 5), (count,), (npar,), (count, 5, 5), (count, 5, 5)),
                             (count, 11 + npar))
        outer = _second("outer", disc, order, shear_damping, name).map(f"{name}_outer_{count}", "serial",
                                                                        count, [1], [])
        self._outer = _InPlace(outer, ((count,), (npar,), (count, d, d)), (count, 1 + npar))

    def __call__(self, t: np.ndarray, x: np.ndarray, p: np.ndarray, W: np.ndarray) -> np.ndarray:
        count, n, d, npar, nl, nq = self.count, self.n, self.d, self.np, self.nl, self.nq
        t = np.asarray(t, float).ravel()
        x = np.asarray(x, float).reshape(count, n)
        p = np.asarray(p, float).ravel()
        W = np.asarray(W, float).reshape(count, n, n)
        blocks = self.blocks
        blocks.evaluate(t, x, p)
        Fq, Fqd = blocks.force_jacobians()
        aF = blocks.part("aF").reshape(count, d, d)
        v, dvdp = (np.asarray(o) for o in self._velocity(p))
        v = v.ravel()                                                       # (d,), dvdp (d, np)
        q, s = x[:, :d], x[:, d:]
        qd = s * v[None, :]
        Wtr, Wbl, Wbr = W[:, :d, d:], W[:, d:, :d], W[:, d:, d:]
        aFt = np.transpose(aF, (0, 2, 1))
        WbrV = Wbr * v[None, None, :]
        A1 = aFt @ Wbl                                                      # the weights of F_q
        A2 = aFt @ WbrV                                                     # of F_q'
        idx = np.arange(d)
        diag_tr = Wtr[:, idx, idx]
        psi = diag_tr @ v + np.einsum("sij,sij->s", A1, Fq) + np.einsum("sij,sij->s", A2, Fqd)
        # the nodes: W_k : H_k + W'_k : H'_k and its gradient in (Y_k, Y'_k, t, p)
        B, BG = self.B, self.BG
        Y, Yd, _, tn, pn, Wn, Wdn = self._node.args
        np.matmul(q, B.T, out=Y.reshape(count, nq * nl))
        np.matmul(qd, B.T, out=Yd.reshape(count, nq * nl))
        tn[...] = t[:, None]
        pn[...] = p
        blocks.assemble.transpose(A1, Wn)
        blocks.assemble.transpose(A2, Wdn)
        gn = self._node()                                                   # (count, nq, 17 + np)
        YG, YGd, tb, pb, WG, WGd = self._bnd.args
        np.matmul(q, BG.T, out=YG)
        np.matmul(qd, BG.T, out=YGd)
        tb[...] = t
        pb[...] = p
        WG[...] = np.transpose(BG @ A1 @ BG.T, (0, 2, 1))                  # column-major per point
        WGd[...] = np.transpose(BG @ A2 @ BG.T, (0, 2, 1))
        gb = self._bnd()                                                    # (count, 11 + np)
        # a_F(t, p): Z : a_F with Z = W_bl F_q^T + W_br V F_q'^T (the buffer holds Z^T)
        to, po, Zt = self._outer.args
        to[...] = t
        po[...] = p
        np.matmul(Fq, np.transpose(Wbl, (0, 2, 1)), out=Zt)
        Zt += Fqd @ np.transpose(WbrV, (0, 2, 1))
        go = self._outer()                                                  # (count, 1 + np)
        gY = gn[:, :, :nl].reshape(count, nq * nl) @ B + gb[:, :5] @ BG
        gYd = gn[:, :, nl:2 * nl].reshape(count, nq * nl) @ B + gb[:, 5:10] @ BG
        # v enters V, a_F F_q' V and Y' = B V s
        gv = diag_tr + np.einsum("sij,sij->sj", Wbr, aF @ Fqd) + s * gYd
        out = np.empty((count, 2 + n + npar))
        out[:, 0] = psi
        out[:, 1:1 + d] = gY
        out[:, 1 + d:1 + n] = gYd * v[None, :]
        out[:, 1 + n:1 + n + npar] = (gn[:, :, 2 * nl + 1:].sum(axis=1) + gb[:, 11:] + go[:, 1:]
                                      + gv @ dvdp)
        out[:, -1] = gn[:, :, 2 * nl].sum(axis=1) + gb[:, 10] + go[:, 0]
        return out
