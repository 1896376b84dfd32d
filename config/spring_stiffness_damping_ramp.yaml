# Nonlinear spring: stiffness and damping nonlinearities; g21, g22 vary, ramp input.
# Thesis: sec. III.D, Fig. 11, 12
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
      name: spring_stiffness_damping_ramp
      description: 'stiffness and damping nonlinearities; g21, g22 vary; ramp input'
      thesis: 'sec. III.D, Fig. 11, 12'
    plant:
      model: spring
      eps1: 0.2                  # damping nonlinearity
      eps2: 0.0                  # input nonlinearity
    program:
      kind: ramp
      amplitude: [0.4]           # u = 0.4 t / 10 for t < 10 s, then 0.4 (Fig. 1b)
      ramp_time: 10.0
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
      vary: [g21, g22]
      error_floor: [0.001, 0.001]
