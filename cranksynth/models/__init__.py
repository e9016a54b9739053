"""Models: forced ODEs with named parameters (the contract of every solver).

* :class:`ForcedODE` -- a user's model from a Python function of CasADi
  symbols; ``model.at(**values)`` configures it (:class:`Configured`);
* :func:`rod` -- the flexible connecting rod; a :class:`cranksynth.Design`
  is its configured, validated form (``design.model``).

See docs/architecture.md for the contract and a worked example.
"""

from .base import MAX_STATES, Configured, ForcedODE, Model, check_system
from .rod import RodModel, rod

__all__ = ["MAX_STATES", "Configured", "ForcedODE", "Model", "RodModel", "check_system", "rod"]
