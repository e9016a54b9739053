"""Issue 25's API items: each test reproduces one report (it failed before the fix)."""

import dataclasses
import math
import tomllib

import casadi as ca
import numpy as np
import pytest
import reference as ref
from cli_run import run
from rods import DEFAULT_ROD_TOML

import cranksynth as cs
from cranksynth.analysis import design as dz
from cranksynth.analysis.certificates import CertificateOptions
from cranksynth.analysis.design.scp import SCPOptions

# ---------------------------------------------------------------------------
# item 15: a wrong, missing or surplus field of a design or options dataclass
# ---------------------------------------------------------------------------

#: every public design and options dataclass (and the models, terms and tasks a user
#: builds by keyword), with a valid construction
PUBLIC = [
    (cs.Design, dict(S=0.5, xi=0.01, mu2=0.02)),
    (cs.RodUnits, dict(omega_1t=100.0, length=0.5)),
    (cs.CollocationOptions, {}),
    (cs.ContinuationOptions, {}),
    (cs.TongueOptions, {}),
    (cs.SimulationOptions, {}),
    (cs.SweepOptions, {}),
    (SCPOptions, {}),
    (CertificateOptions, {}),
    (cs.Task, dict(name="steady_amplitude", params={"omega": 0.5})),
    (cs.models.ForcedODE, dict(name="osc", n=1, parameters={"omega": 1.0},
                               rhs=lambda t, x, p: [-x[0] + ca.cos(p["omega"] * t)])),
    (dz.SuperharmonicLimit, {}), (dz.AmplitudeLimit, {}), (dz.FloquetMargin, {}),
    (dz.SuperharmonicAmplitude, {}), (dz.PeakAmplitude, {}), (dz.InstabilityWidth, {}),
    (dz.DampingCost, {}), (dz.Weighted, dict(terms=((1.0, dz.PeakAmplitude()),))),
    (dz.ObjectiveLimit, dict(term=dz.PeakAmplitude(), bound=0.1)),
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
        cs.Design(S=0.5, xi=0.01, variant="printed")
    assert exc.value.name == "mu2"
    with pytest.raises(cs.ParameterError, match="did you mean 'mu4'") as exc:
        cs.Design(S=0.5, xi=0.01, mu2=0.02, mu5=0.1, variant="printed")
    assert exc.value.name == "mu5"
    d = cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="printed")
    with pytest.raises(cs.ParameterError, match="a field of Design: S, xi, mu2") as exc:
        d.replace(foo=1)
    assert exc.value.name == "foo"
    with pytest.raises(cs.ParameterError, match="a field of CollocationOptions: ncol") as exc:
        cs.CollocationOptions(foo=1)
    with pytest.raises(cs.ParameterError, match="given both by position and by name"):
        cs.Design(0.5, 0.01, 0.02, S=1.0, variant="printed")
    # Scales.time is derived (init=False): naming it is an unknown field, not a silent drop
    with pytest.raises(cs.ParameterError) as exc:
        cs.RodUnits(omega_1t=1.0, length=1.0, time=2.0)
    assert exc.value.name == "time"


def test_a_design_problem_names_its_fields_too():
    with pytest.raises(cs.ParameterError, match="a field of DesignProblem") as exc:
        cs.DesignProblem(bse=cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="printed"))
    assert exc.value.name == "bse"


# ---------------------------------------------------------------------------
# items 7 and 14: the rod's domain ends where its numerics stop being right
# ---------------------------------------------------------------------------

def _closure(orb, design, omega):
    """Each state's change over one period integrated from the orbit's start
    (scipy Radau, rtol 1e-12), over that state's amplitude on the orbit."""
    from scipy.integrate import solve_ivp

    sol = solve_ivp(lambda t, x: ref.rhs(t, x, design, omega), (0.0, orb.period), orb.x0,
                    method="Radau", rtol=1e-12, atol=1e-20,
                    jac=lambda t, x: ref.rhs_jacobian(t, x, design, omega))
    scale = np.abs(orb.x).max(axis=0) if orb.x.shape[-1] == 2 else np.abs(orb.x).max(axis=1)
    return np.abs(sol.y[:, -1] - orb.x0) / scale


