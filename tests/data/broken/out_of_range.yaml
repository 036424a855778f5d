# Broken on purpose: a negative barrier gain.
name: out_of_range
layers:
  - name: obstacle
    terms:
      - name: circle
        type: circle_repulsion
        params: {k_b: -3.0}
execution: {law: damping, beta: 4.0}
