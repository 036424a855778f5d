# Broken on purpose: a layer file that does not exist.
name: missing_layer_file
layers: [layers/no_such_layer.yaml]
objective: {name: goal, type: attraction}
execution: {law: damping, beta: 4.0}
