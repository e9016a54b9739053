"""Analyses of rod designs: design optimization, sweeps and tolerance studies,
stability certificates."""
