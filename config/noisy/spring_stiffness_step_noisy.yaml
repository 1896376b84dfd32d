# Noisy variant of spring_stiffness_step.yaml: the same experiment seen through realistic sensors.
# Nonlinear spring: stiffness nonlinearity only; g21 identifies -(1 + x1^2), step input.
# Thesis: sec. III.D, Fig. 2, 4, 6
# Nonlinear spring, eq. 36: x1dot = x2, x2dot = -5 (1 + eps1 x1^2) x2 - (1 + x1^2) x1 + (1 + eps2 x2^2) u
# Reference x = 0, u = 0 (eq. 37); linearisation A = [[0, 1], [-1, -5]], B = [[0], [1]] (eq. 39).
# C = -20 I and P = 100 I as in section III.C; RK4 at dt = 0.02 s for 50 s (section III.B).
# Gains: the thesis gives none for the spring, only the rule "Gdot of the same order as G"
# (section III.C). 100 for every varying element meets it: in the G0 = 0 step runs
# max|g21dot| = 2.6 1/s with |g21| ~ 1.1 and max|g22dot| = 8.1 1/s with |g22| ~ 5; ten times
# smaller gains leave Gdot an order below G (and g21 needs > 11 s to converge).
# See docs/scenarios.md.
/**:
  ros__parameters:
    scenario:
      name: spring_stiffness_step_noisy
      description: 'stiffness nonlinearity only; g21 identifies -(1 + x1^2); step input'
      thesis: 'sec. III.D, Fig. 2, 4, 6'
    plant:
      model: spring
      eps1: 0.0                  # damping nonlinearity
      eps2: 0.0                  # input nonlinearity
    program:
      kind: step
      amplitude: [0.4]           # u = 0.4 for t >= 0 (Fig. 1a)
    simulation:
      dt: 0.02                   # s
      duration: 50.0             # s
      integrator: rk4
    identifier:
      integrator: rk4
      C: [-20.0, 0.0, 0.0, -20.0]          # 1/s, row-major 2 x 2
      P: [100.0, 0.0, 0.0, 100.0]
      Gamma: [0.0, 0.0, 100.0, 100.0]      # only row 2 can vary (eq. 40)
      Lambda: [0.0, 100.0]
      G0: []                     # empty: the linearisation A at the reference (eq. 39)
      H0: []
      initial:
        names: []
        values: []
      vary: [g21]
      error_floor: [0.001, 0.001]
    sensors:                     # realistic sensors on the published samples (core.sensors)
      x_sigma: [0.002, 0.002]    # white noise, units of x1, x2 (about 1 % of the step response)
      u_sigma: [0.001]
      x_bias: [0.0005, 0.0]      # a constant bias of x1
      x_quantum: [0.0001, 0.0001]
      drop_rate: 0.02            # 2 % of the samples lost
      jitter: 0.001              # s, stamp jitter (dt = 0.02 s)
      seed: 1
