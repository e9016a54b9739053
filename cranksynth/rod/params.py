"""Design parameters of the flexible connecting rod (dimensionless, section 2.4).

A :class:`Design` is *what is asked*: the mass ratio, the length ratio and the
damping of one mechanism, plus the model variant.  The operating speed Omega is
not part of the design; it is passed to the solvers.  Giving the slenderness
``eta`` (with the shear flexibility ``alpha2`` and the rotary inertia
``alpha3``) selects the chapter-2 distributed rod
(:func:`cranksynth.models.distributed_rod`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np

from cranksynth._util.aliases import deprecated_name
from cranksynth._util.fields import strict_fields
from cranksynth.core.model import check_in_domain
from cranksynth.errors import ParameterError, check_finite, check_int, check_nonnegative, check_positive
from cranksynth.rod import distributed_model as continuum
from cranksynth.rod.reduced_model import (
    DOMAIN_WHY,
    DOMAINS,
    MODAL_VARIANTS,
    MU2_MAX,
    VARIANTS,
    XI_MAX,
    RodModel,
    check_modes,
    exact_rod,
    rod,
)
from cranksynth.rod.slider import SliderForce, check_offset
from cranksynth.rod.units import RodUnits, omega_from_rpm

__all__ = ["ALL_VARIANTS", "DEFAULT_MODES", "DEFAULT_VARIANT", "DESIGN_FIELDS", "DESIGN_KEYS", "DISTRIBUTED",
           "DISTRIBUTED_FIELDS", "EXACT", "MACHINE_FIELDS", "PHYSICAL_DISTRIBUTED", "PHYSICAL_FIELDS",
           "PHYSICAL_REQUIRED", "PHYSICAL_ROD_KEYS", "ROD_KEYS", "Design", "RodUnits", "distributed_section",
           "omega_from_rpm", "resolved_variant"]

#: Names of the design parameters, in the order the model's parameter vector uses.
DESIGN_FIELDS = ("S", "xi", "mu2", "mu3", "mu4")

#: The distributed rod's further parameters (its vector: DESIGN_FIELDS, these, MACHINE_FIELDS, omega).
DISTRIBUTED_FIELDS = ("eta", "alpha2", "alpha3")

#: The mechanism's geometry beyond r/L: the piston-pin offset e/L (the distributed rod's parameter;
#: the exact rod has it too, compiled into its model, not in its parameter vector).
MACHINE_FIELDS = ("offset",)

#: The keys a dimensionless design table of a study or problem file may set (eta,
#: alpha2 and alpha3 select the distributed rod, as for :class:`Design`).
DESIGN_KEYS = (*DESIGN_FIELDS, "variant", "modes", *DISTRIBUTED_FIELDS, *MACHINE_FIELDS)

#: The variant name of the distributed rod (set when eta is given).
DISTRIBUTED = "distributed"

#: The variant name of the reduced exact rod (which has the offset and the slider force too).
EXACT = "exact"

#: The variant of a Design that names none: the reduced exact rod (docs/exact.md), the
#: distributed rod's eta -> 0 limit, 0.2 % from a geometrically exact multibody code where
#: the dissertation's equation (4.21) is up to 12-32 % off near the primary resonance.
DEFAULT_VARIANT = "exact"

#: Its mode count when ``modes`` is not given.  The rigid-body load drives mode n with the
#: weight 2/(n pi) and the even modes do not move the mid-span, so the output converges in
#: steps of two modes: N = 1 misses mode 3's +2.3 % at Omega 2.5, N = 3 is within 0.5 % of the
#: exact rod to Omega ~ 2.5 (mode 5 adds 0.17 % there, 0.8 % at Omega 5) and its special points
#: of Table 6.1 case 5 within 1e-5 of N = 4's (docs/exact.md section 3).  N = 5, for 0.5 % to
#: Omega 5, costs about twice N = 3's response and a far longer compilation of its stage
#: block (bench/exact_rod.py measures both; docs/exact.md section 5):
#: the CLI and the report choose N by :func:`cranksynth.rod.modal.mode_count` over their range.
DEFAULT_MODES = 3


def resolved_variant(variant: str | None) -> str:
    """The rod form a variant name selects: none named (None, in a Design, a rod file or a
    study) is :data:`DEFAULT_VARIANT`; a name is itself (checked where it is used)."""
    return DEFAULT_VARIANT if variant is None else variant

#: Every variant a design may name (the rod family's and the distributed rod's).
ALL_VARIANTS = (*VARIANTS, DISTRIBUTED)

#: The SI fields of a rod, as :meth:`Design.from_physical` takes them: the first
#: seven are required, the others optional (the damping coefficients default to 0,
#: ``c`` to sqrt(3 I / A), ``allowable`` to none).  Rod files, the ``[rod]`` table of
#: study and problem files and ``--physical`` use these keys and, for the distributed
#: rod, :data:`PHYSICAL_DISTRIBUTED` (together :data:`ROD_KEYS`).
PHYSICAL_FIELDS = ("L", "r", "E", "I", "A", "rho", "m_slider", "mu_c", "mu_b", "mu_s", "c", "allowable")

#: The required ones.
PHYSICAL_REQUIRED = PHYSICAL_FIELDS[:7]

#: The SI fields of the distributed rod's section and the pin offset [m], as
#: :meth:`Design.from_physical` takes them (``model = "distributed"`` selects it; the
#: others are optional).
PHYSICAL_DISTRIBUTED = ("model", "G", "nu", "shear_coefficient", "J", "offset")

#: The keys of an SI rod table (rod files, ``[rod]`` of study and problem files): the one
#: list of the SI description of a rod; :data:`PHYSICAL_ROD_KEYS` adds the model's form.
ROD_KEYS = (*PHYSICAL_FIELDS, *PHYSICAL_DISTRIBUTED)

#: The keys of an SI rod given as a mapping with its model's form (a tolerance study's rod,
#: a problem file's ``[rod]``, a rod file's table): :data:`ROD_KEYS`, ``variant`` and ``modes``.
PHYSICAL_ROD_KEYS = (*ROD_KEYS, "variant", "modes")


@strict_fields
@dataclass(frozen=True)
class Design:
    """Dimensionless parameters of a slider-crank mechanism with an elastic rod.

    Parameters
    ----------
    S : float
        Mass ratio m_slider / (rho A L), >= 0.
    xi : float
        Length ratio r / L, in (0, 0.95].  At xi >= 1 the crank cannot complete
        a turn (sin(phi) = -xi sin(Omega t) has no solution); beyond 0.95 the rod
        angle's acceleration xi Omega^2 / (1 - xi^2)^(3/2) defeats the
        integrator and the mesh (:data:`~cranksynth.rod.reduced_model.XI_MAX`).
    mu2 : float
        Internal (Kelvin-Voigt) damping mu_c omega_1t / (2 E), in [0, 1]: the
        first mode's damping ratio, critically damped at 1; beyond it the
        collocation's orbits no longer close to their tolerance
        (:data:`~cranksynth.rod.reduced_model.MU2_MAX`).
    mu3 : float, default 0
        Bearing friction mu_b pi^4 / (2 rho A L^3 omega_1t), >= 0.
    mu4 : float, default 0
        Slider friction mu_s / (2 rho A L omega_1t), >= 0.
    variant : {"printed", "consistent", "galerkin", "exact", "distributed"}, optional
        ``"printed"`` is eq. (4.21) as printed in the dissertation (its Table
        6.2 numbers use it); ``"consistent"`` is the term-by-term
        nondimensionalization of eq. (4.20); ``"galerkin"`` is the Galerkin
        projection of the beam equation (4.14) with the axial force (4.9)
        (:mod:`cranksynth.rod.galerkin`), see docs/model.md; ``"exact"`` is
        the reduced exact rod, the distributed rod's eta -> 0 limit with exact
        kinematics and strains (:mod:`cranksynth.rod.exact`, docs/exact.md).  Default:
        "exact" (:data:`DEFAULT_VARIANT`), with or without ``modes``;
        "distributed" (the only one allowed) when ``eta`` is given.  The
        dissertation's forms are named explicitly; :func:`cranksynth.case`
        gives Table 6.1's cases in the printed form.
    modes : int, optional
        Flexural modes sin(n pi x), n = 1..modes: 1..8 for "exact" (default
        :data:`DEFAULT_MODES` = 3; :func:`cranksynth.rod.modal.mode_count` chooses
        N by convergence over a speed range), 1..12 for the "galerkin" form
        (default 1), 1 for the printed and consistent forms.  For the
        distributed rod: the modes its discretization resolves, 1..8
        (default 1; docs/distributed.md section 8).
    eta : float, optional
        Slenderness sqrt(I/A)/L in (0, 0.2]: selects the chapter-2 distributed
        rod (axial field, shear flexibility, rotary inertia; 0.00231 for a
        0.5 m rod 4 mm thick).
    alpha2 : float, optional
        Shear flexibility E/(k' G) in (0, 100], required with ``eta`` (3.06
        for a steel rectangle, nu = 0.3; beyond 100 the rod is shear-soft and
        its orbits are not found: :data:`~cranksynth.rod.distributed_model.ALPHA2_MAX`).
    alpha3 : float, default 1
        Rotary inertia J/(rho I) in (0, 100] (1 for a uniform rod); only with
        ``eta`` (:data:`~cranksynth.rod.distributed_model.ALPHA3_MAX`).
    offset : float, default 0
        Piston-pin offset e/L, |offset| < 1 - xi: the slider guide lies at
        height e above the crank centre, on the side the crank pin passes at
        theta = 90 deg, so that sin(phi) = offset - xi sin(Omega t)
        (:mod:`cranksynth.rod.slider`).  Only the exact rod (``variant="exact"``)
        and the distributed rod (``eta``) have it; the dissertation's variants refuse a
        nonzero offset.
    slider_force : SliderForce, optional
        A gas or process force on the slider along the guide over one crank
        revolution (or two: a 720 deg table, a four-stroke cycle, whose orbits span
        two revolutions), positive towards the crank, in units of rho A L^2 omega_1t^2
        (so the Euler load pi^2 E I / L^2 is 1/pi^2; ``from_physical`` converts
        a table in N).  Its largest compression must stay below the rod's static
        buckling load (the exact rod's Euler load 1/pi^2; the distributed rod's with
        the shear correction, 1 / (pi^2 (1 + pi^2 alpha2 eta^2))).  Only with
        ``variant="exact"`` or ``eta``.

    Examples
    --------
    >>> import cranksynth as cs
    >>> d = cs.Design(S=0.5, xi=0.01, mu2=0.02)
    >>> d.xi
    0.01
    >>> d.variant, d.modes
    ('exact', 3)
    >>> cs.Design(S=0.5, xi=0.01, mu2=0.02, modes=5).variant
    'exact'
    >>> cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="printed").modes
    1
    >>> cs.Design(S=0.5, xi=0.01, mu2=0.02, eta=0.00231, alpha2=3.06).model.n
    58
    """

    S: float
    xi: float
    mu2: float
    mu3: float = 0.0
    mu4: float = 0.0
    variant: str | None = None
    modes: int | None = None
    eta: float | None = None
    alpha2: float | None = None
    alpha3: float = 1.0
    offset: float = 0.0
    slider_force: SliderForce | None = None

    def __post_init__(self) -> None:
        self._check_dimensionless()
        if self.eta is not None or self.variant == DISTRIBUTED:
            self._check_distributed()
            return
        if self.alpha2 is not None or self.alpha3 != 1.0:
            name = "alpha2" if self.alpha2 is not None else "alpha3"
            raise ParameterError(name, getattr(self, name), "None (the default) unless eta is given",
                                 "the shear flexibility and rotary inertia belong to the distributed rod")
        self._resolve_variant()
        self._check_machine()

    def _check_dimensionless(self) -> None:
        """S, xi, mu2, mu3, mu4 and the offset's finiteness: the fields every rod form has."""
        object.__setattr__(self, "S", check_nonnegative("S", self.S))
        xi = check_finite("xi", self.xi)
        if not 0.0 < xi < 1.0:
            raise ParameterError(
                "xi", self.xi, f"(0, {XI_MAX:g}]",
                "at xi >= 1 the crank cannot complete a turn; xi = r/L must be positive")
        # rod.XI_MAX and MU2_MAX say what breaks beyond the bounds
        object.__setattr__(self, "xi", check_in_domain("xi", xi, DOMAINS["xi"], DOMAIN_WHY["xi"]))
        object.__setattr__(self, "mu2", check_in_domain(
            "mu2", check_nonnegative("mu2", self.mu2), DOMAINS["mu2"], DOMAIN_WHY["mu2"]))
        for name in ("mu3", "mu4"):
            object.__setattr__(self, name, check_nonnegative(name, getattr(self, name)))
        object.__setattr__(self, "offset", check_finite("offset", self.offset))

    def _resolve_variant(self) -> None:
        """The variant (the default's when none is named) and its mode count, checked."""
        if self.variant is None:
            if self.modes is not None:
                top = MODAL_VARIANTS[DEFAULT_VARIANT]
                try:
                    check_int("modes", self.modes, 1, top)
                except ParameterError as exc:
                    why = (f"modes without a variant select the {DEFAULT_VARIANT} rod; "
                           f"variant='galerkin' takes 1..{MODAL_VARIANTS['galerkin']}")
                    raise ParameterError("modes", self.modes, exc.allowed, why) from None
            object.__setattr__(self, "variant", resolved_variant(None))
        if self.variant not in ALL_VARIANTS:
            raise ParameterError("variant", self.variant, " or ".join(map(repr, ALL_VARIANTS)))
        if self.modes is None:
            object.__setattr__(self, "modes", DEFAULT_MODES if self.variant == DEFAULT_VARIANT else 1)
        object.__setattr__(self, "modes", check_modes(self.variant, self.modes))

    def _check_machine(self) -> None:
        """The offset and the slider force, once the variant is resolved: the exact rod has
        them, the dissertation's forms refuse them."""
        if self.variant == EXACT:
            object.__setattr__(self, "offset", check_offset(self.offset, self.xi))
            self._check_slider_force()
        elif self.slider_force is not None:
            raise ParameterError("slider_force", "a table", f"None (the default) unless variant={EXACT!r} "
                                 "or eta is given",
                                 f"a slider force is built in the exact rod (variant {EXACT!r}) and the "
                                 f"distributed rod (variant {DISTRIBUTED!r}, Design(..., eta=...)) only")
        elif self.offset != 0.0:
            raise ParameterError("offset", self.offset, f"0 (the default) unless variant={EXACT!r} "
                                 "or eta is given",
                                 f"a piston-pin offset is built in the exact rod (variant {EXACT!r}) and the "
                                 f"distributed rod (variant {DISTRIBUTED!r}, Design(..., eta=...)) only")

    def _check_distributed(self) -> None:
        if self.variant not in (None, DISTRIBUTED):
            raise ParameterError("variant", self.variant, f"None or {DISTRIBUTED!r} with eta",
                                 "eta selects the distributed rod")
        object.__setattr__(self, "variant", DISTRIBUTED)
        if self.eta is None:
            raise ParameterError("eta", None, f"(0, {continuum.DOMAINS['eta'][1]:g}] with variant "
                                 f"{DISTRIBUTED!r}", "the distributed rod needs its slenderness sqrt(I/A)/L")
        if self.alpha2 is None:
            raise ParameterError("alpha2", None, "(0, 100] (required with eta)",
                                 "the shear flexibility E/(k' G); 3.06 for a steel rectangle")
        for name in DISTRIBUTED_FIELDS:
            object.__setattr__(self, name, continuum.check_parameter(name, getattr(self, name)))
        object.__setattr__(self, "offset", check_offset(self.offset, self.xi))
        self._check_slider_force()
        object.__setattr__(self, "modes", 1 if self.modes is None else
                           check_int("modes", self.modes, 1, continuum.MAX_MODES))

    def _check_slider_force(self) -> None:
        f = self.slider_force
        if f is None:
            return
        if isinstance(f, dict):
            f = SliderForce(**f)
            object.__setattr__(self, "slider_force", f)
        if not isinstance(f, SliderForce):
            raise ParameterError("slider_force", type(f).__name__, "a SliderForce or None")
        # the inextensible rod buckles at the Euler load (1/pi^2 in these units)
        critical = _buckling_load(self.eta, self.alpha2) if self.distributed else 1.0 / math.pi**2
        peak = f.largest()[0]
        if peak >= critical:
            raise ParameterError("slider_force", f"a largest force of {peak:.6g}",
                                 f"< {critical:.6g}, the rod's static buckling load",
                                 "the gas load alone buckles the rod (units rho A L^2 omega_1t^2)")

    @property
    def distributed(self) -> bool:
        """Whether the design is the chapter-2 distributed rod (eta given)."""
        return self.eta is not None

    @property
    def fields(self) -> tuple[str, ...]:
        """The design parameters of the model, in its parameter order (omega excluded)."""
        return DESIGN_FIELDS + DISTRIBUTED_FIELDS + MACHINE_FIELDS if self.distributed else DESIGN_FIELDS

    @property
    def model(self) -> RodModel | continuum.DistributedRodModel:
        """The rod model this design configures (shared per variant, modes and slider force)."""
        if self.distributed:
            return continuum.distributed_rod(self.modes, slider_force=self.slider_force)
        if self.variant == EXACT:
            return exact_rod(self.modes, self.offset, self.slider_force)
        return rod(self.variant, self.modes)

    def replace(self, **changes: float | str) -> Design:
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def value(self, name: str) -> float:
        """The value of a design parameter (S, xi, mu2, mu3, mu4; eta, alpha2, alpha3 and
        offset too for the distributed rod)."""
        if name not in self.fields:
            raise ParameterError("parameter", name, f"one of {', '.join(self.fields)}")
        return getattr(self, name)

    def as_dict(self) -> dict:
        """Plain dict of the fields (JSON-friendly); eta, alpha2, alpha3 and offset only
        for the distributed rod."""
        # the fields are numbers, strings and None: a shallow copy is asdict's deep one
        # (sweeps form 10^5 of these before they start)
        d = dict(vars(self))
        if not self.distributed:
            for k in DISTRIBUTED_FIELDS + MACHINE_FIELDS:
                # the exact rod's offset is kept when it has one
                if k != "offset" or self.variant != EXACT or not self.offset:
                    del d[k]
        f = d.pop("slider_force")
        if f is not None:
            d["slider_force"] = {"crank_angle_deg": list(f.crank_angle_deg), "force": list(f.force)}
        return d

    def vector(self, omega: float) -> np.ndarray:
        """The model's parameter vector [S, xi, mu2, mu3, mu4, Omega] (the
        distributed rod: [S, xi, mu2, mu3, mu4, eta, alpha2, alpha3, offset, Omega])."""
        return np.array([getattr(self, k) for k in self.fields] + [float(omega)])

    def __repr__(self) -> str:
        # the distributed rod's fields only for the distributed rod
        names = [f.name for f in fields(self)
                 if (self.distributed or f.name not in DISTRIBUTED_FIELDS + MACHINE_FIELDS
                     or (f.name == "offset" and self.variant == EXACT and self.offset))
                 and (f.name != "slider_force" or self.slider_force is not None)]
        return f"Design({', '.join(f'{k}={getattr(self, k)!r}' for k in names)})"

    @property
    def model_name(self) -> str:
        """The model in words, as the pages and the command line state it."""
        if self.distributed:
            return f"the chapter-2 distributed rod (eta = {self.eta:g}, {self.modes} modes resolved)"
        return {"exact": f"the exact rod with N = {self.modes} modes",
                "printed": "the dissertation's equation (4.21) as printed (one mode)",
                "consistent": "equation (4.20) made dimensionless term by term (one mode)",
                "galerkin": f"the Galerkin projection of (4.14) with N = {self.modes} modes"}[self.variant]

    def label(self) -> str:
        """Short text for titles and legends: "S=0.5, xi=0.01, mu2=0.02"."""
        text = f"S={self.S:g}, xi={self.xi:g}, mu2={self.mu2:g}"
        if self.modes > 1:
            text += f", {self.modes} modes"
        if self.mu3:
            text += f", mu3={self.mu3:g}"
        if self.mu4:
            text += f", mu4={self.mu4:g}"
        if self.distributed:
            text += f", eta={self.eta:g}, alpha2={self.alpha2:g}"
            if self.alpha3 != 1.0:
                text += f", alpha3={self.alpha3:g}"
        if self.distributed or self.variant == EXACT:
            if self.offset:
                text += f", offset={self.offset:g}"
            if self.slider_force is not None:
                text += ", slider force"
        if self.variant != "printed":
            text += f" ({self.variant})"
        return text

    @classmethod
    def from_physical(cls, L: float, r: float, E: float, I: float, A: float,
                      rho: float, m_slider: float, mu_c: float = 0.0,
                      mu_b: float = 0.0, mu_s: float = 0.0,
                      variant: str | None = None, modes: int | None = None, c: float | None = None,
                      allowable: float | None = None, *, model: str | None = None,
                      G: float | None = None, nu: float | None = None,
                      shear_coefficient: float | None = None,
                      J: float | None = None, offset: float = 0.0,
                      slider_force: SliderForce | None = None) -> tuple[Design, RodUnits]:
        """Build a design from SI quantities (section 2.4 of the dissertation).

        Parameters
        ----------
        L : float
            Rod length between the pin joints [m], > 0.
        r : float
            Crank radius [m], 0 < r < L.
        E : float
            Young's modulus [Pa], > 0.
        I : float
            Second moment of area of the section about the bending axis [m^4], > 0.
        A : float
            Cross-section area [m^2], > 0.
        rho : float
            Density [kg/m^3], > 0.
        m_slider : float
            Slider (piston) mass [kg], >= 0.
        mu_c : float, default 0
            Kelvin-Voigt internal damping coefficient [Pa s], >= 0.
        mu_b : float, default 0
            Bearing friction coefficient [N m s], >= 0 (moment per relative
            rotational speed).
        mu_s : float, default 0
            Slider viscous friction coefficient [N s/m], >= 0.
        variant, modes
            The form of the rod equation and the number of flexural modes (as
            for :class:`Design`).
        c : float, optional
            Distance of the outer fibre from the neutral axis [m], > 0: the
            bending stress is E c times the curvature.  Default sqrt(3 I / A),
            which is h/2 for a rectangle of depth h in the bending plane
            (I = b h^3 / 12, A = b h); give it for any other section.
        allowable : float, optional
            Allowable (or endurance) stress of the material [Pa], > 0; with it
            :func:`cranksynth.peak_stress` gives a safety factor.
        model : {None, "distributed"}
            ``"distributed"`` builds the chapter-2 distributed rod: eta =
            sqrt(I/A)/L, alpha2 = E/(k' G), alpha3 = J/(rho I) (docs/distributed.md
            section 1).  The next four only matter then.
        G : float, optional
            Shear modulus [Pa], > 0; default E / (2 (1 + nu)).
        nu : float, optional
            Poisson's ratio in (-1, 0.5]; default E/(2 G) - 1 if G is given, else 0.3 (steel).
        shear_coefficient : float, optional
            Timoshenko's k' in (0, 1]; default the rectangle's 10 (1 + nu)/(12 + 11 nu)
            (0.850 for nu = 0.3; a circle is 6 (1 + nu)/(7 + 6 nu) = 0.886).
        J : float, optional
            Rotary inertia of the section per unit length [kg m], > 0; default
            rho I (a uniform rod: alpha3 = 1).
        offset : float, default 0
            Piston-pin offset e [m]: the slider guide's distance from the crank
            centre, positive on the side the crank pin passes at 90 deg
            (:mod:`cranksynth.rod.slider`); |e| < L - r.  The design's
            ``offset`` is e/L; only the exact (``variant="exact"``) and the
            distributed rod have it.
        slider_force : SliderForce, optional
            The gas or process force on the slider in N (positive towards the
            crank); the design's is it over rho A L^2 omega_1t^2.  Only the
            exact and the distributed rod have it.

        Returns
        -------
        design : Design
        units : RodUnits
            omega_1t [rad/s], the length scale L [m], the time scale, the
            SI section and material (E, I, A, rho, c, allowable) that stresses
            and SI results need, the checked SI inputs (``si``) and the distributed
            rod's resolved section (``section``): every SI conversion of the rod's
            results (:mod:`cranksynth.rod.units`).

        Examples
        --------
        A slender steel rod of a high-speed mechanism: 0.25 m between pins,
        a 20 mm x 4 mm section bending about its weak axis, a 12.5 mm crank
        radius and a 78.5 g slider; the internal damping coefficient is chosen
        so that mu2 is about 0.02:

        >>> import cranksynth as cs
        >>> d, sc = cs.Design.from_physical(L=0.25, r=0.0125, E=210e9,
        ...     I=0.020 * 0.004**3 / 12, A=0.020 * 0.004, rho=7850.0,
        ...     m_slider=0.0785, mu_c=8.9e6)
        >>> round(d.xi, 4), round(d.S, 4), round(d.mu2, 4)
        (0.05, 0.5, 0.02)
        >>> round(sc.omega_1t, 1)  # rad/s, i.e. about 9006 rpm
        943.1
        >>> round(sc.omega_from_rpm(4500.0), 4)  # crank speed -> Omega
        0.4997

        The same rod as the distributed model (steel, nu = 0.3, a rectangle):

        >>> d, _ = cs.Design.from_physical(L=0.25, r=0.0125, E=210e9,
        ...     I=0.020 * 0.004**3 / 12, A=0.020 * 0.004, rho=7850.0,
        ...     m_slider=0.0785, mu_c=8.9e6, model="distributed")
        >>> round(d.eta, 6), round(d.alpha2, 4), d.alpha3
        (0.004619, 3.06, 1.0)
        """
        si = _checked_si(L, r, E, I, A, rho, m_slider, mu_c, mu_b, mu_s)
        L, r, E, I, A, rho = (si[k] for k in ("L", "r", "E", "I", "A", "rho"))  # noqa: E741
        allowable = None if allowable is None else check_positive("allowable", allowable)
        if r >= L:
            raise ParameterError("r", r, f"(0, L) = (0, {L})",
                                 "a crank radius >= rod length cannot complete a turn")
        rhoAL, omega_1t, xi, dimensionless = _dimensionless(si)
        if model is not None:
            if model != DISTRIBUTED:
                raise ParameterError("model", model, f"None or {DISTRIBUTED!r}")
            section, derived = _section(E, I, A, rho, L, G, nu, shear_coefficient, J, si)
            dimensionless.update(derived)
            variant = DISTRIBUTED if variant is None else variant
        else:
            section = None
            for name, val in (("G", G), ("nu", nu), ("shear_coefficient", shear_coefficient), ("J", J)):
                if val is not None:
                    raise ParameterError(name, val, f"None unless model={DISTRIBUTED!r}",
                                         "it only enters the distributed rod")
        # a variant not named is the default's (the exact rod, which has offset and force)
        if model is not None or resolved_variant(variant) == EXACT:
            dimensionless.update(_machine(offset, slider_force, L, r, rhoAL * L * omega_1t**2,
                                          None if model is None else dimensionless))
        else:
            _refuse_machine(offset, slider_force)
        c = _derived("c = sqrt(3 I / A)", lambda: math.sqrt(3.0 * I / A), si, ("I", "A")) if c is None \
            else check_positive("c", c)
        design = cls(xi=xi, variant=variant, modes=modes, **dimensionless)
        return design, RodUnits(omega_1t=omega_1t, length=L, E=E, I=I, A=A, rho=rho, c=c, allowable=allowable,
                                si=dict(si), section=section)


