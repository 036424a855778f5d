# Broken on purpose (checked against scenes/planar_arm.yaml): `lnk2_b` is not a frame of the arm.
name: unknown_points
layers:
  - name: obstacle
    terms:
      - name: circle
        type: circle_repulsion
        params:
          points: [link1_a, lnk2_b]
objective: {name: goal, type: attraction, params: {frame: tcp}}
execution: {law: damping, beta: 4.0}
