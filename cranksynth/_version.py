"""The package version (one place, importable without the package's numerics)."""

__version__ = "0.1.0"
