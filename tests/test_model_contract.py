"""The model contract is one documented list, resolved in one place: the table of
docs/architecture.md lists exactly the members :func:`cranksynth.core.model.contract`
resolves; no module but ``core/model.py`` looks a member up by name (``getattr`` or
``hasattr``); the contract checks each member's kind, is cached per model object, and the
algorithm settings a model declares (its collocation scheme, arclength weights and
relaxation iterations) are defaults that the options override."""

import ast
import functools
import gc
import re
import weakref
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import cranksynth as cs
import cranksynth.core.model as base
from cranksynth.core.collocation import CollocationOptions
from cranksynth.core.continuation.options import ContinuationOptions
from cranksynth.core.model import ForcedODE, contract
from cranksynth.errors import ParameterError

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "cranksynth"


@functools.cache
def sources() -> tuple[tuple[str, str], ...]:
    """(path relative to the repository, text) of every module of the package but
    core/model.py, read once for the tests below."""
    return tuple((path.relative_to(ROOT).as_posix(), path.read_text())
                 for path in sorted(PACKAGE.rglob("*.py"))
                 if path.relative_to(ROOT).as_posix() != "cranksynth/core/model.py")


def test_the_sources_are_every_module_of_the_package():
    """The scans below read every module, those of subpackages too (core/collocation/ is a
    package of modules): the files on disk, less core/model.py."""
    scanned = {rel for rel, _ in sources()}
    collocation = {p.relative_to(ROOT).as_posix() for p in (PACKAGE / "core" / "collocation").glob("*.py")}
    assert len(collocation) >= 10 and collocation <= scanned
    assert "cranksynth/core/model.py" not in scanned


def documented() -> set[str]:
    lines = (ROOT / "docs" / "architecture.md").read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if line.strip().startswith("| member | default"))
    names = set()
    for line in lines[start + 2:]:
        if not line.strip().startswith("|"):
            break
        names.add(re.match(r"\|\s*`([a-z_]+)", line.strip()).group(1))
    return names


def test_every_member_of_the_contract_is_read_somewhere():
    """No member is listed that nothing reads: each is an attribute read in a module other
    than core/model.py (``contract(model).member`` or a declared ``model.member``)."""
    read = {name for _, text in sources() for name in re.findall(r"\.([A-Za-z_]\w*)", text)}
    stale = set(base.MEMBERS) - read
    assert not stale, f"contract members nothing reads: {sorted(stale)}"


def probes(names: set[str], files=None) -> dict[str, set[str]]:
    """Every ``getattr(obj, "member", ...)`` / ``hasattr(obj, "member")`` of one of ``names``
    (on any object) in ``files`` ((path, text) pairs; None: the package outside
    core/model.py): where each is."""
    found: dict[str, set[str]] = {}
    quoted = re.compile("[\"']({})[\"']".format("|".join(map(re.escape, sorted(names)))))
    for rel, text in sources() if files is None else files:
        # only a module that names a member in quotes can probe it: parse those alone
        if not quoted.search(text) or not re.search(r"\b(getattr|hasattr)\(", text):
            continue
        for node in ast.walk(ast.parse(text, filename=rel)):
            if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                    and node.func.id in ("getattr", "hasattr") and len(node.args) >= 2
                    and isinstance(node.args[1], ast.Constant) and node.args[1].value in names):
                found.setdefault(node.args[1].value, set()).add(f"{rel}:{node.lineno}")
    return found


#: The table's one required member: every Model has it, and the package reads the name of
#: objects that may be anything (a sweep's model in a log, a message's subject) by getattr.
REQUIRED = {"name"}


def test_no_module_but_the_contract_looks_up_an_optional_member():
    optional = documented() - REQUIRED
    assert len(optional) >= 20
    found = probes(optional)
    assert not found, f"look-ups of contract members outside core/model.py (use contract(model)): {found}"


def test_the_scan_finds_a_probe():
    """The scan above is not vacuous: it finds probes on any object, over several lines, and
    core/model.py's own look-ups when given that file."""
    text = ('fn = getattr(orbit.model, "shape_weights", None)\nok = hasattr(\n    m, "kernel_key")\n'
            'fine = getattr(m, "name", None), getattr(m, "other")\n')
    found = probes(documented() - REQUIRED, (("example.py", text),))
    assert found == {"shape_weights": {"example.py:1"}, "kernel_key": {"example.py:2"}}
    model_py = (PACKAGE / "core" / "model.py").read_text()
    own = probes(documented() - REQUIRED, (("cranksynth/core/model.py", model_py),))
    assert {"collocation_scheme", "output_bound", "slider_force"} <= set(own)


