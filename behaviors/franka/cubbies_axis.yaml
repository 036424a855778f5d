# yaml-language-server: $schema=../schemas/behavior.schema.json
# The cubby behaviour with the optional tool-axis pull of layer2_target_axis.yaml between layers 2 and 3.
name: franka_cubbies_axis
extends: cubbies.yaml
layers: [layer1_navigation.yaml, layer2_cubbies.yaml, layer2_target_axis.yaml, layer3_collision.yaml]