def _checked_si(L: float, r: float, E: float, I: float, A: float, rho: float,  # noqa: E741
                m_slider: float, mu_c: float, mu_b: float, mu_s: float) -> dict:
    """The SI inputs of :meth:`Design.from_physical`, each in its range (the lengths, E, I,
    A and rho > 0, the slider mass and the damping coefficients >= 0), by name."""
    positive = {k: check_positive(k, v) for k, v in (("L", L), ("r", r), ("E", E), ("I", I), ("A", A),
                                                     ("rho", rho))}
    nonnegative = {k: check_nonnegative(k, v) for k, v in (("m_slider", m_slider), ("mu_c", mu_c),
                                                           ("mu_b", mu_b), ("mu_s", mu_s))}
    return {**positive, **nonnegative}


def _dimensionless(si: dict) -> tuple[float, float, float, dict]:
    """rho A L, omega_1t and xi of checked SI inputs, and the design's S, mu2, mu3, mu4;
    xi and mu2 beyond their bounds are refused, named by the SI input that sets them."""
    L, r, E, I, A, rho = (si[k] for k in ("L", "r", "E", "I", "A", "rho"))  # noqa: E741
    m_slider, mu_c, mu_b, mu_s = (si[k] for k in ("m_slider", "mu_c", "mu_b", "mu_s"))
    rhoAL = _derived("rho A L", lambda: rho * A * L, si, ("rho", "A", "L"))
    omega_1t = _derived("omega_1t = sqrt(E I pi^4 / (rho A L^4))",
                        lambda: math.sqrt(E * I * math.pi**4 / (rho * A * L**4)), si,
                        ("E", "I", "rho", "A", "L"))
    dimensionless = {
        "S": _derived("S = m_slider / (rho A L)", lambda: m_slider / rhoAL, si,
                      ("m_slider", "rho", "A", "L"), zero_ok=m_slider == 0.0),
        "mu2": _derived("mu2 = mu_c omega_1t / (2 E)", lambda: mu_c * omega_1t / (2.0 * E), si,
                        ("mu_c", "E", "I", "rho", "A", "L"), zero_ok=mu_c == 0.0),
        "mu3": _derived("mu3 = mu_b pi^4 / (2 rho A L^3 omega_1t)",
                        lambda: mu_b * math.pi**4 / (2.0 * rho * A * L**3 * omega_1t), si,
                        ("mu_b", "rho", "A", "L", "E", "I"), zero_ok=mu_b == 0.0),
        "mu4": _derived("mu4 = mu_s / (2 rho A L omega_1t)",
                        lambda: mu_s / (2.0 * rhoAL * omega_1t), si,
                        ("mu_s", "rho", "A", "L", "E", "I"), zero_ok=mu_s == 0.0),
    }
    xi = _derived("xi = r / L", lambda: r / L, si, ("r", "L"))
    # the dimensionless bounds named by the SI input that sets them
    if xi > XI_MAX:
        raise ParameterError("r", r, f"(0, {XI_MAX:g} L] = (0, {XI_MAX * L:.6g}]",
                             f"xi = r/L = {xi:.6g}: {DOMAIN_WHY['xi']}")
    if dimensionless["mu2"] > MU2_MAX:
        raise ParameterError("mu_c", mu_c, f"[0, {2.0 * E * MU2_MAX / omega_1t:.6g}] Pa s for this rod",
                             f"mu2 = mu_c omega_1t/(2 E) = {dimensionless['mu2']:.6g}: "
                             f"{DOMAIN_WHY['mu2']}")
    return rhoAL, omega_1t, xi, dimensionless


