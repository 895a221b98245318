"""pyrad's version (the package's own modules read it here, not from the package facade)."""

__version__ = "0.1.0"
