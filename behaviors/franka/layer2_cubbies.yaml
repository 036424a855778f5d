# yaml-language-server: $schema=../schemas/layer.schema.json
# Layer 2 (Sec. IX-A2): cubby heuristics — extraction (front-plane and centre-line maps, Eq. 13 with the
# potential of Eq. 12), target-cubby attraction, way-point attraction 0.15 m ahead of the opening, and a bearing
# pull that turns the base joint toward the goal cubby around the front (issue 21).
name: cubbies
terms:
  - name: extraction
    type: cubby_extraction
    # Eq. 12 on s = y₁ + front_range + size (s ∈ [0, 0.4] inside a cubby): a4 = 0.5 puts the sigmoid's centre beyond
    # the opening, so ∂ψ ≈ a2·a3 ≈ 100 everywhere inside (a4 = 0 gave ≈ 1, too weak to turn the tool out).
    # switch_band 2 cm (issue 26; a priori, on no split): Eq. 13's steps at the front range and the column's edge
    # as C¹ ramps — a tool passing a neighbour's opening switched this metric (20) on and off in one step, q''
    # jumped by 30 rad/s² and the jerk-limited clock could not follow (4 stress problems over the rated
    # acceleration); 2 cm is crossed in ≥ 20 ms at the 1 m/s the tool reaches.
    params: {m_high: 20.0, m_low: 0.0, alpha_m: 20.0, r: 0.15, front_range: 0.1, a2: 10.0, a3: 10.0, a4: 0.5,
             switch_band: 0.02}
  # k 15 (was 2 and 5): the geodesics of an attraction geometry ẍ = −‖ẋ‖² k x̂ orbit the attractor at radius 1/k and
  # only turn into it from farther than 1/k (test_attraction_geodesics_orbit_at_radius_one_over_k). With k 2–5 the
  # tool circled the opening for 10 s at v_d ≥ 1; 1/15 ≈ 7 cm is inside the column where these terms act.
  - name: target_cubby
    type: cubby_attraction
    params: {m_high: 2.0, m_low: 0.0, alpha_m: 20.0, r: 0.1, front_range: 0.1, k: 15.0, alpha_psi: 10.0,
             switch_band: 0.02}  # the extraction's C¹ ramp at the front range
  - name: waypoint
    type: waypoint_attraction
    params: {ahead: 0.15, m_high: 2.0, m_low: 0.5, alpha_m: 2.0, switch_alpha: 20.0, r: 0.1, k: 15.0, alpha_psi: 10.0}
  - name: bearing
    type: goal_bearing
    # a forcing pull on joint 1 toward the goal cubby's bearing, flat within 1 rad of it: side cubbies sit beside
    # and behind the shoulder, so a crossing must turn the base joint around the front. Constants a priori, on no
    # split: k 10 rad/s² the order of joint 1's rated 15; w 1 rad wider than the 0.8 rad between a side cubby's
    # bearing and joint 1 in its IK configurations; α 10 (the force is below 5 % of k 0.3 rad inside the band).
    # Without it a left↔right crossing from a moved base pulls the tool straight across, over the robot's own
    # column, and stalls there with joint 2 and joint 6 at their limits.
    params: {joint: 0, lam: 1.0, k: 10.0, alpha: 10.0, width: 1.0}
