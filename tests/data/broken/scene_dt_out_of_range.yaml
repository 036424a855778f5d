# Broken on purpose: an integration step above the allowed 0.1 s, and an unknown integrator.
name: dt_out_of_range
system: {type: point, dim: 2}
duration: 5.0
integrator: {method: rk45, dt: 0.5}
problems:
  - {id: p0, start: [3.0, 0.0], target: [-3.0, 0.0]}
