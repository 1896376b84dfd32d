# EBF/STOL: transition to 120 ft/s; first rows of G and H vary (six elements).
# Thesis: sec. IV.C, Fig. 27-32, 30a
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
      name: ebf_transition_row1_six
      description: 'transition to 120 ft/s; first rows of G and H vary (six elements)'
      thesis: 'sec. IV.C, Fig. 27-32, 30a'
    plant:
      model: ebf_stol
      thrust_input: T
      pitch_sign: S
    program:
      kind: transition           # all three inputs linear from the reference to the target, then held
      # An equilibrium at V = 120 ft/s (gamma = -4 deg, q = 0, theta = 0.062579 rad): the thesis
      # does not publish its trim; this one is ebf_stol.transition_target(), a Newton trim for
      # u1, delta_e, theta with V = 120 ft/s, gamma = -4 deg, delta_f = 45 deg (docs/plants.md).
      target: [0.25288084, -11.33099914, 45.0]   # u1, delta_e deg, delta_f deg
      ramp_time: 50.0            # s
    simulation:
      dt: 0.01                   # s
      duration: 100.0            # s
      integrator: hamming
    identifier:
      # Hamming with step-size control, as the thesis's IBM SSP routine HPCG (sec. IV): on this
      # transition Table 2's gains give the adaptation loops eigenvalues -25 +- omega j 1/s,
      # omega from 72 to 96 rad/s in the row1 runs and up to 157 rad/s in the rows runs; they
      # need steps of 0.008 to 0.004 s, so fixed-step Hamming at dt = 0.01 s is unstable (it
      # diverges after 14-37 s). HPCG halves its sub-step where the predictor-corrector
      # difference exceeds the tolerance and keeps the output step 0.01 s. docs/scenarios.md.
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
      vary: [g11, g12, g14, h11, h12, h13]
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
