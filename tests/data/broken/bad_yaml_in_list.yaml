# Broken on purpose: an unclosed flow sequence inside the second term of the first layer.
name: bad_yaml_in_list
layers:
  - name: obstacle
    terms:
      - name: one
        type: circle_repulsion
      - name: two
        type: circle_repulsion
        params: {k_b: 3, points: [a, b}
execution: {law: damping, beta: 4.0}