def test_overdamped_rod_is_refused_where_its_orbit_would_not_close():
    # the issue's call: at mu2 = 1e6 the orbit's v' closed to only 7e-4
    with pytest.raises(cs.ParameterError, match=r"allowed \[0, 1\]") as exc:
        cs.Design(S=0.5, xi=0.01, mu2=1e6, variant="printed")
    assert exc.value.name == "mu2"
    with pytest.raises(cs.ParameterError) as exc:
        cs.case(5).replace(mu2=1e300)
    assert exc.value.name == "mu2"
    # from SI the input that sets it is named: mu2 = mu_c omega_1t / (2 E)
    rod = dict(L=0.25, r=0.0125, E=210e9, I=0.02 * 0.004**3 / 12, A=0.02 * 0.004, rho=7850.0,
               m_slider=0.0785)
    d, sc = cs.Design.from_physical(**rod, mu_c=0.999 * 2 * 210e9 / 943.1)   # mu2 just below 1
    assert d.mu2 == pytest.approx(1.0, abs=1e-3)
    with pytest.raises(cs.ParameterError, match=r"mu2 = mu_c omega_1t/\(2 E\) = 2") as exc:
        cs.Design.from_physical(**rod, mu_c=2 * 2 * 210e9 / sc.omega_1t)
    assert exc.value.name == "mu_c"


@pytest.mark.parametrize("omega", [0.5, 1.5])
def test_orbit_at_the_damping_bound_closes_to_its_tolerance(omega):
    d = cs.Design(S=0.5, xi=0.01, mu2=1.0, variant="printed")
    orb = cs.periodic_orbit(d, omega)
    # measured 3e-12 .. 9e-12; at mu2 = 2 it was 1e-10, at 100 1.5e-7
    assert _closure(orb, d, omega).max() < 5e-11


def _model_closure(orb, design, omega):
    """As :func:`_closure` for any rod, on the model's own right-hand side (scipy Radau,
    rtol 1e-12): each state's change over one period, over the largest state amplitude."""
    from scipy.integrate import solve_ivp

    model, p = design.model, ca.DM(np.asarray(design.vector(omega), float))
    t, x = ca.SX.sym("t"), ca.SX.sym("x", model.n)
    e = model.expression(t, x, p)
    f, J = ca.Function("f", [t, x], [e]), ca.Function("J", [t, x], [ca.jacobian(e, x)])
    sol = solve_ivp(lambda s, y: np.asarray(f(s, y)).ravel(), (0.0, orb.period), orb.x0, method="Radau",
                    rtol=1e-12, atol=1e-20, jac=lambda s, y: np.asarray(J(s, y)))
    return np.abs(sol.y[:, -1] - orb.x0) / np.abs(orb.x).max()


@pytest.mark.slow
@pytest.mark.parametrize("omega", [0.5, 1.5])
def test_default_rod_at_the_damping_bound_closes_to_its_tolerance(omega):
    # the issue's call on the default rod (the exact rod, 3 modes): refused as on the printed form
    with pytest.raises(cs.ParameterError, match=r"allowed \[0, 1\]") as exc:
        cs.Design(S=0.5, xi=0.01, mu2=1e6)
    assert exc.value.name == "mu2"
    d = cs.Design(S=0.5, xi=0.01, mu2=1.0)
    assert d.variant == "exact" and d.model.n == 6
    orb = cs.periodic_orbit(d, omega)
    # mode 3 is damped 9 times as strongly (Kelvin-Voigt: mu2 n^2): the stiffest decay of the
    # default rod; measured 5e-11 (0.5) and 6e-10 (1.5), the default mesh's own error (a
    # 4x finer mesh moves the start by as much)
    assert _model_closure(orb, d, omega).max() < 5e-9


def test_speed_beyond_the_rod_s_domain_is_a_parameter_error():
    default = cs.Design(S=0.5, xi=0.01, mu2=0.02)          # the exact rod: the same domain
    for call in (lambda: cs.periodic_orbit(cs.case(5), 1e300),
                 lambda: cs.simulate(cs.case(5), 1e300, t_end=1.0),
                 lambda: cs.periodic_orbit(cs.case(5), 1001.0),
                 lambda: cs.periodic_orbit(default, 1e300), lambda: cs.simulate(default, 1001.0, t_end=1.0),
                 lambda: cs.frequency_response(default, omega=(0.3, 1e300))):
        with pytest.raises(cs.ParameterError, match=r"allowed \(0, 1000\]") as exc:
            call()
        assert exc.value.name == "omega"
    # at the bound the orbit is the linear response (4.24): X = (2/pi) xi Omega^2 / |1 - Omega^2|
    orb = cs.periodic_orbit(cs.case(5), 1000.0)
    assert orb.amplitude == pytest.approx(2.0 / math.pi * 0.01 * 1e6 / (1e6 - 1.0), rel=1e-3)