def _machine(offset: float, slider_force: SliderForce | None, L: float, r: float, unit: float,
             section: dict | None) -> dict:
    """The design's offset e/L and slider force in rod units, from the offset e [m] and the
    force [N] of a rod that has them (the exact rod; the distributed rod with ``section``,
    its eta and alpha2).  ``unit`` is the axial-force unit rho A L^2 omega_1t^2 [N]."""
    e = check_finite("offset", offset)
    if not abs(e) < L - r:
        raise ParameterError("offset", offset, f"(-{L - r:g}, {L - r:g}) m, i.e. |e| < L - r",
                             "with |e| + r >= L the crank cannot complete a turn")
    out = {"offset": e / L}
    if slider_force is None:
        return out
    if not isinstance(slider_force, SliderForce):
        raise ParameterError("slider_force", type(slider_force).__name__, "a SliderForce or None")
    # the rod's axial-force unit rho A L^2 omega_1t^2 = pi^4 E I / L^2; the exact
    # (inextensible, shear-rigid) rod buckles at the Euler load
    peak = slider_force.largest()[0]
    critical = unit * (1.0 / math.pi**2 if section is None else
                       _buckling_load(section["eta"], section["alpha2"]))
    if peak >= critical:
        raise ParameterError("slider_force", f"a largest force of {peak:.6g} N",
                             f"< {critical:.6g} N, the rod's static buckling load",
                             "the gas load alone buckles the rod")
    out["slider_force"] = slider_force.scaled(1.0 / unit)
    return out


