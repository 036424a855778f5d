# Broken on purpose: a extends b extends a.
extends: circular_b.yaml
name: circular_a
