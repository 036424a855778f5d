# Broken on purpose (checked against scenes/planar_arm.yaml): the arm has no frame `tcpp`.
name: unknown_frame
objective:
  name: goal
  type: attraction
  params: {frame: tcpp}
execution: {law: damping, beta: 4.0}
