# yaml-language-server: $schema=../schemas/behavior.schema.json
# The generic Panda behaviour with the planner-guided way-point layer (issue 24, item 4): reported separately.
extends: generic.yaml
name: franka_generic_planned
layers: [layer1_navigation.yaml, layer_approach.yaml, layer_pose.yaml, layer3_collision.yaml, layer_planner.yaml]
