"""Generic numerics: the model contract, collocation, Floquet, simulation, sensitivities,
continuation.  Nothing here imports the rod's physics or anything above it."""
