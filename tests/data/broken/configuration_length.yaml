# Broken on purpose (checked against scenes/planar_arm.yaml): 2 values for a 3-joint arm.
name: configuration_length
layers:
  - name: posture
    terms:
      - name: default
        type: default_configuration
        params: {configuration: [1.57, -1.57]}
objective: {name: goal, type: attraction, params: {frame: tcp}}
execution: {law: damping, beta: 4.0}
