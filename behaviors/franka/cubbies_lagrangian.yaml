# yaml-language-server: $schema=../schemas/behavior.schema.json
# The cubby fabric with the same terms and constants as cubbies.yaml, as a Lagrangian fabric (Table I comparison).
extends: cubbies.yaml
name: franka_cubbies_lagrangian
fabric: lagrangian
