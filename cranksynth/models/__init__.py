"""Model factories beyond the single-mode ODE (distributed rod of chapters 2-3, ...)."""
