"""fabricctl: declarative geometric fabrics (Xie, Van Wyk, Li et al.) compiled to transform trees and run in MuJoCo."""

__version__ = "0.1.0"
