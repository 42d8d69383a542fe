"""The package version (one place: the package, provenance and the records read it)."""

__all__ = ["__version__"]

__version__ = "0.1.0"
