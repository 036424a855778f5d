# Broken on purpose: b extends a extends b.
extends: circular_a.yaml
name: circular_b
