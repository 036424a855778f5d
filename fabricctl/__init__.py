"""fabricctl: declarative geometric fabrics (Xie, Van Wyk, Li et al.) compiled to transform trees and run in MuJoCo."""

from fabricctl._version import __version__

__all__ = ["__version__"]
