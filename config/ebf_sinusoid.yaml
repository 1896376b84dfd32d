# EBF/STOL: sinusoidal thrust (eq. 48); g11, g22, g32 vary.
# Thesis: sec. IV.B, Fig. 19-26
# EBF/STOL longitudinal model (appendix A; coefficient set: ebf_identifier/data/README.md),
# states (V ft/s, gamma rad, q rad/s, theta rad), inputs (u1 = T/(qbar_ref S), delta_e deg,
# delta_f deg), reference of eq. 46, 47. C = -50 I, P = 1000 I (sec. IV.A); Gamma, Lambda and
# their schedules are Table 2; Hamming's predictor-corrector at dt = 0.01 s for 100 s (sec. IV).
# G0, H0: the model's linearisation at the reference, which is Table 1 except the documented
# entries (docs/plants.md: the V column under the thrust convention T, and the sign of
# dqdot/dtheta, misprinted in Table 1).
/**:
  ros__parameters:
    scenario:
      name: ebf_sinusoid
      description: 'sinusoidal thrust (eq. 48); g11, g22, g32 vary'
      thesis: 'sec. IV.B, Fig. 19-26'
    plant:
      model: ebf_stol
      thrust_input: T
      pitch_sign: S
    program:
      kind: sinusoid             # eq. 48: C_T = 0.5399 + 0.1 sin(pi t / 10); delta_e, delta_f held
      input: 0
      amplitude: [0.1]
      period: 20.0               # s
    simulation:
      dt: 0.01                   # s
      duration: 100.0            # s
      integrator: hamming
    identifier:
      # HPCG (Hamming with IBM SSP's step control, the thesis's routine), not fixed-step
      # Hamming: at 0.01 s fixed-step Hamming puts the reported gamma error 5 % from its
      # converged value (the convergence study of docs/reproduction.md, issue 27).
      integrator: hpcg
      integrator_tolerance: 1.0e-8     # the convergence study (docs/reproduction.md)
      C: [-50.0, 0.0, 0.0, 0.0,  0.0, -50.0, 0.0, 0.0,  0.0, 0.0, -50.0, 0.0,  0.0, 0.0, 0.0, -50.0]
      P: [1000.0, 0.0, 0.0, 0.0,  0.0, 1000.0, 0.0, 0.0,  0.0, 0.0, 1000.0, 0.0,  0.0, 0.0, 0.0, 1000.0]
      # Table 2 (row-major 4 x 4 and 4 x 3); row 4 (thetadot = q) is exact and never varies.
      Gamma: [0.1, 10000.0, 0.0, 100.0,  0.0, 10000.0, 0.0, 0.0,  0.0, 1000.0, 0.0, 0.0,  0.0, 0.0, 0.0, 0.0]
      Lambda: [10.0, 10.0, 10.0,  0.0, 0.1, 0.0,  0.0, 0.0, 100.0,  0.0, 0.0, 0.0]
      G0: []                     # empty: the linearisation at the reference (Table 1)
      H0: []
      initial:
        names: []
        values: []
      vary: [g11, g22, g32]
      error_floor: [0.01, 0.0001, 0.0001, 0.0001]   # ft/s, rad, rad/s, rad
      # Table 2's schedules: a gain takes the value of the band that |perturbation| is in.
      schedules: [gamma_11, gamma_12, gamma_14, gamma_22, gamma_32, lambda_11, lambda_12, lambda_13, lambda_33]
      schedule:
        gamma_11: {key: x1, lower: [0.0, 5.0, 20.0, 50.0], values: [0.1, 0.01, 0.001, 0.0001]}
        gamma_12: {key: x2, lower: [0.0, 0.015, 0.045], values: [10000.0, 1000.0, 100.0]}
        gamma_14: {key: x4, lower: [0.0, 0.04], values: [100.0, 10.0]}
        gamma_22: {key: x2, lower: [0.0, 0.022, 0.045], values: [10000.0, 1000.0, 100.0]}
        gamma_32: {key: x2, lower: [0.0, 0.065], values: [1000.0, 100.0]}
        lambda_11: {key: u1, lower: [0.0, 0.8], values: [10.0, 1.0]}
        lambda_12: {key: u2, lower: [0.0, 0.45, 1.6], values: [10.0, 1.0, 0.1]}
        lambda_13: {key: u3, lower: [0.0, 0.6, 1.0], values: [10.0, 1.0, 0.1]}
        lambda_33: {key: u3, lower: [0.0, 0.2, 0.7], values: [100.0, 10.0, 1.0]}
