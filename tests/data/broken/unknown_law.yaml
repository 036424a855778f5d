# Broken on purpose: a misspelt execution law.
name: unknown_law
objective: {name: goal, type: attraction}
execution: {law: speedcontrol, v_d: 2.0}
