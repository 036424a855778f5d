"""The package version (a module of its own: the parts that record it import nothing above them)."""

__version__ = "0.1.0"
