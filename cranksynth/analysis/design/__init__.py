"""Design optimization: objectives, constraints, problems, optimizers.

>>> import cranksynth as cs
>>> from cranksynth import design as dz
>>> prob = dz.DesignProblem(base=cs.Design(S=0.5, xi=0.01, mu2=0.02),
...     variables={"S": (0.0, 1.0), "mu2": (0.01, 0.05)},
...     objective=dz.instability_width(near=2.0),
...     constraints=[dz.superharmonic_limit(2, 0.5, max_amplitude=2e-4),
...                  dz.floquet_margin((0.3, 0.8), rho_max=0.98)])
"""

from cranksynth.analysis.certificates import (
    BandCertificate,
    RobustCertificate,
    RobustEstimate,
    band_certificate,
    robust_certificate,
)
from cranksynth.analysis.design.optimize import METHODS, OptimizationResult, OptimizationStatus, optimize
from cranksynth.analysis.design.pareto import ParetoFront, ParetoPoint, pareto
from cranksynth.analysis.design.problem import DesignProblem
from cranksynth.analysis.design.scp import SCPOptions
from cranksynth.analysis.design.terms import (
    AmplitudeLimit,
    DampingCost,
    FloquetMargin,
    InstabilityWidth,
    ObjectiveLimit,
    PeakAmplitude,
    SuperharmonicAmplitude,
    SuperharmonicLimit,
    Term,
    Weighted,
    amplitude_limit,
    damping_cost,
    floquet_margin,
    instability_width,
    objective_limit,
    peak_amplitude,
    superharmonic_amplitude,
    superharmonic_limit,
    weighted,
)
from cranksynth.core.lmi import (
    Certificate,
    CertificateOptions,
    CertificateStatus,
    Refutation,
    Verification,
    lyapunov_certificate,
    lyapunov_refutation,
    p_norm,
    verify_certificate,
)

__all__ = [
    "BandCertificate", "Certificate", "CertificateOptions", "CertificateStatus", "Refutation",
    "RobustCertificate",
    "RobustEstimate", "Verification", "band_certificate", "lyapunov_certificate",
    "lyapunov_refutation", "p_norm", "robust_certificate", "verify_certificate",
    "METHODS", "AmplitudeLimit", "DampingCost", "DesignProblem", "FloquetMargin",
    "InstabilityWidth", "ObjectiveLimit", "OptimizationResult", "OptimizationStatus", "ParetoFront",
    "ParetoPoint",
    "PeakAmplitude", "SCPOptions",
    "SuperharmonicAmplitude", "SuperharmonicLimit", "Term", "Weighted", "amplitude_limit",
    "damping_cost", "floquet_margin", "instability_width", "objective_limit", "optimize", "pareto",
    "peak_amplitude", "superharmonic_amplitude", "superharmonic_limit", "weighted",
]
