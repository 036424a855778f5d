"""fabricctl: declarative geometric fabrics (Xie, Van Wyk, Li et al.) compiled to transform trees and run in MuJoCo."""

import os

# Headless offscreen rendering unless the user chose a GL backend; must precede the first `import mujoco`.
os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"
