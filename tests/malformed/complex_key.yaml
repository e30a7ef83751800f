# Malformed task file for tests/test_malformed.py: a key that is a sequence (YAML's `? [a, b]`), which no field can be.
# The line marked ERROR is where `gac validate` must report it.
# expect-field: phases[0].bounds
# expect-message: a key must be a name
name: complex_key
description: A cutting arc like VI.A, broken on purpose.
robot:
  model: lwr4
  tool:
    translation: [0.0, 0.0, 0.1265]
  q0_deg: [90, -45, 0, 90, 0, -45, -35]
constants:
  pc: [0.0, 0.5585, -0.0869]
  v1: [0.0, 0.0, 1.0]
  v2: [0.5736, -0.8192, 0.0]
  Q0: [-0.0001, 0.8870, -0.4618, 0.0]
phases:
  - name: cut
    sigma:
      names: [s]
      lower: [0.0]
      upper: [0.125]
      initial: [0.0]
    position:
      arc:
        center: pc
        radius: 0.2
        v1: v1
        v2: v2
        angle: "2*pi*s"
    orientation:
      great_circle:
        base: Q0
        axis: "-cross(v1, v2)"
        angle: "2*pi*s"
    bounds:
      rm: 0.01
      theta_m_deg: 5.0
      ? [rm, theta_m_deg]   # <-- ERROR
      : [0.02, 4.0]
    gains: {k: 0.5, D: 1.1, alpha: 0.05}
    operator: {goal: [0.125]}
