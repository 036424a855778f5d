# Broken on purpose: a list at the top level.
- name: goal
  type: attraction