def _refuse_machine(offset: float, slider_force: SliderForce | None) -> None:
    """A rod without a pin offset or slider force (the dissertation's forms) given one."""
    if slider_force is not None:
        raise ParameterError("slider_force", "a table", f"None unless model={DISTRIBUTED!r} or "
                             f"variant={EXACT!r}",
                             "a slider force is built in the exact and the distributed rod only")
    if check_finite("offset", offset) != 0.0:
        raise ParameterError("offset", offset, f"0 (the default) unless model={DISTRIBUTED!r} or "
                             f"variant={EXACT!r}",
                             "a piston-pin offset is built in the exact and the distributed rod only")


def _buckling_load(eta: float, alpha2: float) -> float:
    """The distributed rod's static buckling load under an end force, in units of
    rho A L^2 omega_1t^2: Engesser's load of the shear-flexible pinned rod,
    (1/pi^2) / (1 + pi^2 alpha2 eta^2) (the Euler load 1/pi^2 over 1 + F_E/(k' G A))."""
    return 1.0 / (math.pi**2 * (1.0 + math.pi**2 * alpha2 * eta**2))


def distributed_section(E: float, I: float, rho: float, G: float | None = None,  # noqa: E741
                         nu: float | None = None, shear_coefficient: float | None = None,
                         J: float | None = None) -> dict:
    """The resolved SI section of the distributed rod: G [Pa], nu, k' and J [kg m].

    The defaults of :meth:`Design.from_physical`: nu = E/(2 G) - 1 if G is given, else
    0.3 (steel); G = E/(2 (1 + nu)); k' the rectangle's 10 (1 + nu)/(12 + 11 nu);
    J = rho I (a uniform rod).

    Raises
    ------
    ParameterError
        G, nu, shear_coefficient or J out of range (G > 0, nu in (-1, 0.5],
        k' in (0, 1], J > 0), named.
    """
    if G is not None:
        G = check_positive("G", G)
        # G's range holds whether or not nu is given too (nu then only sets k')
        nu_G = E / (2.0 * G) - 1.0
        if not -1.0 < nu_G <= 0.5:
            raise ParameterError("G", G, "a shear modulus with E/(2 G) - 1 in (-1, 0.5]",
                                 f"it gives nu = {nu_G:.3g}")
    if nu is None:
        nu = E / (2.0 * G) - 1.0 if G is not None else 0.3
    else:
        nu = check_finite("nu", nu)
        if not -1.0 < nu <= 0.5:
            raise ParameterError("nu", nu, "(-1, 0.5]")
    if G is None:
        G = E / (2.0 * (1.0 + nu))
    k = 10.0 * (1.0 + nu) / (12.0 + 11.0 * nu) if shear_coefficient is None else \
        check_positive("shear_coefficient", shear_coefficient)
    if k > 1.0:
        raise ParameterError("shear_coefficient", shear_coefficient, "(0, 1]")
    J = rho * I if J is None else check_positive("J", J)
    return {"G": G, "nu": nu, "shear_coefficient": k, "J": J}


