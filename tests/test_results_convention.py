"""The result convention (docs/architecture.md, "Results"): every result that can end in more
than one way carries ``status`` (a StrEnum of its module) and ``message``, ``ok`` where success
is a state; no bare ``success`` field; the old names are deprecated read-only properties."""

from __future__ import annotations

import dataclasses
import enum
import importlib
import pkgutil

import numpy as np
import pytest

import cranksynth

#: Results with a ``status`` but no ``message`` yet, each with the reason it is left: the test
#: fails when one gains a message (remove it here) and when another class lacks one.
NO_MESSAGE_YET: set = set()


def _modules() -> list:
    names = [m.name for m in pkgutil.walk_packages(cranksynth.__path__, "cranksynth.")
             if not m.name.endswith("__main__")]
    return [importlib.import_module(n) for n in names]


#: Modules whose dataclasses are not results: ``report.data`` holds the schemas of data.json,
#: whose fields (``status``, ``success``) mirror the keys a study writes.
NOT_RESULTS = ("cranksynth.report.data",)


def _classes_of(predicate) -> dict:
    """Every class defined in the package (not re-exported) that satisfies ``predicate``."""
    out = {}
    for mod in _modules():
        if mod.__name__ in NOT_RESULTS:
            continue
        for obj in vars(mod).values():
            if isinstance(obj, type) and obj.__module__ == mod.__name__ and predicate(obj):
                out[f"{obj.__module__}.{obj.__qualname__}"] = obj
    return out


@pytest.fixture(scope="module")
def dataclasses_of_the_package() -> dict:
    return _classes_of(dataclasses.is_dataclass)


def _has(cls: type, name: str) -> bool:
    return name in {f.name for f in dataclasses.fields(cls)} or isinstance(getattr(cls, name, None), property)


def test_the_package_has_its_result_dataclasses(dataclasses_of_the_package):
    # the enumeration sees the results the convention is about (not an empty set that passes)
    names = {k.rsplit(".", 1)[1] for k in dataclasses_of_the_package}
    assert {"OptimizationResult", "ParetoPoint", "SCPRun", "ModeCount", "Certificate",
            "InstabilityInterval", "Branch", "PeriodicOrbit", "NLPRun"} <= names


def test_every_result_with_a_status_has_a_message(dataclasses_of_the_package):
    with_status = {k: c for k, c in dataclasses_of_the_package.items() if _has(c, "status")}
    assert len(with_status) >= 5
    missing = {k for k, c in with_status.items() if not _has(c, "message")}
    assert missing == NO_MESSAGE_YET


def test_no_result_has_a_bare_success_field(dataclasses_of_the_package):
    bare = {k for k, c in dataclasses_of_the_package.items()
            if "success" in {f.name for f in dataclasses.fields(c)}}
    assert bare == set()


def test_every_enum_of_the_package_is_a_strenum():
    enums = _classes_of(lambda c: issubclass(c, enum.Enum))
    assert {"OptimizationStatus", "SCPStop", "ModeCountStatus", "CertificateStatus",
            "StopReason", "IntervalStatus", "NLPStatus"} <= {k.rsplit(".", 1)[1] for k in enums}
    assert {k for k, c in enums.items() if not issubclass(c, enum.StrEnum)} == set()


def test_optimization_status_of_an_end_point():
    from cranksynth.analysis.design import OptimizationStatus as S

    assert [S.of(c, f) for c, f in ((True, True), (False, True), (True, False), (False, False))] == [
        S.CONVERGED, S.NOT_CONVERGED, S.INFEASIBLE, S.INFEASIBLE]


def test_scp_stop_messages_are_the_optimizations_texts():
    from cranksynth.analysis.design.scp import SCPStop

    assert SCPStop.NO_DECREASE.message == "converged: no predicted decrease within the trust region"
    assert SCPStop.ITERATIONS.message == "iteration limit reached"
    assert {s for s in SCPStop if s.converged} == {SCPStop.NO_DECREASE, SCPStop.SMALL_RADIUS}


def test_a_certificate_has_status_ok_and_a_one_line_message():
    from cranksynth.core.lmi import CertificateStatus, lyapunov_certificate

    M = np.diag([0.5, -0.3])
    c = lyapunov_certificate([M], rho=0.6)
    assert c.status is CertificateStatus.CERTIFIED and c.ok and c.verified
    assert c.message == "certified: 1 of 1 matrices at rho <= 0.6 (spectral radius <= 0.5, common)"
    bad = lyapunov_certificate([np.diag([0.9, 0.1])], rho=0.6)      # rho(M) = 0.9 > 0.6
    assert not bad.ok and bad.status in (CertificateStatus.REFUTED, CertificateStatus.NOT_CERTIFIED)
    assert bad.message.startswith(f"{bad.status.value}: 0 of 1 matrices") and "\n" not in bad.message
    assert bad.as_dict()["status"] == bad.status.value


def test_old_names_are_deprecated_read_only_properties():
    from cranksynth.analysis.design.scp import SCPRun, SCPStop

    run = SCPRun(None, [], SCPStop.ITERATIONS, [], {})
    assert not run.ok and run.message == "iteration limit reached"
    with pytest.warns(DeprecationWarning, match=r"SCPRun\.stop is deprecated; use status"):
        assert run.stop is SCPStop.ITERATIONS
    with pytest.raises(AttributeError):
        run.stop = SCPStop.NO_DECREASE


def test_an_optimization_result_is_ok_when_converged_and_its_success_is_deprecated():
    from cranksynth.analysis.design import OptimizationResult, OptimizationStatus

    def result(status):
        return OptimizationResult(None, np.zeros(1), 0.0, {}, 0.0, status, "", "scp", 0, [], None)

    assert [result(s).ok for s in OptimizationStatus] == [s is OptimizationStatus.CONVERGED
                                                          for s in OptimizationStatus]
    with pytest.warns(DeprecationWarning, match=r"success is deprecated; use ok"):
        assert result(OptimizationStatus.INFEASIBLE).success is False
    with pytest.warns(DeprecationWarning, match=r"success is deprecated; use ok"):
        assert result(OptimizationStatus.CONVERGED).success is True


@pytest.mark.parametrize("status,pd1,pd2,width,start", [
    ("COMPLETE", 0.95, 1.05, 0.1, "width 0.1 between PD1 0.95, PD2 1.05; searched Omega 0.8..1.2 around 1"),
    ("BOUND", 0.95, None, 0.25, "width at least 0.25 (PD1 0.95, PD2 beyond the range); searched"),
    ("NO_INTERVAL", None, None, 0.0, "no interval: the orbit at 1 is stable against period doubling"),
    ("OTHER_INSTABILITY", None, None, float("nan"),
     "no parametric interval: the orbit at 1 is unstable otherwise (largest |multiplier| 1.5)"),
])
def test_an_instability_interval_says_its_width_in_one_line(status, pd1, pd2, width, start):
    from types import SimpleNamespace

    from cranksynth.core.continuation.result import InstabilityInterval, IntervalStatus

    def sp(w):
        return None if w is None else SimpleNamespace(omega=w)

    iv = InstabilityInterval(sp(pd1), sp(pd2), width, IntervalStatus[status], 1.0, (0.8, 1.2),
                             np.array([1.5, -0.2], complex))
    assert iv.message.startswith(start) and "\n" not in iv.message
    assert iv.ok is (status in ("COMPLETE", "NO_INTERVAL"))
