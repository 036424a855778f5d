# Broken on purpose (checked against scenes/particles.yaml): a point system has no frames.
name: frame_on_point
objective:
  name: goal
  type: attraction
  params: {frame: tcp}
execution: {law: damping, beta: 4.0}