def test_crank_nearly_as_long_as_the_rod_is_refused():
    for variant in ("printed", "exact"):
        with pytest.raises(cs.ParameterError, match=r"allowed \(0, 0.95\]") as exc:
            cs.Design(S=0.5, xi=0.999999, mu2=0.02, variant=variant)
        assert exc.value.name == "xi"
    with pytest.raises(cs.ParameterError, match="cannot complete a turn"):
        cs.Design(S=0.5, xi=1.0, mu2=0.02, variant="printed")


def test_crank_at_the_xi_bound_is_still_solved_right():
    # xi = 0.95 at Omega = 0.3: the largest multiplier (2.9e5) of the default mesh
    # against a 4x finer one (measured 7e-15 relative)
    d = cs.Design(S=0.5, xi=0.95, mu2=0.02, variant="printed")
    orb = cs.periodic_orbit(d, 0.3)
    fine = cs.periodic_orbit(d, 0.3, options=cs.CollocationOptions(ntst=4 * orb.ntst))
    big = np.sort(np.abs(orb.multipliers))[-1]
    assert abs(big - np.sort(np.abs(fine.multipliers))[-1]) < 1e-9 * big


# ---------------------------------------------------------------------------
# item 8a: a blow-up is an error, not a trajectory
# ---------------------------------------------------------------------------

def test_diverging_simulation_is_a_convergence_error():
    d = cs.Design(S=0.5, xi=0.5, mu2=0.02, variant="printed")
    with pytest.raises(cs.ConvergenceError, match="diverged") as exc:
        cs.simulate(d, 1.5, t_end=837.0)
    t_cross = float(str(exc.value).split("at t = ")[1].split()[0])
    # the reference integration crosses |v| = 1 at the same time (to the 1/64-period sampling)
    from scipy.integrate import solve_ivp

    def hit(t, x):
        return abs(x[0]) - 1.0

    hit.terminal = True
    sol = solve_ivp(lambda t, x: ref.rhs(t, x, d, 1.5), (0.0, 20.0), [0.0, 0.0], method="DOP853",
                    rtol=1e-10, atol=1e-12, events=hit)
    assert sol.status == 1
    assert 0.0 <= t_cross - sol.t_events[0][0] <= 2 * math.pi / 1.5 / 64 + 1e-9
    # below the bound the same trajectory is returned and agrees with the reference
    tr = cs.simulate(d, 1.5, t_end=2.0)
    assert tr.v[-1] == pytest.approx(ref.trace(d, 1.5, [0.0, 0.0], [2.0])[0, -1], rel=1e-7)


def _model_crossing(design, omega: float, t_end: float) -> float:
    """When the model's output first reaches 1 from rest: scipy DOP853 (rtol 1e-10) on the
    model's own right-hand side, with an event."""
    from scipy.integrate import solve_ivp

    model, p = design.model, ca.DM(np.asarray(design.vector(omega), float))
    t, x = ca.SX.sym("t"), ca.SX.sym("x", model.n)
    f = ca.Function("f", [t, x], [model.expression(t, x, p)])
    out = np.asarray(model.output, float)

    def hit(s, y):
        return abs(out @ y) - 1.0

    hit.terminal = True
    sol = solve_ivp(lambda s, y: np.asarray(f(s, y)).ravel(), (0.0, t_end), np.zeros(model.n),
                    method="DOP853", rtol=1e-10, atol=1e-12, events=hit)
    assert sol.status == 1
    return float(sol.t_events[0][0])


