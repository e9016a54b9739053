"""Layer-0 utilities shared by the whole package: strict reading of input
tables (:mod:`.tables`), the one TOML loader (:mod:`.toml`) and output
directories that never lose what cranksynth did not write (:mod:`.outdir`).

Nothing here imports a numerical module.
"""
