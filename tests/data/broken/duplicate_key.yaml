# Broken on purpose: `execution` written twice.
name: duplicate_key
execution: {law: damping, beta: 4.0}
objective: {name: goal, type: attraction}
execution: {law: energized}