def _section(E: float, I: float, A: float, rho: float, L: float, G, nu, shear_coefficient, J,  # noqa: E741
             si: dict) -> tuple[dict, dict]:
    """The resolved section (:func:`distributed_section`) of the distributed rod from SI
    section data, and its eta, alpha2, alpha3 (see from_physical)."""
    sec = distributed_section(E, I, rho, G, nu, shear_coefficient, J)
    G, k, J = sec["G"], sec["shear_coefficient"], sec["J"]
    si = {**si, "G": G, "J": J}
    out = {"eta": _derived("eta = sqrt(I/A)/L", lambda: math.sqrt(I / A) / L, si, ("I", "A", "L")),
           "alpha2": _derived("alpha2 = E/(k' G)", lambda: E / (k * G), si, ("E", "G")),
           "alpha3": _derived("alpha3 = J/(rho I)", lambda: J / (rho * I), si, ("J", "rho", "I"))}
    # the dimensionless bounds named by the SI input that sets them
    if out["alpha2"] > continuum.ALPHA2_MAX:
        raise ParameterError("G", G, f"a shear modulus with alpha2 = E/(k' G) <= {continuum.ALPHA2_MAX:g} "
                             f"(G >= {E / (k * continuum.ALPHA2_MAX):.4g} Pa)",
                             f"it gives alpha2 = {out['alpha2']:.4g}: the rod is shear-soft")
    if out["alpha3"] > continuum.ALPHA3_MAX:
        raise ParameterError("J", J, f"a rotary inertia with alpha3 = J/(rho I) <= {continuum.ALPHA3_MAX:g} "
                             f"(J <= {continuum.ALPHA3_MAX * rho * I:.4g} kg m)",
                             f"it gives alpha3 = {out['alpha3']:.4g}")
    return sec, out


