"""Models: forced ODEs with named parameters (the contract of every solver).

* :class:`ForcedODE` -- a user's model from a Python function of CasADi
  symbols; ``model.at(**values)`` configures it (:class:`Configured`);
* :func:`rod` -- the flexible connecting rod; a :class:`cranksynth.Design`
  is its configured, validated form (``design.model``);
* :func:`distributed_rod` -- the chapter-2 distributed rod (axial, shear and
  rotary inertia; ``Design(..., eta=...)``).

A public module: the names are defined in :mod:`cranksynth.core.model` (the
contract) and :mod:`cranksynth.rod` (the rod's forms) and re-exported here.
See docs/architecture.md for the contract and a worked example.
"""

from cranksynth._util import aliases as _aliases
from cranksynth.core.model import MAX_STATES, Configured, ForcedODE, Model, check_system
from cranksynth.rod.distributed_model import DistributedRodModel, distributed_rod
from cranksynth.rod.reduced_model import RodModel, rod

__all__ = ["MAX_STATES", "Configured", "DistributedRodModel", "ForcedODE", "Model", "RodModel",
           "check_system", "distributed_rod", "rod"]

# cs.models.rod is the function rod, also after an import of the old module of that name
_aliases.adopt(__name__)


def __getattr__(name: str):
    """``cs.models.base`` and the other modules that were submodules here
    (deprecated: :mod:`cranksynth._util.aliases`)."""
    return _aliases.attribute(__name__, name)
