/**:
  ros__parameters:
    scenario:
      name: spring_stiffness_step
      description: 'stiffness nonlinearity only; g21 identifies -(1 + x1^2); step input'
      thesis: 'sec. III.D, Fig. 2, 4, 6'
    plant:
      model: spring
      eps1: 0.0                  # damping nonlinearity
      eps2: 0.0                  # input nonlinearity
    program:
      kind: step
      amplitude: [0.4]           # u = 0.4 for t >= 0 (Fig. 1a)
    simulation: [dt, duration]
    xsimulation:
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