@pytest.mark.slow
def test_diverging_default_rod_is_a_convergence_error_not_a_cvodes_message():
    # on the default rod (the exact rod, 3 modes) CVODES gives up (too much work) after the
    # blow-up and before the end, where the bound was checked: its raw message came out.
    # 1000 steps a sample make it give up by t = 100 (the default's 1e5 take a minute)
    d = cs.Design(S=0.5, xi=0.5, mu2=0.02)
    assert d.variant == "exact"
    with pytest.raises(cs.ConvergenceError, match="diverged") as exc:
        cs.simulate(d, 1.5, t_end=837.0, options=cs.SimulationOptions(max_steps=1000))
    msg = str(exc.value)
    assert "CVODES gave up before t = 837" in msg and ".cpp" not in msg
    t_cross = float(msg.split("at t = ")[1].split()[0])
    assert 0.0 <= t_cross - _model_crossing(d, 1.5, 40.0) <= 2 * math.pi / 1.5 / 64 + 1e-9


def test_cvodes_failure_before_a_blow_up_says_where_and_how_far():
    d = cs.Design(S=0.5, xi=0.5, mu2=0.02)
    # 300 steps a sample: CVODES gives up at t = 12.9, before the deflection reaches one rod
    # length (at 15.85, the reference crossing): the message says where, and how large it got
    with pytest.raises(cs.ConvergenceError, match="stayed|within the model's bound 1") as exc:
        cs.simulate(d, 1.5, t_end=837.0, options=cs.SimulationOptions(max_steps=300))
    msg = str(exc.value)
    assert "diverged" not in msg and ".cpp" not in msg and "CV_TOO_MUCH_WORK" in msg
    stop = float(msg.split("stopped between t = ")[1].split()[2])
    reached = float(msg.split("|output| reached ")[1].split()[0])
    assert stop < _model_crossing(d, 1.5, 40.0) and reached < 1.0
    with pytest.raises(cs.ConvergenceError, match=r"stopped between t = 0 and 0.0654"):
        cs.simulate(d, 1.5, t_end=837.0, options=cs.SimulationOptions(max_steps=1))


def test_simulate_command_exits_1_on_a_blow_up(capsys):
    rc, out, err = run(["simulate", "--variant", "printed",
                        "--S", "0.5", "--xi", "0.5", "--mu2", "0.02", "--omega", "1.5",
                        "--t-end", "837"], capsys)
    assert rc == 1 and "diverged" in err and len(err.strip().splitlines()) == 1
    assert "1.23e+66" not in out


# ---------------------------------------------------------------------------
# items 8b and 16: files and small inputs
# ---------------------------------------------------------------------------

PROBLEM = {"variables": {"S": [0.0, 1.0]},
           "objective": {"type": "superharmonic_amplitude", "order": 2, "omega": 0.5}}


def test_problem_file_with_both_base_and_rod_is_refused():
    rod = tomllib.loads(DEFAULT_ROD_TOML)
    # the issue's file: a [base] xi = 0.03 (a 15 mm crank on this 0.5 m rod) against the rod's 5 mm
    data = {**PROBLEM, "rod": rod, "base": {"xi": 0.03}}
    with pytest.raises(cs.ParameterError, match=r"no \[base\] table with \[rod\]") as exc:
        cs.DesignProblem.from_dict(data)
    assert exc.value.name == "base"
    # the rod alone gives the design of its own SI values: xi = r/L
    prob = cs.DesignProblem.from_dict({**PROBLEM, "rod": rod})
    assert prob.base.xi == pytest.approx(rod["r"] / rod["L"], rel=1e-15)


def test_nu_does_not_bypass_the_range_of_G():
    rod = dict(L=0.5, r=0.005, E=210e9, I=1.0667e-10, A=8e-5, rho=7850.0, m_slider=0.157,
               model="distributed")
    # G = 1 Pa: E/(2 G) - 1 = 1e11, far outside (-1, 0.5], whether nu is given or not
    for extra in (dict(G=1.0), dict(G=1.0, nu=0.3)):
        with pytest.raises(cs.ParameterError, match=r"E/\(2 G\) - 1 in \(-1, 0.5\]") as exc:
            cs.Design.from_physical(**rod, **extra)
        assert exc.value.name == "G"
    # steel's G = E / (2 (1 + nu)) with nu given too is fine: alpha2 = E / (k' G)
    d, _ = cs.Design.from_physical(**rod, G=210e9 / 2.6, nu=0.3)
    k = 10 * 1.3 / (12 + 11 * 0.3)
    assert d.alpha2 == pytest.approx(2.6 / k, rel=1e-12)


@pytest.mark.parametrize("kind, limit", [("superharmonic_limit", "max_amplitude"),
                                         ("amplitude_limit", "max_amplitude"),
                                         ("floquet_margin", "rho_max")])
