# Broken on purpose: a misspelt top-level key.
name: unknown_top_key
objectve: {name: goal, type: attraction}
execution: {law: damping, beta: 4.0}
