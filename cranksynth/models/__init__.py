"""Models of n states in the form ``rhs(t, x, p) -> x'`` (CasADi SX), for the n-state core."""