def test_the_table_lists_what_the_contract_resolves():
    assert documented() == set(base.MEMBERS)
    assert set(base.MEMBERS) == {f for f in base.ModelContract.__dataclass_fields__}


def _rhs(t, x, p):
    return [x[1], -2 * p["zeta"] * x[1] - x[0] - p["beta"] * x[0] ** 3 + p["F"] * ca.cos(p["omega"] * t)]


PARAMETERS = {"zeta": 0.05, "beta": 0.5, "F": 0.1, "omega": 1.0}


def _duffing(name: str, cls=ForcedODE):
    return cls(name, n=2, rhs=_rhs, parameters=PARAMETERS)


def test_defaults_of_a_model_without_optional_members():
    c = contract(_duffing("plain"))
    assert (c.collocation_scheme, c.output_bound, c.periodic_forcing, c.forcing_revolutions) == \
        ("gauss", float("inf"), False, 1)
    assert (c.position_states, c.mesh_resolves_modes, c.cold_homotopy, c.relaxation_iterations) == \
        (0, True, (), 0)
    assert c.axial_force_rates is True
    assert c.output_rate is None and c.kernel_key is None and c.slider_force is None
    assert all(getattr(c, name) is None for name in base.FUNCTIONS)
    assert not c.structured and not c.has_shape


def test_the_rods_contracts():
    staged = cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="exact", modes=3).model
    c = contract(staged)
    assert c.structured and c.position_states == 3 and c.output_bound == 1.0 and c.periodic_forcing
    assert c.kernel_key == staged.kernel_key() and len(c.kernel_key) == 64
    np.testing.assert_array_equal(c.output_rate, staged.output_rate)
    printed = contract(cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="printed").model)
    assert not printed.structured and printed.has_shape and printed.kernel_key is None
    # the protocols as groups: the staged exact rod has every stage member, the distributed
    # rod every geometric, modal and continuation one (and no kernel_key: not StageBlocks)
    distributed = cs.Design(S=0.5, xi=0.01, mu2=0.02, eta=0.05, alpha2=3.06).model
    assert isinstance(staged, base.StageBlocks) and not isinstance(staged, base.RodGeometry)
    assert all(isinstance(distributed, P) for P in (base.RodGeometry, base.ModalInfo, base.ContinuationHints))
    assert not isinstance(distributed, base.StageBlocks) and contract(distributed).structured


def test_the_contract_is_resolved_once_per_model_object():
    m = _duffing("cached")
    assert contract(m) is contract(m)
    assert contract(m) is not contract(_duffing("cached"))
    with pytest.raises(AttributeError):
        contract(m).position_states = 1          # frozen
    alive = weakref.ref(m)
    del m
    gc.collect()
    assert alive() is None                       # the cache holds no model alive


class _Radau(ForcedODE):
    collocation_scheme = "radau"


@pytest.mark.parametrize("member, value", [
    ("collocation_scheme", "euler"), ("output_bound", "large"), ("output_bound", 0.0),
    ("periodic_forcing", 1), ("position_states", -1), ("position_states", 3),
    ("forcing_revolutions", 0), ("relaxation_iterations", 1.5), ("cold_homotopy", (("zeta",),)),
    ("cold_homotopy", (("omega", 1.0),)), ("output_rate", [1.0]), ("stage_block_function", 3),
    ("kernel_key", lambda: 7), ("axial_force_rates", "no"), ("shape_weights", "weights")])
def test_a_member_of_the_wrong_kind_names_the_member_and_the_model(member, value):
    cls = type("Bad", (ForcedODE,), {member: staticmethod(value) if callable(value) else value})
    model = _duffing("badly_made", cls)
    with pytest.raises(ParameterError) as err:
        contract(model)
    assert err.value.name == member and "badly_made" in str(err.value)
    assert "\n" not in str(err.value)


