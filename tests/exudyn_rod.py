"""The slider crank in Exudyn (an outside, geometrically exact multibody code): test code only.

The connecting rod as ANCF cable elements (Exudyn's ``ObjectANCFCable2D``: exact planar
kinematics, axial strain |r'| - 1 and the material curvature), in the toolkit's units: L = 1,
rho A = 1, E I = 1/pi^4 (omega_1t = 1), E A = E I / eta^2, Kelvin-Voigt damping 2 mu2 on
curvature and strain.  The crank pin A is prescribed on its circle, A = xi (cos Omega t,
sin Omega t); the rod's end B is pinned to a point mass S that slides on the x axis.  The rod
starts straight with the rigid-body velocity field of t = 0 and is integrated (Exudyn's
implicit generalized-alpha) until the transient has decayed; what is returned is the last
period's distance of the material mid-point from the line through the two pins.

Needs ``exudyn`` (``pip install cranksynth[validation]``); importing this module without it
raises ImportError, which the slow test lets fail.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import exudyn as exu
import numpy as np
from exudyn.itemInterface import (
    MarkerNodeCoordinate,
    NodePoint2D,
    NodePoint2DSlope1,
    NodePointGround,
    ObjectANCFCable2D,
    ObjectConnectorCoordinate,
    ObjectMassPoint2D,
    SensorNode,
)


@dataclass(frozen=True)
class ExudynSteadyState:
    """The last period of an Exudyn run.

    Attributes
    ----------
    t : ndarray
        Times of the last period's steps.
    v : ndarray
        Distance of the material mid-point from the line A-B (over L, positive on the left
        of A -> B).
    change : float
        max |v| of the last period minus that of the period before, relative: what the
        transient still contributes.
    """

    t: np.ndarray
    v: np.ndarray
    change: float

    @property
    def amplitude(self) -> float:
        return float(np.max(np.abs(self.v)))

    def harmonic(self, k: int) -> float:
        """2 |c_k|, the amplitude of the k-th harmonic of v over the last period."""
        c = np.fft.rfft(self.v) / self.v.size
        return float(2.0 * abs(c[k]))


def steady_state(S: float, xi: float, mu2: float, omega: float, *, eta: float = 0.0025, elements: int = 8,
                 steps_per_period: int = 200, periods: int = 20) -> ExudynSteadyState:
    """Run the slider crank to (near) steady state and return its last period."""
    EI = 1.0 / math.pi**4
    EA = EI / eta**2
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    ground = mbs.AddNode(NodePointGround(referenceCoordinates=[0.0, 0.0, 0.0]))
    mg = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=ground, coordinate=0))
    phid0 = -xi * omega                          # the rod's angular velocity at t = 0
    nodes = []
    for i in range(elements + 1):
        x = i / elements
        nodes.append(mbs.AddNode(NodePoint2DSlope1(
            referenceCoordinates=[xi + x, 0.0, 1.0, 0.0],
            initialVelocities=[0.0, xi * omega + phid0 * x, 0.0, phid0])))
    for i in range(elements):
        mbs.AddObject(ObjectANCFCable2D(
            length=1.0 / elements, massPerLength=1.0, bendingStiffness=EI, axialStiffness=EA,
            bendingDamping=2 * mu2 * EI, axialDamping=2 * mu2 * EA, nodeNumbers=[nodes[i], nodes[i + 1]]))

    def coordinate(node, k):
        return mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=node, coordinate=k))

    # the crank pin: displacement from its reference (xi, 0) prescribed
    mbs.AddObject(ObjectConnectorCoordinate(
        markerNumbers=[mg, coordinate(nodes[0], 0)],
        offsetUserFunction=lambda mbs, t, item, offset: xi * math.cos(omega * t) - xi))
    mbs.AddObject(ObjectConnectorCoordinate(
        markerNumbers=[mg, coordinate(nodes[0], 1)],
        offsetUserFunction=lambda mbs, t, item, offset: xi * math.sin(omega * t)))
    # the slider: a point mass S on the x axis, its position the rod end's
    slider = mbs.AddNode(NodePoint2D(referenceCoordinates=[xi + 1.0, 0.0], initialVelocities=[0.0, 0.0]))
    mbs.AddObject(ObjectMassPoint2D(mass=max(S, 1e-12), nodeNumber=slider))
    mbs.AddObject(ObjectConnectorCoordinate(markerNumbers=[coordinate(slider, 0), coordinate(nodes[-1], 0)]))
    mbs.AddObject(ObjectConnectorCoordinate(markerNumbers=[mg, coordinate(slider, 1)]))
    mbs.AddObject(ObjectConnectorCoordinate(markerNumbers=[mg, coordinate(nodes[-1], 1)]))
    sensors = [mbs.AddSensor(SensorNode(nodeNumber=nodes[i], storeInternal=True,
                                        outputVariableType=exu.OutputVariableType.Position))
               for i in (0, elements // 2, elements)]
    mbs.Assemble()
    period = 2 * math.pi / omega
    steps = steps_per_period * periods
    sim = exu.SimulationSettings()
    sim.timeIntegration.numberOfSteps = steps
    sim.timeIntegration.endTime = period * periods
    sim.timeIntegration.verboseMode = 0
    sim.timeIntegration.newton.relativeTolerance = 1e-10
    sim.solution.file.write = False
    sim.solution.sensors.writePeriod = period / steps_per_period
    sim.show.computationTime = False
    sim.show.statistics = False
    if not mbs.SolveDynamic(sim):
        raise RuntimeError("Exudyn's time integration failed")
    A, M, B = (np.asarray(mbs.GetSensorStoredData(s)) for s in sensors)
    t = A[:, 0]
    ab = B[:, 1:3] - A[:, 1:3]
    am = M[:, 1:3] - A[:, 1:3]
    v = (ab[:, 0] * am[:, 1] - ab[:, 1] * am[:, 0]) / np.hypot(ab[:, 0], ab[:, 1])
    n = steps_per_period
    last, before = v[-n:], v[-2 * n:-n]
    change = (np.max(np.abs(last)) - np.max(np.abs(before))) / np.max(np.abs(last))
    return ExudynSteadyState(t=t[-n:], v=last, change=float(change))
