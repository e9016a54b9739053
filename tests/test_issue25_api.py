"""Issue 25's API items: each test reproduces one report (it failed before the fix)."""

import dataclasses

import pytest

import cranksynth as cs
from cranksynth.certificates import CertificateOptions
from cranksynth.design.scp import SCPOptions

# ---------------------------------------------------------------------------
# item 15: a wrong, missing or surplus field of a design or options dataclass
# ---------------------------------------------------------------------------

#: every public design and options dataclass, with a valid construction
PUBLIC = [
    (cs.Design, dict(S=0.5, xi=0.01, mu2=0.02)),
    (cs.Scales, dict(omega_1t=100.0, length=0.5)),
    (cs.CollocationOptions, {}),
    (cs.ContinuationOptions, {}),
    (cs.TongueOptions, {}),
    (cs.SimulationOptions, {}),
    (cs.SweepOptions, {}),
    (SCPOptions, {}),
    (CertificateOptions, {}),
]


@pytest.mark.parametrize("cls, good", PUBLIC, ids=lambda c: getattr(c, "__name__", ""))
def test_unknown_field_is_a_parameter_error_listing_the_fields(cls, good):
    names = [f.name for f in dataclasses.fields(cls) if f.init]
    wrong = names[0] + "x"   # one letter off the first field: the did-you-mean must find it
    with pytest.raises(cs.ParameterError) as exc:
        cls(**good, **{wrong: 1})
    assert exc.value.name == wrong
    msg = str(exc.value)
    assert f"did you mean {names[0]!r}" in msg
    assert all(n in msg for n in names)
    assert isinstance(exc.value, TypeError)   # what the dataclass raised: old handlers still catch it


def test_the_issue_s_design_and_options_calls():
    with pytest.raises(cs.ParameterError, match=r"mu2 is missing: Design requires S, xi, mu2") as exc:
        cs.Design(S=0.5, xi=0.01)
    assert exc.value.name == "mu2"
    with pytest.raises(cs.ParameterError, match="did you mean 'mu4'") as exc:
        cs.Design(S=0.5, xi=0.01, mu2=0.02, mu5=0.1)
    assert exc.value.name == "mu5"
    d = cs.Design(S=0.5, xi=0.01, mu2=0.02)
    with pytest.raises(cs.ParameterError, match="a field of Design: S, xi, mu2") as exc:
        d.replace(foo=1)
    assert exc.value.name == "foo"
    with pytest.raises(cs.ParameterError, match="a field of CollocationOptions: ncol") as exc:
        cs.CollocationOptions(foo=1)
    with pytest.raises(cs.ParameterError, match="given both by position and by name"):
        cs.Design(0.5, 0.01, 0.02, S=1.0)
    # Scales.time is derived (init=False): naming it is an unknown field, not a silent drop
    with pytest.raises(cs.ParameterError) as exc:
        cs.Scales(omega_1t=1.0, length=1.0, time=2.0)
    assert exc.value.name == "time"


def test_a_design_problem_names_its_fields_too():
    with pytest.raises(cs.ParameterError, match="a field of DesignProblem") as exc:
        cs.DesignProblem(bse=cs.Design(S=0.5, xi=0.01, mu2=0.02))
    assert exc.value.name == "bse"
