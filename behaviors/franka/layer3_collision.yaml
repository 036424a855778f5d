# yaml-language-server: $schema=../schemas/layer.schema.json
# Layer 3 (Sec. IX-A3): every collision sphere against every cubby wall, G_b = k_b/y², ψ = α_b/y⁸.
name: collision
terms:
  - name: walls
    type: box_collision
    # velocity gate s(ẏ) = [ẏ < 0] on the metric and the policy (paper Sec. VII-C / IX-A3): without it the
    # walls' k_b/y² mass stalls the tool short of deep targets and feeds null-space energy into divergence.
    # escape_k 1000 (a priori: 10 m/s² outward at 1 cm inside the margin, of the order of the rated accelerations):
    # a start whose spheres overlap the 1.5 cm margin first moves them out of it; the gated barrier alone only
    # stops approach, and the links' real geometry (up to 1.5 cm outside the spheres) then turned into walls the
    # spheres already overlapped (7 early contacts on the `robust` family, all gone with it; 4000 gave the same).
    # gate_band 0.1 (issue 26, a priori, on no split): the gate is C¹ on the approach cosine ẏ/v, full from 6°
    # off the tangent (terms/separable.py); the step switched the walls' metric where a sphere turned away and the
    # fabric's q̈ jumped (≈ 9 rad/s² at a cubby start, tests/test_jerk.py), which the jerk-limited clock cannot follow.
    params: {k_b: 0.005, alpha_b: 1.0e-15, power: 8, margin: 0.015, metric_gate: true, policy_gate: true,
             escape_k: 1000.0, gate_band: 0.1}
  - name: self
    type: self_collision
    # the robot file's self_collision_pairs (spheres on non-adjacent links, benchmarks/self_pairs.py). Constants
    # chosen a priori, on no split: the walls' own (shape, gains, margin and velocity gates), so a sphere sees
    # another link of the arm as it sees a wall.
    params: {k_b: 0.005, alpha_b: 1.0e-15, power: 8, margin: 0.015, metric_gate: true, policy_gate: true,
             gate_band: 0.1}
