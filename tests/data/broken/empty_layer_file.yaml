# Broken on purpose: the layer file it names has no terms.
name: empty_layer_file
layers: [layers/empty.yaml]
objective: {name: goal, type: attraction}
execution: {law: damping, beta: 4.0}
