# yaml-language-server: $schema=../schemas/layer.schema.json
# An optional cubby heuristic (issue 21, not in the paper): the wrist point 0.15 m behind the tcp on the tool axis
# attracted to 0.15 m in front of the target along the cubby's normal, with the target cubby's column metric — a
# forcing pull that turns the tool onto the cubby's axis (both points meet their targets exactly when the tool is
# at the target pointing into the cubby). Constants a priori: `target_cubby`'s, b half the paper's 0.3 m depth.
# Measured (README § Where the method departs): on `robust_tune` (its tuning part) 826/836 against 827/836
# without, arrivals 23 % slower (median); so it is not in `cubbies.yaml`.
name: cubby_axis
terms:
  - name: target_axis
    type: cubby_attraction
    role: forcing
    params: {m_high: 2.0, m_low: 0.0, alpha_m: 20.0, r: 0.1, front_range: 0.1, k: 15.0, alpha_psi: 10.0, behind: 0.15}
