"""Exact distances of collision spheres to spheres, capsules and cylinders: the shapes' one implementation,
compiled (``numba``), read by the tree's ``SpheresToShapes`` and by the flat plan's solid block alike.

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
(:func:`receding`), and ``y ≥ ‖p − c‖ − ρ_s − r_k − margin``; a pair every term of whose bank vanishes by one
of these is skipped (:func:`vanishes`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from fabricctl.fabric.kernels import JIT, accumulate_pair, pull_sphere

SPHERE, CAPSULE, CYLINDER = 0, 1, 2
KINDS = {"sphere": SPHERE, "capsule": CAPSULE, "cylinder": CYLINDER}
SLACK = 1e-6  # added to a bounding radius (m): the broad phase's margin over rounding of the normal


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


@njit(**JIT)
def distance(kind, a, h, u, v, cl, nl):
    """``(δ, ẏ, J̇q̇)`` of one sphere centre in the shape's frame (``u``, ``v``, ``cl = RᵀJ̇_p q̇``); the local
    normal into ``nl``."""
    vv = v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
    if kind == SPHERE:
        r = math.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
        r = r if r > 1e-12 else 1e-12
        for j in range(3):
            nl[j] = u[j] / r
        delta = r - a
        xd = nl[0] * v[0] + nl[1] * v[1] + nl[2] * v[2]
        curv = (vv - xd * xd) / r
    elif kind == CAPSULE:
        wz = u[2] if u[2] < h else h
        wz = wz if wz > -h else -h
        d2 = u[2] - wz
        r = math.sqrt(u[0] * u[0] + u[1] * u[1] + d2 * d2)
        r = r if r > 1e-12 else 1e-12
        nl[0], nl[1], nl[2] = u[0] / r, u[1] / r, d2 / r
        delta = r - a
        xd = nl[0] * v[0] + nl[1] * v[1] + nl[2] * v[2]
        m = v[0] * v[0] + v[1] * v[1] + (v[2] * v[2] if abs(u[2]) >= h else 0.0)
        curv = (m - xd * xd) / r
    else:
        rho = math.sqrt(u[0] * u[0] + u[1] * u[1])
        if rho > 1e-12:
            e0, e1 = u[0] / rho, u[1] / rho
        else:
            e0, e1 = 1.0, 0.0
        tv = -e1 * v[0] + e0 * v[1]
        az = abs(u[2])
        sz = 1.0 if u[2] >= 0.0 else -1.0
        side = rho > a
        face = az > h
        if side and face:  # rim
            d0, d1, d2 = (rho - a) * e0, (rho - a) * e1, u[2] - sz * h
            r = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            nl[0], nl[1], nl[2] = d0 / r, d1 / r, d2 / r
            delta = r
            xd = nl[0] * v[0] + nl[1] * v[1] + nl[2] * v[2]
            curv = (vv - xd * xd - (a / rho) * tv * tv) / r
            return delta, xd, nl[0] * cl[0] + nl[1] * cl[1] + nl[2] * cl[2] + curv
        if not side and not face:  # inside: the nearer of side and face
            side = a - rho <= h - az
        if side:
            nl[0], nl[1], nl[2] = e0, e1, 0.0
            delta = rho - a
            curv = tv * tv / rho if rho > 1e-12 else 0.0
        else:
            nl[0], nl[1], nl[2] = 0.0, 0.0, sz
            delta = az - h
            curv = 0.0
        xd = nl[0] * v[0] + nl[1] * v[1] + nl[2] * v[2]
    return delta, xd, nl[0] * cl[0] + nl[1] * cl[1] + nl[2] * cl[2] + curv


@njit(**JIT)
def receding(p0, p1, p2, w0, w1, w2, c, rho):
    """Whether a sphere centre at ``p`` moving at ``ṗ = w`` recedes from every point of the ball ``(c, ρ)``:
    ``(p − c)·ṗ ≥ ρ‖ṗ‖`` (then ``ẏ = n·ṗ ≥ 0`` for every normal a shape inside the ball can have)."""
    s = (p0 - c[0]) * w0 + (p1 - c[1]) * w1 + (p2 - c[2]) * w2
    return s >= rho * math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)


@njit(**JIT)
def vanishes(p0, p1, p2, w0, w1, w2, c, rho, off, gated, reach):
    """Whether every term of the bank is exactly zero for a sphere (centre ``p``, velocity ``w``, ``off = r +
    margin``) against any shape inside the ball ``(c, ρ)``: gated terms while receding, terms of compact
    support beyond their reach."""
    rec = receding(p0, p1, p2, w0, w1, w2, c, rho)
    lb = math.sqrt((p0 - c[0]) ** 2 + (p1 - c[1]) ** 2 + (p2 - c[2]) ** 2) - rho - off
    for t in range(gated.shape[0]):
        if not ((gated[t] and rec) or lb >= reach[t]):
            return False
    return True


@njit(**JIT)
def _local(R, b, c, x0, x1, x2, out):
    for j in range(3):
        out[j] = R[b, 0, j] * (x0 - c[0]) + R[b, 1, j] * (x1 - c[1]) + R[b, 2, j] * (x2 - c[2])


@njit(**JIT)
def pairs(P, V, C, kinds, cen, R, dims, off, y, xd, Jd, n):
    """``y, ẏ, J̇q̇`` ``(S, K)`` and world normals ``n`` ``(3, S, K)`` of spheres ``P, V, C`` ``(K, 3)`` (the tree's
    map), ``off[k] = r_k + margin``."""
    u = np.zeros(3)
    v = np.zeros(3)
    cl = np.zeros(3)
    nl = np.zeros(3)
    zero = np.zeros(3)
    for s in range(kinds.shape[0]):
        for k in range(P.shape[0]):
            _local(R, s, cen[s], P[k, 0], P[k, 1], P[k, 2], u)
            _local(R, s, zero, V[k, 0], V[k, 1], V[k, 2], v)
            _local(R, s, zero, C[k, 0], C[k, 1], C[k, 2], cl)
            delta, yd, jd = distance(kinds[s], dims[s, 0], dims[s, 1], u, v, cl, nl)
            y[s, k] = delta - off[k]
            xd[s, k] = yd
            Jd[s, k] = jd
            for i in range(3):
                n[i, s, k] = R[s, i, 0] * nl[0] + R[s, i, 1] * nl[1] + R[s, i, 2] * nl[2]


@njit(**JIT)
def block(P, V, J, C, rows, kinds, cen, R, dims, rho, off, cull, gated, reach, terms, M, f):
    """Every sphere ``rows[k]`` of the frame batch against every primitive with the 1-D bank ``terms``,
    pulled back as the box kernel's; with ``cull`` the pairs that :func:`vanishes` are skipped."""
    K = rows.shape[0]
    n = J.shape[2]
    A = np.zeros((2, 3, 3))
    H = np.zeros((3, 3))
    AJ = np.zeros((3, n))
    u = np.zeros(3)
    v = np.zeros(3)
    cl = np.zeros(3)
    nl = np.zeros(3)
    nw = np.zeros(3)
    zero = np.zeros(3)
    for kk in range(K):
        k = rows[kk]
        A[:] = 0.0
        H[:] = 0.0
        p0, p1, p2 = P[k, 0], P[k, 1], P[k, 2]
        w0, w1, w2 = V[k, 0], V[k, 1], V[k, 2]
        hit = False
        for s in range(kinds.shape[0]):
            if cull and vanishes(p0, p1, p2, w0, w1, w2, cen[s], rho[s], off[kk], gated, reach):
                continue
            hit = True
            _local(R, s, cen[s], p0, p1, p2, u)
            _local(R, s, zero, w0, w1, w2, v)
            _local(R, s, zero, C[k, 0], C[k, 1], C[k, 2], cl)
            delta, xd, Jd = distance(kinds[s], dims[s, 0], dims[s, 1], u, v, cl, nl)
            for i in range(3):
                nw[i] = R[s, i, 0] * nl[0] + R[s, i, 1] * nl[1] + R[s, i, 2] * nl[2]
            accumulate_pair(terms, delta - off[kk], xd, Jd, nw, A, H)
        if hit:
            pull_sphere(J, k, terms, A, H, AJ, M, f)