def test_contract_of_something_that_is_not_a_model():
    with pytest.raises(ParameterError, match="model"):
        contract(object())
    with pytest.raises(ParameterError, match="model"):
        contract([])                             # unhashable


# -------------------------------------------------------------- options over the model's defaults

def test_collocation_scheme_option_wins_over_the_models():
    """``CollocationOptions(scheme=...)`` overrides the model's ``collocation_scheme``: the
    Radau orbit of a Gauss model is the orbit of the same equations declared Radau, to
    rounding, and differs from its Gauss orbit by the discretization error only."""
    gauss, radau = _duffing("duffing_g"), _duffing("duffing_r", _Radau)
    a = cs.periodic_orbit(gauss.at(), omega=1.2, options=CollocationOptions(scheme="radau"))
    b = cs.periodic_orbit(radau.at(), omega=1.2)
    c = cs.periodic_orbit(radau.at(), omega=1.2, options=CollocationOptions(scheme="gauss"))
    d = cs.periodic_orbit(gauss.at(), omega=1.2)
    assert (a.scheme, b.scheme, c.scheme, d.scheme) == ("radau", "radau", "gauss", "gauss")
    np.testing.assert_allclose(a.mesh_x, b.mesh_x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(c.mesh_x, d.mesh_x, rtol=0, atol=1e-12)
    # Radau IIA (order 7 at 4 points) against Gauss (order 8): the same orbit to ~1e-9, not bit for bit
    gap = np.abs(a.mesh_x - d.mesh_x).max()
    assert 0 < gap < 1e-7
    with pytest.raises(ParameterError, match="scheme"):
        CollocationOptions(scheme="lobatto")


class _Weighted(ForcedODE):
    relaxation_iterations = 1

    def arclength_weights(self, values):
        return np.array([2.0, 0.5])


def test_continuation_options_win_over_the_models_arclength_weights_and_relaxation():
    """The model's ``arclength_weights`` and ``relaxation_iterations`` are defaults of the
    continuation: a plain model with the same values as options follows the weighted model's
    branch step for step, and the weighted model with unit weights and no relaxation as
    options the plain model's; the located folds are the same on every branch (the weights
    change the steps, not the curve: 1e-9)."""
    plain, weighted = _duffing("duffing_plain"), _duffing("duffing_weighted", _Weighted)
    span = (0.8, 1.6)
    a = cs.frequency_response(weighted.at(), omega=span)
    own = ContinuationOptions(arclength_weights=(2.0, 0.5), relaxation_iterations=1)
    b = cs.frequency_response(plain.at(), omega=span, options=own)
    c = cs.frequency_response(plain.at(), omega=span)
    d = cs.frequency_response(weighted.at(), omega=span,
                              options=ContinuationOptions(arclength_weights=[1, 1], relaxation_iterations=0))
    np.testing.assert_array_equal(a.omega, b.omega)
    np.testing.assert_array_equal(a.amplitude, b.amplitude)
    np.testing.assert_array_equal(c.omega, d.omega)
    np.testing.assert_array_equal(c.amplitude, d.amplitude)
    assert len(a.omega) != len(c.omega)          # the weights do change the steps
    folds = [[sp.omega for sp in br.special_points if sp.kind == "LP"] for br in (a, c)]
    assert len(folds[0]) == len(folds[1]) == 2
    np.testing.assert_allclose(folds[0], folds[1], rtol=0, atol=1e-9)


@pytest.mark.parametrize("field, value", [
    ("arclength_weights", (1.0, 0.0)), ("arclength_weights", "1 1"), ("arclength_weights", ()),
    ("arclength_weights", (1.0, float("nan"))), ("relaxation_iterations", -1),
    ("relaxation_iterations", 101), ("relaxation_iterations", 1.5)])
def test_continuation_options_refuse_bad_settings(field, value):
    with pytest.raises(ParameterError) as err:
        ContinuationOptions(**{field: value})
    assert err.value.name == field


def test_arclength_weights_of_the_wrong_length_name_the_model():
    with pytest.raises(ParameterError, match="arclength_weights.*duffing_three"):
        cs.frequency_response(_duffing("duffing_three").at(), omega=(0.8, 1.6),
                              options=ContinuationOptions(arclength_weights=(1.0, 1.0, 1.0)))
