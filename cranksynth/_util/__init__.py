"""Layer-0 utilities shared by the whole package: strict reading of input
tables (:mod:`.tables`), the one TOML loader and input-file reader
(:mod:`.toml`), output directories that never lose what cranksynth did not
write (:mod:`.outdir`), the keyword check of the public dataclasses
(:mod:`.fields`), one OpenBLAS thread around the small batched linear algebra
(:mod:`.blas`), the command's Ctrl-C outside ``main`` (:mod:`.interrupt`) and the
one serializer of results into JSON data (:mod:`.data`).

Nothing here imports a numerical module.
"""
