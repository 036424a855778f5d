# yaml-language-server: $schema=../behaviors/schemas/scene.schema.json
# Appendix A of the paper: 14 particles at rest right of a circular obstacle, attracted to a point on its left.
name: particles
description: 14 particles circumnavigate a unit circle to reach a target; 15 s, RK4 at 10 ms (App. A).
system: {type: point, dim: 2, radius: 0.01, mass: 1.0}
obstacles:
  - {type: circle, center: [0.0, 0.0], radius: 1.0}
duration: 15.0
integrator: {method: rk43, dt: 0.01}
tracking: {dt: 0.001, kp: 400.0, kd: 40.0}
success: {tolerance: 0.05, rest_speed: 0.05, clearance_range: 1.0}   # clearance measured up to 1 m
behavior: ../behaviors/particles/geometric_gated_vd2.yaml
# For `fabricctl tune`. The scene is mirror-symmetric (p_k is p_(13-k) mirrored in the x axis), so even/odd indices
# would hold out the training particles' mirror images; instead every other mirror pair is held out: the hold-out
# starts lie between the training starts.
splits:
  train: {description: 'mirror pairs (0,13) (2,11) (4,9) (6,7)', problems: [p00, p02, p04, p06, p07, p09, p11, p13]}
  holdout: {description: 'mirror pairs (1,12) (3,10) (5,8)', problems: [p01, p03, p05, p08, p10, p12]}
problems:
  - {id: p00, start: [3.0, -1.5000], target: [-3.0, 0.0]}
  - {id: p01, start: [3.0, -1.2692], target: [-3.0, 0.0]}
  - {id: p02, start: [3.0, -1.0385], target: [-3.0, 0.0]}
  - {id: p03, start: [3.0, -0.8077], target: [-3.0, 0.0]}
  - {id: p04, start: [3.0, -0.5769], target: [-3.0, 0.0]}
  - {id: p05, start: [3.0, -0.3462], target: [-3.0, 0.0]}
  - {id: p06, start: [3.0, -0.1154], target: [-3.0, 0.0]}
  - {id: p07, start: [3.0, 0.1154], target: [-3.0, 0.0]}
  - {id: p08, start: [3.0, 0.3462], target: [-3.0, 0.0]}
  - {id: p09, start: [3.0, 0.5769], target: [-3.0, 0.0]}
  - {id: p10, start: [3.0, 0.8077], target: [-3.0, 0.0]}
  - {id: p11, start: [3.0, 1.0385], target: [-3.0, 0.0]}
  - {id: p12, start: [3.0, 1.2692], target: [-3.0, 0.0]}
  - {id: p13, start: [3.0, 1.5000], target: [-3.0, 0.0]}
