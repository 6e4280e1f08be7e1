"""The package's version, in one place (the package face and every written result read it)."""

__version__ = "0.1.0"
