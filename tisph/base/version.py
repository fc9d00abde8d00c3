"""The package version, in a module of its own so that the modules the package imports
at start can read it without importing the package."""

__version__ = "0.1.0"