def test_constraint_in_a_file_must_state_its_limit(kind, limit):
    from cranksynth.analysis.design.terms import CONSTRAINTS, make_term

    spec = {"type": kind, "omega": 0.5 if kind != "floquet_margin" else [0.3, 0.8]}
    with pytest.raises(cs.ParameterError, match="states its limit") as exc:
        make_term(spec, CONSTRAINTS, "[[constraints]] 1")
    assert exc.value.name == limit
    term = make_term({**spec, limit: 2e-4 if limit == "max_amplitude" else 0.9}, CONSTRAINTS)
    assert getattr(term, limit) == (2e-4 if limit == "max_amplitude" else 0.9)


@pytest.mark.parametrize("bad", [2.5, "5", True, 0, 28, None])
def test_case_refuses_what_is_not_a_case_number(bad):
    with pytest.raises(cs.ParameterError) as exc:
        cs.case(bad)
    assert exc.value.name == "case"


def test_case_accepts_integers_and_integral_floats():
    assert cs.case(5.0) == cs.case(np.int64(5)) == cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="printed")


def test_start_values_are_checked_against_the_variables():
    from cranksynth.analysis import design as dz

    kw = dict(base=cs.case(5), variables={"S": (0.0, 1.0), "mu2": (0.01, 0.03)},
              objective=dz.superharmonic_amplitude(2, 0.5))
    with pytest.raises(cs.ParameterError, match=r"\[0.01, 0.03\]") as exc:
        cs.DesignProblem(**kw, start_values=(0.5, 0.1))          # mu2 outside its bounds
    assert exc.value.name == "start_values.mu2"
    for wrong in ((0.5,), (0.5, 0.02, 1.0), "ab"):               # wrong length: was a raw zip error
        with pytest.raises(cs.ParameterError, match="2 values") as exc:
            cs.DesignProblem(**kw, start_values=wrong)
        assert exc.value.name == "start_values"
    prob = cs.DesignProblem(**kw, start_values=(0.25, 0.02))
    assert prob.start.tolist() == [0.25, 0.02]


def test_tolerance_reads_the_rod_file_that_orbit_reads(tmp_path, capsys):
    f = tmp_path / "rod.toml"
    f.write_text(DEFAULT_ROD_TOML + "allowable = 250e6\n")
    rc, out, err = run(["orbit", "--physical", f, "--rpm", "3000", "--quiet"], capsys)
    assert rc == 0, err
    rc, out, err = run(["tolerance", "--physical", f, "--n", "2", "--omega", "0.5", "--tol", "m_slider=2g",
                        "--serial", "--quantities", "response", "--quiet"], capsys)
    assert rc == 0, err


# ---------------------------------------------------------------------------
# items 13a and 14: options that cost without end, starts outside the range
# ---------------------------------------------------------------------------

def test_steady_task_caps_max_periods_with_the_cost_named(capsys):
    from cranksynth.cli import main

    # on the default rod (the exact rod, 3 modes) as on the printed form: the cost named is both
    for variant in (["--variant", "printed"], []):
        rc = main(["sweep", *variant,
                   "--omega", "0.5", "--grid", "mu2=0,0.01", "--param", "max_periods=1000000000",
                   "--quiet"])
        err = capsys.readouterr().err.strip()
        assert rc == 2 and len(err.splitlines()) == 1
        assert err.startswith("cranksynth: error: max_periods=1000000000") and "2..100000" in err
        assert "about 17 and 100 min per item" in err and "60 ms for the default rod" in err


def _period_cost(design, periods: int) -> float:
    """CPU seconds a period of an undamped rod, which never settles, costs the steady task."""
    import time

    from cranksynth.analysis.sweep import steady_amplitude

    with pytest.raises(cs.ConvergenceError):         # the kernels built outside the timing
        steady_amplitude(design, 0.5, max_periods=2)
    t = time.process_time()
    with pytest.raises(cs.ConvergenceError, match=f"within {periods} periods"):
        steady_amplitude(design, 0.5, max_periods=periods)
    return (time.process_time() - t) / periods