def _derived(what: str, compute, si: dict, inputs: tuple, zero_ok: bool = False) -> float:
    """A quantity derived from SI inputs, or a ParameterError naming the input to blame.

    Each input is finite and positive on its own, yet their products can
    overflow or underflow the floating-point range (``rho=1e-320``, or
    ``E=I=1e308``); the quantity then comes out as 0, inf or nan and a
    dimensionless field would be blamed for what is an SI input's fault.  The
    input named is the one farthest from 1 in order of magnitude among those
    the quantity depends on: the one that pushed the product out of range.
    """
    try:
        x = compute()
    except (ZeroDivisionError, OverflowError):
        x = math.nan
    if math.isfinite(x) and (x > 0.0 or (zero_ok and x == 0.0)):
        return x
    used = [k for k in inputs if si[k] > 0.0]
    worst = max(used, key=lambda k: abs(math.log10(si[k])))
    raise ParameterError(worst, si[worst], "an SI value whose derived quantities are finite floating-point "
                         "numbers (check the units)", f"{what} comes out as {x!r}")


def __getattr__(name: str) -> type:
    """``Scales``, the deprecated name of :class:`~cranksynth.rod.units.RodUnits`."""
    if name == "Scales":
        return deprecated_name(__name__, name, "cranksynth.rod.units.RodUnits", RodUnits)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
