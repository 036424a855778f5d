"""Task maps: value, Jacobian and curvature term ``J̇ẏ`` of ``x = φ(y)``."""