def test_steady_task_period_cost_is_what_the_cap_says():
    # the cap's message names 10 ms per period of the single-mode rod (a wall time at
    # load; 3.3 ms of CPU measured): 200 periods within a factor 10 either way
    from cranksynth.analysis.sweep.steady import PERIOD_COST

    per = _period_cost(cs.case(5).replace(mu2=0.0), 200)
    assert PERIOD_COST / 10 < per < 10 * PERIOD_COST


@pytest.mark.slow
def test_steady_task_period_cost_of_the_default_rod_is_what_the_cap_says():
    # the default rod's period (measured 63 ms of CPU; 19 times the printed form's) within a
    # factor 3 of the 60 ms the message names
    from cranksynth.analysis.sweep.steady import DEFAULT_ROD_PERIOD_COST

    d = cs.Design(S=0.5, xi=0.01, mu2=0.0)
    assert d.variant == "exact" and d.modes == 3
    per = _period_cost(d, 40)
    assert DEFAULT_ROD_PERIOD_COST / 3 < per < 3 * DEFAULT_ROD_PERIOD_COST


def test_continuation_step_cap_is_bounded():
    with pytest.raises(cs.ParameterError, match=r"allowed \(0, 1\]") as exc:
        cs.ContinuationOptions(ds_max=1e9)
    assert exc.value.name == "ds_max"
    with pytest.raises(cs.ParameterError) as exc:
        cs.TongueOptions(ds_max=2.0)
    assert exc.value.name == "ds_max"


def test_continuation_at_the_step_bound_matches_a_small_step_branch():
    # ds_max = 1 (the bound) against the default 0.1: the same special points, both
    # against the shooting reference values of case 5 (tests/reference.py)
    br = cs.frequency_response(cs.case(5), omega=(0.3, 3.0), options=cs.ContinuationOptions(ds_max=1.0))
    got = sorted(p.omega for p in br.special_points)
    want = sorted(row[1] for row in ref.REFERENCE_CASE5)
    assert br.complete and np.allclose(got, want, atol=1e-7)


def test_start_orbit_outside_the_requested_range_is_refused():
    d = cs.case(5)
    orb = cs.periodic_orbit(d, 0.5)
    with pytest.raises(cs.ParameterError, match=r"requested range \[0.6, 1\]") as exc:
        cs.frequency_response(d, omega=(0.6, 1.0), start=orb)
    assert exc.value.name == "start"
    with pytest.raises(cs.ParameterError, match="the continuation's Omega = 0.6") as exc:
        cs.continuation(d, "S", (0.0, 1.0), omega=0.6, start=orb)
    assert exc.value.name == "start"
    far = cs.periodic_orbit(d.replace(S=2.0), 0.5)
    with pytest.raises(cs.ParameterError, match=r"S in the requested range \[0, 1\]") as exc:
        cs.continuation(d, "S", (0.0, 1.0), omega=0.5, start=far)
    assert exc.value.name == "start"
    with pytest.raises(cs.ParameterError) as exc:
        cs.frequency_response(d, omega=(0.3, 1e300))
    assert exc.value.name == "omega"


# ---------------------------------------------------------------------------
# item 8a: the orbit command says when its mesh is too coarse for its multipliers
# ---------------------------------------------------------------------------

def test_orbit_command_notes_a_mesh_too_coarse_for_its_multipliers(monkeypatch, capsys):
    import cranksynth.core.collocation.orbit as col

    argv = ["orbit", "--variant", "printed", "--S", "0.5", "--xi", "0.05", "--mu2", "0.02", "--omega", "1.5"]
    rc, out, err = run(argv, capsys)
    assert rc == 0 and "MeshWarning" not in err
    # the default mesh's multipliers are the tight shooting solution's (to 1e-8)
    sh = ref.shooting_orbit(cs.Design(S=0.5, xi=0.05, mu2=0.02, variant="printed"), 1.5)
    orb = cs.periodic_orbit(cs.Design(S=0.5, xi=0.05, mu2=0.02, variant="printed"), 1.5)
    assert np.max(np.abs(np.sort_complex(orb.multipliers) - np.sort_complex(sh.multipliers))) < 1e-8
    # on 4 intervals the same orbit's multipliers are off: the command must say so
    real = col.intervals_for
    monkeypatch.setattr(col, "intervals_for", lambda system, options, period, omega=None:
                        4 if options.ntst is None else real(system, options, period, omega))
    coarse = cs.periodic_orbit(cs.Design(S=0.5, xi=0.05, mu2=0.02, variant="printed"), 1.5)
    assert np.max(np.abs(np.sort_complex(coarse.multipliers) - np.sort_complex(sh.multipliers))) > 1e-6
    rc, out, err = run(argv, capsys)
    assert rc == 0 and "cranksynth: note: MeshWarning: the mesh of ntst=4 may be too coarse" in err
    assert len(err.strip().splitlines()) == 1


