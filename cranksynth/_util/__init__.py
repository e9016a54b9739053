"""Layer-0 utilities shared by the whole package: strict reading of input
tables (:mod:`.tables`), the one TOML loader (:mod:`.toml`), output
directories that never lose what cranksynth did not write (:mod:`.outdir`) and
one OpenBLAS thread around the small batched linear algebra (:mod:`.blas`).

Nothing here imports a numerical module.
"""
