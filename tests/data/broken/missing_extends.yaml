# Broken on purpose: extends a file that does not exist.
extends: no_such_base.yaml
name: missing_extends