# ---------------------------------------------------------------------------
# item 8a: an "orbit" of a system that is not periodic
# ---------------------------------------------------------------------------

def _duffing(forcing):
    import casadi as ca

    def f(t, x, p):
        return [x[1], -2 * p["zeta"] * x[1] - x[0] - p["beta"] * x[0] ** 3 + p["F"] * ca.cos(forcing(t, p))]

    return cs.models.ForcedODE(f"duffing_{forcing.__name__}", n=2, rhs=f,
                               parameters={"zeta": 0.05, "beta": 0.1, "F": 0.1, "omega": 1.0})


def test_orbit_of_a_system_that_is_not_periodic_is_refused():
    from scipy.integrate import solve_ivp

    def fixed(t, p):             # forcing at 1.3 rad/s whatever omega is: not 2 pi/omega-periodic
        return 1.3 * t

    def tracking(t, p):          # the periodic one, cos(omega t)
        return p["omega"] * t

    with pytest.raises(cs.ParameterError, match="no periodic orbit exists") as exc:
        cs.periodic_orbit(_duffing(fixed).at(), 0.5)
    assert exc.value.name == "rhs"
    # the periodic model's orbit is one: integrated over two periods it comes back (scipy)
    orb = cs.periodic_orbit(_duffing(tracking).at(), 0.5)

    def f(t, x):
        return [x[1], -0.1 * x[1] - x[0] - 0.1 * x[0] ** 3 + 0.1 * math.cos(0.5 * t)]

    sol = solve_ivp(f, (0.0, 2 * orb.period), orb.x0, method="DOP853", rtol=1e-12, atol=1e-14)
    assert np.max(np.abs(sol.y[:, -1] - orb.x0)) < 1e-9 * np.max(np.abs(orb.x))
    # and the fixed-frequency model, solved at its own period (omega = 1.3), is periodic too
    assert cs.periodic_orbit(_duffing(fixed).at(), 1.3).period == pytest.approx(2 * math.pi / 1.3)


# ---------------------------------------------------------------------------
# item 13: the distributed rod's shear flexibility and rotary inertia are bounded
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("kw, name", [(dict(alpha2=1e9), "alpha2"), (dict(alpha2=3.06, alpha3=1e9), "alpha3"),
                                      (dict(alpha2=100.1), "alpha2")])
def test_shear_soft_or_rotary_heavy_rod_is_refused_at_once(kw, name):
    import time

    t = time.perf_counter()
    with pytest.raises(cs.ParameterError, match=r"allowed \(0, 100\]") as exc:
        cs.periodic_orbit(cs.Design(S=0.5, xi=0.01, mu2=0.02, eta=0.02, **kw), 1.5)
    assert exc.value.name == name
    assert time.perf_counter() - t < 1.0           # it ran past 90 s


def test_si_section_beyond_the_bounds_names_G_or_J():
    rod = dict(L=0.5, r=0.005, E=210e9, I=1.0667e-10, A=8e-5, rho=7850.0, m_slider=0.157,
               model="distributed")
    # an isotropic G has E/G <= 3 (E/(2 G) - 1 <= 0.5): alpha2 = E/(k' G) passes 100 through a small k'
    with pytest.raises(cs.ParameterError, match="alpha2 = E/\\(k' G\\) <= 100") as exc:
        cs.Design.from_physical(**rod, G=210e9 / 3.0, shear_coefficient=0.02)
    assert exc.value.name == "G"
    d, _ = cs.Design.from_physical(**rod, G=210e9 / 3.0, shear_coefficient=0.031)
    assert d.alpha2 == pytest.approx(3.0 / 0.031, rel=1e-12) and d.alpha2 <= 100
    with pytest.raises(cs.ParameterError, match="alpha3 = J/\\(rho I\\) <= 100") as exc:
        cs.Design.from_physical(**rod, J=101 * 7850.0 * 1.0667e-10)
    assert exc.value.name == "J"
