# yaml-language-server: $schema=../../../../behaviors/schemas/layer.schema.json
# Broken on purpose: a layer file without terms.
name: nothing
terms: []
