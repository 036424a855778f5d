"""Exact distances of collision spheres to spheres, capsules and cylinders: the shapes' one implementation,
compiled, read by the tree's ``SpheresToShapes`` and by the flat plan's shape block alike. The encoding is
here; the kernels (``prim_*``) are in ``fabric/kernels.py`` with the pair accumulation they call (numba's
on-disk cache tracks a kernel's own source file only, so kernels that call each other share one file).

In the shape's frame (centre ``c``, rotation ``R``): ``u = Rᵀ(p − c)``, ``v = Rᵀṗ``. With ``w(u)`` the closest
point of the shape (of its surface from inside), ``d = u − w``: the signed distance ``δ = ±‖d‖`` (``−`` inside),
the normal ``n = ∇δ`` (from the shape to the sphere), ``y = δ − r_k − margin``, ``ẏ = n·v`` and
``J̇q̇ = nᵀRᵀ J̇_p q̇ + vᵀ(∂n/∂u)v`` with the distance's Hessian ``∂n/∂u = (I − n nᵀ)(I − ∂w/∂u)/‖d‖``:

- sphere (radius ``a``): ``w = a u/‖u‖``; ``vᵀ(∂n/∂u)v = (‖v‖² − (n·v)²)/‖u‖``;
- capsule (radius ``a``, segment ``±h`` on z): ``w = (0, 0, clip(u_z, ±h)) + a n``; on the side the closest
  segment point slides with ``u_z``: ``(v_x² + v_y² + [|u_z| ≥ h] v_z² − (n·v)²)/‖d − a n‖``;
- cylinder (radius ``a``, faces ``±h``), with ``ρ = ‖u_xy‖``, ``e = u_xy/ρ``, ``t = e_z × e``: side
  ``δ = ρ − a``, ``n = e``, ``(t·v)²/ρ``; face ``δ = |u_z| − h``, ``n = ±e_z``, ``0``; rim (``ρ > a``,
  ``|u_z| > h``, ``w = a e ± h e_z`` sliding along ``t`` by ``a/ρ``) ``(‖v‖² − (n·v)² − (a/ρ)(t·v)²)/‖d‖``;
  inside, the nearer of side and face.

The broad phase (exact: no pair with a nonzero contribution is skipped). A term of a 1-D bank contributes exactly
zero where its metric vanishes: for a metric-gated geometric term while the sphere recedes (``ẏ ≥ 0``), for a
metric of compact support (``Elementwise.reach``) where ``y ≥ reach``. With ``ρ_s`` the radius of a ball about
``c`` holding the shape, ``(p − c)·ṗ ≥ ρ_s ‖ṗ‖`` guarantees ``ẏ ≥ 0`` for every normal the shape can have
(``kernels.prim_receding``), and ``y ≥ ‖p − c‖ − ρ_s − r_k − margin``; a pair every term of whose bank vanishes by one
of these is skipped (``kernels.prim_vanishes``).
"""

from __future__ import annotations

import math

from fabricctl.fabric.codes import CAPSULE, CYLINDER, SLACK, SPHERE

__all__ = ["KINDS", "SLACK", "encode", "is_primitive"]
KINDS = {"sphere": SPHERE, "capsule": CAPSULE, "cylinder": CYLINDER}


def encode(shape) -> tuple[int, float, float, float]:
    """``(kind, a, h, ρ_s)`` of a primitive :class:`~fabricctl.geometry.Solid`: radius, half length and the
    radius of a ball about its centre holding it."""
    kind = KINDS[shape.kind]
    a = float(shape.radius)
    h = 0.0 if kind == SPHERE else 0.5 * float(shape.length)
    rho = a if kind == SPHERE else (a + h if kind == CAPSULE else math.hypot(a, h))
    return kind, a, h, rho + SLACK


def is_primitive(shape) -> bool:
    return getattr(shape, "kind", None) in KINDS


