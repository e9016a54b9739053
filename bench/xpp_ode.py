"""XPPAUT .ode text generated from a CasADi model, with the forcing made autonomous.

The AUTO peer (bench/auto_runner.py) needs the model as an XPPAUT file. For the
single-mode rod that file is written by hand (:func:`auto_runner.ode_text`); for
the N-mode Galerkin rod (and any model of the n-state contract) this module
writes it from the model's own CasADi expression, so the file is the equations
cranksynth solves and nothing else:

1. the right-hand side ``x' = f(t, x, p)`` is built as CasADi SX
   (``model.expression``), common subexpressions are merged (``casadi.cse``) and
   it is wrapped in a :class:`casadi.Function` of ``(t, x, p)``;
2. the Function's SX algorithm is read instruction by instruction
   (``n_instructions``, ``instruction_id``, ``instruction_input``,
   ``instruction_output``, ``instruction_constant``) into an expression DAG with
   structural hashing (identical operations on identical operands become one
   node);
3. time is eliminated: a value that depends on ``t`` is carried symbolically as
   a *phase* ``k Omega t + u`` (k a number, u a t-free node), built from
   ``t``, products of ``t`` with multiples of the forcing parameter, sums with
   t-free values and negation. Only ``sin`` and ``cos`` may consume a phase;
   with the oscillator state ``x = sin(Omega t)``, ``y = cos(Omega t)`` they
   become ``sin(k theta + u) = S_k cos(u) + C_k sin(u)`` and ``cos(k theta + u) =
   C_k cos(u) - S_k sin(u)``, with ``C_k + i S_k = (y + i x)^k`` by the angle
   addition recursion (k a nonzero integer). Anything else that would keep
   ``t`` in the equations (``exp(t)``, ``t^2``, ``sin(t)`` without Omega, ``t``
   in the output) is refused with the instruction named. For the rod, the
   kinematics enter as ``sin(Omega t)``, ``cos(Omega t)`` and, in the printed
   form, ``sin(Omega t + asin(xi sin(Omega t)))``, i.e.
   ``sin(theta - phi)``; all of them become polynomials in ``x, y`` and
   functions of ``asin(xi x)``, ``sqrt(1 - xi^2 x^2)``;
4. the DAG is written as XPPAUT *fixed* quantities ``name=expr`` (evaluated in
   order before the right-hand sides): a node used more than once, or whose
   text would grow long, gets a name (``z1, z2, ...``); a node used once is
   written inline; numbers are written with 17 significant digits, so the
   file is the same function to rounding;
5. the oscillator ``x' = x + Omega y - x (x^2 + y^2)``,
   ``y' = -Omega x + y - y (x^2 + y^2)`` is appended exactly as in
   bench/auto_runner.py (bench/README.md).

Example
-------
>>> import cranksynth as cs
>>> from bench.xpp_ode import design_ode_text
>>> text = design_ode_text(cs.Design(S=0.5, xi=0.01, mu2=0.02, modes=2))   # doctest: +SKIP
>>> print(text.splitlines()[-4])                                              # doctest: +SKIP
y' = -om*x + y - y*(x^2 + y^2)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca

__all__ = ["GeneratedOde", "ode_from_function", "design_ode_text", "design_ode", "rod_names",
           "UnsupportedOperation"]


class UnsupportedOperation(ValueError):
    """The CasADi algorithm uses an operation (or t in a way) the generator cannot write."""


def _opnames() -> dict[int, str]:
    return {getattr(ca, k): k for k in dir(ca) if k.startswith("OP_")}


# --------------------------------------------------------------------------
# The DAG: t-free nodes, constants, phases
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class _Phase:
    """A t-dependent value ``k * omega * t + u`` (omega^power; u a node index or None)."""

    k: float
    power: int
    u: int | None


class _Graph:
    """Expression DAG with structural hashing.

    Node kinds: ``("name", text)`` (a state or parameter), ``("const", value)``,
    ``(op, a, b)`` with op an XPP operator or function name and operand node
    indices.
    """

    def __init__(self) -> None:
        self.nodes: list[tuple] = []
        self.index: dict[tuple, int] = {}
        #: node -> c when the node is c * omega (the forcing parameter), for phases
        self.omega_multiple: dict[int, float] = {}

    def add(self, node: tuple) -> int:
        key = node
        if node[0] == "const":
            v = float(node[1])
            key = ("const", v if v != 0.0 else 0.0)      # -0.0 and 0.0 are one node
        i = self.index.get(key)
        if i is None:
            i = len(self.nodes)
            self.nodes.append(key)
            self.index[key] = i
        return i

    def const(self, value: float) -> int:
        return self.add(("const", float(value)))

    def value(self, i: int) -> float | None:
        n = self.nodes[i]
        return n[1] if n[0] == "const" else None

    # arithmetic with folding of constants and of the trivial identities
    def op(self, name: str, *args: int) -> int:
        vals = [self.value(a) for a in args]
        if all(v is not None for v in vals):
            folded = _fold(name, vals)
            if folded is not None:
                return self.const(folded)
        same = self._identity(name, args, vals)
        return self.add((name, *args)) if same is None else same

    def _identity(self, name: str, args: tuple[int, ...], vals: list[float | None]) -> int | None:
        """The node ``name(args)`` reduces to by x + 0, x * 1, x * 0, x / 1, --x; None if none."""
        if name == "+":
            return args[1] if vals[0] == 0.0 else args[0] if vals[1] == 0.0 else None
        if name == "-":
            if vals[1] == 0.0:
                return args[0]
            return self.op("neg", args[1]) if vals[0] == 0.0 else None
        if name == "*":
            if vals[0] == 0.0 or vals[1] == 0.0:
                return self.const(0.0)
            return args[1] if vals[0] == 1.0 else args[0] if vals[1] == 1.0 else None
        if name == "/" and vals[1] == 1.0:
            return args[0]
        if name == "neg":
            inner = self.nodes[args[0]]
            return inner[1] if inner[0] == "neg" else None
        return None


def _fold(name: str, v: list[float]) -> float | None:
    try:
        f = {"+": lambda a, b: a + b, "-": lambda a, b: a - b, "*": lambda a, b: a * b,
             "/": lambda a, b: a / b, "neg": lambda a: -a, "^": lambda a, b: a**b,
             "sqrt": math.sqrt, "sin": math.sin, "cos": math.cos, "tan": math.tan,
             "asin": math.asin, "acos": math.acos, "atan": math.atan, "exp": math.exp,
             "ln": math.log, "abs": abs, "sinh": math.sinh, "cosh": math.cosh, "tanh": math.tanh,
             "atan2": math.atan2}.get(name)
        if f is None:
            return None
        out = float(f(*v))
        return out if math.isfinite(out) else None
    except (ValueError, ZeroDivisionError, OverflowError):
        return None


#: CasADi unary operations and their XPP function (or operator).
_UNARY = {"OP_SIN": "sin", "OP_COS": "cos", "OP_TAN": "tan", "OP_ASIN": "asin", "OP_ACOS": "acos",
          "OP_ATAN": "atan", "OP_EXP": "exp", "OP_LOG": "ln", "OP_SQRT": "sqrt", "OP_FABS": "abs",
          "OP_SINH": "sinh", "OP_COSH": "cosh", "OP_TANH": "tanh", "OP_SIGN": "sign",
          "OP_FLOOR": "flr", "OP_NEG": "neg", "OP_ERF": "erf", "OP_NOT": "not"}
#: CasADi binary operations and their XPP operator (or function).
_BINARY = {"OP_ADD": "+", "OP_SUB": "-", "OP_MUL": "*", "OP_DIV": "/", "OP_POW": "^",
           "OP_CONSTPOW": "^", "OP_ATAN2": "atan2", "OP_FMIN": "min", "OP_FMAX": "max",
           "OP_LT": "<", "OP_LE": "<=", "OP_EQ": "==", "OP_NE": "!=", "OP_AND": "&", "OP_OR": "|"}


class _Translator:
    """Reads a CasADi SX Function of (t, x, p) into a :class:`_Graph`."""

    def __init__(self, f: ca.Function, state: list[str], params: list[str], omega_index: int,
                 osc: tuple[str, str], inputs: tuple[int, int, int]) -> None:
        self.f, self.g = f, _Graph()
        self.state, self.params, self.omega_index = state, params, omega_index
        self.it, self.ix, self.ip = inputs
        self.sx, self.cx = self.g.add(("name", osc[0])), self.g.add(("name", osc[1]))
        self.multiple: dict[int, tuple[int, int]] = {1: (self.sx, self.cx)}
        self.ops = _opnames()

    # sin(k theta), cos(k theta) as nodes in x = sin(theta), y = cos(theta)
    def harmonic(self, k: int) -> tuple[int, int]:
        if k < 0:
            s, c = self.harmonic(-k)
            return self.g.op("neg", s), c
        if k not in self.multiple:
            s1, c1 = self.multiple[1]
            s, c = self.harmonic(k - 1)
            g = self.g
            self.multiple[k] = (g.op("+", g.op("*", s, c1), g.op("*", c, s1)),
                                g.op("-", g.op("*", c, c1), g.op("*", s, s1)))
        return self.multiple[k]

    def trig(self, name: str, ph: _Phase, where: str) -> int:
        k = ph.k
        if ph.power != 1 or abs(k - round(k)) > 1e-12 or round(k) == 0:
            raise UnsupportedOperation(
                f"{where}: {name} of {k:g} * omega^{ph.power} * t: only sin/cos of a nonzero integer "
                "multiple of Omega t (plus t-free terms) can be written in the oscillator state")
        s, c = self.harmonic(int(round(k)))
        if ph.u is None:
            return s if name == "sin" else c
        g = self.g
        su, cu = g.op("sin", ph.u), g.op("cos", ph.u)
        if name == "sin":
            return g.op("+", g.op("*", s, cu), g.op("*", c, su))
        return g.op("-", g.op("*", c, cu), g.op("*", s, su))

    def _phase_add(self, a, b, sign: float, where: str):
        g = self.g
        if isinstance(a, _Phase) and isinstance(b, _Phase):
            if a.power != b.power:
                raise UnsupportedOperation(f"{where}: sum of t terms with different powers of omega")
            k = a.k + sign * b.k
            if a.u is None and b.u is None:
                u = None
            else:
                ua = a.u if a.u is not None else g.const(0.0)
                ub = b.u if b.u is not None else g.const(0.0)
                u = g.op("+" if sign > 0 else "-", ua, ub)
            if k == 0.0:
                return u if u is not None else g.const(0.0)
            return _Phase(k, a.power, u)
        if isinstance(a, _Phase):
            u = b if a.u is None and sign > 0 else (
                g.op("neg", b) if a.u is None else g.op("+" if sign > 0 else "-", a.u, b))
            return _Phase(a.k, a.power, u)
        # t-free a plus or minus a phase b
        nb = b if sign > 0 else _Phase(-b.k, b.power, None if b.u is None else g.op("neg", b.u))
        return self._phase_add(nb, a, 1.0, where)

    def _scale(self, ph: _Phase, c: int, where: str):
        """Phase times a t-free node c: a constant or a multiple of omega."""
        g = self.g
        v = g.value(c)
        if v is not None:
            k, power = ph.k * v, ph.power
        elif c in g.omega_multiple:
            k, power = ph.k * g.omega_multiple[c], ph.power + 1
        else:
            raise UnsupportedOperation(f"{where}: t multiplied by a quantity that is not a multiple of "
                                       "the forcing frequency; it cannot be written in the oscillator state")
        u = None if ph.u is None else g.op("*", ph.u, c)
        return _Phase(k, power, u) if k != 0.0 else (u if u is not None else g.const(0.0))

    def binary(self, name: str, a, b, where: str):
        g = self.g
        pa, pb = isinstance(a, _Phase), isinstance(b, _Phase)
        if not (pa or pb):
            out = g.op(name, a, b)
            # track c * omega for the phases
            if name in ("*", "/"):
                va, vb = g.value(a), g.value(b)
                om = g.omega_multiple
                if name == "*" and va is not None and b in om:
                    om[out] = va * om[b]
                elif name == "*" and vb is not None and a in om:
                    om[out] = vb * om[a]
                elif name == "/" and vb is not None and a in om and vb != 0.0:
                    om[out] = om[a] / vb
            return out
        if name in ("+", "-"):
            return self._phase_add(a, b, 1.0 if name == "+" else -1.0, where)
        if name == "*" and pa != pb:
            return self._scale(a, b, where) if pa else self._scale(b, a, where)
        if name == "/" and pa and not pb and g.value(b) not in (None, 0.0):
            return self._scale(a, g.const(1.0 / g.value(b)), where)
        raise UnsupportedOperation(f"{where}: {name!r} on a t-dependent value")

    def run(self) -> tuple[_Graph, dict[int, int]]:
        f = self.f
        work: dict[int, object] = {}
        outputs: dict[int, int] = {}
        rows = f.sparsity_out(0).row()
        for k in range(f.n_instructions()):
            op = self.ops.get(f.instruction_id(k), str(f.instruction_id(k)))
            ins, outs = f.instruction_input(k), f.instruction_output(k)
            where = f"instruction {k} ({op})"
            if op == "OP_OUTPUT":
                if outs[0] != 0:
                    continue                      # only the first output is the right-hand side
                v = work[ins[0]]
                if isinstance(v, _Phase):
                    raise UnsupportedOperation(f"{where}: t appears in the right-hand side itself")
                outputs[int(rows[outs[1]])] = v
            else:
                work[outs[0]] = self.instruction(k, op, [work[i] for i in ins] if op not in (
                    "OP_CONST", "OP_INPUT") else list(ins), where)
        return self.g, outputs

    def instruction(self, k: int, op: str, a: list, where: str):
        """The node (or :class:`_Phase`) instruction ``k`` computes from its operands ``a``."""
        g = self.g
        if op == "OP_CONST":
            return g.const(self.f.instruction_constant(k))
        if op == "OP_INPUT":
            return self.input(a[0], a[1], where)
        if op == "OP_ASSIGN":
            return a[0]
        if op in ("OP_SQ", "OP_TWICE", "OP_INV"):
            return self.special_unary(op, a[0], where)
        if op in _UNARY:
            return self.unary(_UNARY[op], a[0], where)
        if op in _BINARY:
            return self.binary(_BINARY[op], a[0], a[1], where)
        if op == "OP_IF_ELSE_ZERO":
            if isinstance(a[0], _Phase) or isinstance(a[1], _Phase):
                raise UnsupportedOperation(f"{where} on a t-dependent value")
            return g.op("ifz", a[0], a[1])
        raise UnsupportedOperation(f"{where}: no XPPAUT translation")

    def special_unary(self, op: str, a, where: str):
        g = self.g
        if isinstance(a, _Phase):
            if op == "OP_TWICE":
                return self._scale(a, g.const(2.0), where)
            raise UnsupportedOperation(f"{where} on a t-dependent value")
        if op == "OP_SQ":
            return g.op("^", a, g.const(2.0))
        if op == "OP_TWICE":
            return self.binary("*", g.const(2.0), a, where)
        return g.op("/", g.const(1.0), a)

    def unary(self, name: str, a, where: str):
        g = self.g
        if isinstance(a, _Phase):
            if name == "neg":
                return self._scale(a, g.const(-1.0), where)
            if name in ("sin", "cos"):
                return self.trig(name, a, where)
            raise UnsupportedOperation(f"{where}: {name} of a t-dependent value")
        out = g.op(name, a)
        if name == "neg" and a in g.omega_multiple:
            g.omega_multiple[out] = -g.omega_multiple[a]
        return out

    def input(self, i: int, nz: int, where: str):
        g = self.g
        if i == self.it:
            return _Phase(1.0, 0, None)
        if i == self.ix:
            return g.add(("name", self.state[nz]))
        if i == self.ip:
            node = g.add(("name", self.params[nz]))
            if nz == self.omega_index:
                g.omega_multiple[node] = 1.0
            return node
        raise UnsupportedOperation(f"{where}: input {i} is not t, x or p")


# --------------------------------------------------------------------------
# Writing XPP text
# --------------------------------------------------------------------------

#: Precedence of the emitted text: atoms (names, calls, parenthesized), ^, * /, + -.
_ATOM, _POW, _MUL, _ADD = 4, 3, 2, 1
#: Inline text longer than this gets a name of its own (XPPAUT reads long lines,
#: but short fixed quantities keep the file readable).
_MAX_INLINE = 160


def _num(v: float) -> str:
    """A number as XPPAUT reads it: 17 significant digits, negative ones parenthesized."""
    if v == int(v) and abs(v) < 1e15:
        s = str(int(v))
    else:
        s = repr(float(v))
        if float(s) != v:  # pragma: no cover - repr is exact
            s = f"{v:.17g}"
    return f"({s})" if v < 0 else s


def _uses(g: _Graph, outputs: dict[int, int]) -> list[int]:
    """How often each node is used by the nodes the outputs reach (folding leaves dead nodes)."""
    uses = [0] * len(g.nodes)
    live = [False] * len(g.nodes)
    for v in outputs.values():
        live[v] = True
        uses[v] += 1
    for i in range(len(g.nodes) - 1, -1, -1):
        node = g.nodes[i]
        if live[i] and node[0] not in ("name", "const"):
            for a in node[1:]:
                live[a] = True
                uses[a] += 1
    return uses


def _node_text(kind: str, a: tuple[int, ...], text: dict[int, tuple[str, int]]) -> tuple[str, int]:
    """(XPP text, precedence) of the operation ``kind`` on the nodes ``a``."""

    def operand(i: int, need: int, strict: bool = False) -> str:
        s, p = text[i]
        return s if (p > need or (p == need and not strict)) else f"({s})"

    if kind in ("+", "-"):
        # right operands parenthesized unless atoms: CasADi's evaluation order is kept
        return f"{operand(a[0], _ADD)} {kind} {operand(a[1], _ADD, strict=True)}", _ADD
    if kind in ("*", "/"):
        return f"{operand(a[0], _MUL)}{kind}{operand(a[1], _MUL, strict=True)}", _MUL
    if kind == "^":
        return f"{operand(a[0], _POW, strict=True)}^{operand(a[1], _POW, strict=True)}", _POW
    if kind == "neg":
        return f"(-{operand(a[0], _ATOM)})", _ATOM
    if kind in ("<", "<=", "==", "!=", "&", "|"):
        return f"({operand(a[0], _ATOM)}{kind}{operand(a[1], _ATOM)})", _ATOM
    if kind == "ifz":
        return f"if({text[a[0]][0]}!=0)then({text[a[1]][0]})else(0)", _ATOM
    if kind == "not":
        return f"({operand(a[0], _ATOM)}==0)", _ATOM
    return f"{kind}({', '.join(text[j][0] for j in a)})", _ATOM


def _emit(g: _Graph, outputs: dict[int, int], prefix: str) -> tuple[list[tuple[str, str]], dict[int, str]]:
    """Fixed quantities (name, text) in evaluation order and the text of each output node."""
    uses = _uses(g, outputs)
    text: dict[int, tuple[str, int]] = {}
    fixed: list[tuple[str, str]] = []
    count = 0
    for i, node in enumerate(g.nodes):
        kind = node[0]
        if kind == "name":
            text[i] = (node[1], _ATOM)
            continue
        if kind == "const":
            text[i] = (_num(node[1]), _ATOM)
            continue
        if uses[i] == 0:
            continue                                   # folded away
        s, p = _node_text(kind, node[1:], text)
        if uses[i] > 1 or len(s) > _MAX_INLINE:
            count += 1
            name = f"{prefix}{count}"
            fixed.append((name, s))
            text[i] = (name, _ATOM)
        else:
            text[i] = (s, p)
    return fixed, {r: text[v][0] for r, v in outputs.items()}


@dataclass(frozen=True)
class GeneratedOde:
    """The generated file and what it was made of.

    Attributes
    ----------
    text : str
        The .ode file.
    variables : tuple of str
        XPP state names in order: the model's states, then the oscillator ``x, y``.
    parameters : tuple of str
        XPP parameter names in the model's order (the forcing frequency last).
    n_instructions : int
        Instructions of the CasADi algorithm read.
    n_fixed : int
        Fixed quantities written.
    """

    text: str
    variables: tuple[str, ...]
    parameters: tuple[str, ...]
    n_instructions: int
    n_fixed: int


def ode_from_function(f: ca.Function, state: list[str], params: list[str], values: list[float], *,
                      omega_index: int = -1, osc: tuple[str, str] = ("x", "y"),
                      inputs: tuple[int, int, int] = (0, 1, 2), title: str = "",
                      init: dict[str, float] | None = None,
                      options: str = "meth=cvode, tol=1e-10, atol=1e-10, dt=0.05, total=100, "
                                     "maxstor=100000, bound=1e6",
                      prefix: str = "z") -> GeneratedOde:
    """Translate a CasADi SX Function ``xdot = f(t, x, p)`` into an autonomous XPPAUT file.

    Parameters
    ----------
    f : casadi.Function
        An SX Function; ``inputs`` gives the positions of t (scalar), x (n) and p;
        output 0 is x' (n entries; structural zeros are written as 0).
    state, params : list of str
        XPP names of the states and of the parameters (in the order of x and p).
    values : list of float
        Parameter values written into the ``par`` lines.
    omega_index : int
        Position in p of the forcing frequency Omega (``sin(Omega t)`` is the oscillator's x).
    osc : (str, str)
        Names of the oscillator states x = sin(Omega t), y = cos(Omega t).
    init : dict, optional
        Initial values (default: every state 0, the oscillator at x = 0, y = 1).
    options : str
        The ``@`` line.
    prefix : str
        Prefix of the fixed quantities' names.

    Returns
    -------
    GeneratedOde

    Raises
    ------
    UnsupportedOperation
        If t enters other than through sin/cos of integer multiples of Omega t, or
        the algorithm has an operation without an XPPAUT counterpart.
    """
    n = f.size1_out(0) * f.size2_out(0)
    if len(state) != n:
        raise ValueError(f"{len(state)} state names for {n} states")
    omega_index = omega_index % len(params)
    tr = _Translator(f, list(state), list(params), omega_index, osc, inputs)
    g, outputs = tr.run()
    fixed, out_text = _emit(g, outputs, prefix)
    om, (xo, yo) = params[omega_index], osc
    lines = [f"# {title}" if title else "# generated from a CasADi SX Function",
             f"# {f.n_instructions()} CasADi instructions -> {len(fixed)} fixed quantities; "
             f"forcing autonomous: {xo} = sin({om} t), {yo} = cos({om} t)"]
    pars = [f"{p}={float(v)!r}" for p, v in zip(params, values, strict=True)]
    for i in range(0, len(pars), 4):
        lines.append("par " + ", ".join(pars[i:i + 4]))
    lines += [f"{name}={s}" for name, s in fixed]
    lines += [f"{state[r]}' = {out_text.get(r, '0')}" for r in range(n)]
    lines += [f"{xo}' = {xo} + {om}*{yo} - {xo}*({xo}^2 + {yo}^2)",
              f"{yo}' = -{om}*{xo} + {yo} - {yo}*({xo}^2 + {yo}^2)"]
    ic = {s: 0.0 for s in state} | {xo: 0.0, yo: 1.0} | (init or {})
    lines.append("init " + ", ".join(f"{k}={repr(float(v))}" for k, v in ic.items()))
    lines += [f"@ {options}", "done"]
    return GeneratedOde(text="\n".join(lines) + "\n", variables=(*state, xo, yo),
                        parameters=tuple(params), n_instructions=f.n_instructions(), n_fixed=len(fixed))


# --------------------------------------------------------------------------
# The rod
# --------------------------------------------------------------------------

#: XPP names of the rod parameters (S, xi, mu2, mu3, mu4, omega).
ROD_PARAMETERS = ("s", "xi", "mu2", "mu3", "mu4", "om")


def rod_names(modes: int) -> list[str]:
    """XPP state names: ``v, w`` for one mode (as the hand-written file), else q1..qN, qd1..qdN."""
    if modes == 1:
        return ["v", "w"]
    return [f"q{i}" for i in range(1, modes + 1)] + [f"qd{i}" for i in range(1, modes + 1)]


def model_function(model) -> ca.Function:
    """``(t, x, p) -> x'`` of a cranksynth model, common subexpressions merged."""
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x", model.n), ca.SX.sym("p", model.np)
    name = "".join(c if c.isalnum() else "_" for c in model.name).strip("_")
    return ca.Function(f"{name}_rhs", [t, x, p], [ca.cse(model.expression(t, x, p))],
                       ["t", "x", "p"], ["xdot"])


def design_ode(design, omega0: float = 0.3) -> GeneratedOde:
    """The generated .ode of a rod Design (any variant, any number of modes)."""
    model = design.model
    if tuple(model.parameter_names) != ("S", "xi", "mu2", "mu3", "mu4", "omega"):
        raise ValueError(f"not a rod model: {model.parameter_names}")
    f = model_function(model)
    modes = model.n // 2
    title = (f"cranksynth rod, {design.variant}, {modes} mode{'s' if modes > 1 else ''}, from the "
             f"CasADi expression of {model.name}")
    return ode_from_function(f, rod_names(modes), list(ROD_PARAMETERS),
                             [*design.vector(omega0)], omega_index=5, title=title)


def design_ode_text(design, omega0: float = 0.3) -> str:
    """Text of :func:`design_ode`."""
    return design_ode(design, omega0).text
