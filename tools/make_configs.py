"""Write config/*.yaml: one scenario file per thesis experiment (run once; the YAML is the source)."""
import pathlib
out = pathlib.Path(__file__).resolve().parents[1] / 'config'
SPRING = '''# {title}
# Thesis: {thesis}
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
      name: {name}
      description: '{description}'
      thesis: '{thesis}'
    plant:
      model: spring
      eps1: {eps1}                  # damping nonlinearity
      eps2: {eps2}                  # input nonlinearity
    program:
{program}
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
        names: [{init_names}]
        values: [{init_values}]
      vary: [{vary}]
      error_floor: [0.001, 0.001]
'''
STEP = '''      kind: step
      amplitude: [0.4]           # u = 0.4 for t >= 0 (Fig. 1a)'''
RAMP = '''      kind: ramp
      amplitude: [0.4]           # u = 0.4 t / 10 for t < 10 s, then 0.4 (Fig. 1b)
      ramp_time: 10.0'''
cases = [
    ('stiffness', 0.0, 0.0, 'g21', '', '', 'stiffness nonlinearity only; g21 identifies -(1 + x1^2)',
     {'step': 'sec. III.D, Fig. 2, 4, 6', 'ramp': 'sec. III.D, Fig. 3, 4, 8'}),
    ('stiffness_damping', 0.2, 0.0, 'g21, g22', '', '', 'stiffness and damping nonlinearities; g21, g22 vary',
     {'step': 'sec. III.D, Fig. 9, 10', 'ramp': 'sec. III.D, Fig. 11, 12'}),
    ('stiffness_input', 0.0, 0.3, 'g21, h21', '', '', 'stiffness and input nonlinearities; g21, h21 vary (non-unique, eq. 44)',
     {'step': 'sec. III.D, Fig. 15, 16', 'ramp': 'sec. III.D, Fig. 17, 18'}),
    ('stiffness_G0_zero', 0.0, 0.0, 'g21, g22', 'g21, g22', '0.0, 0.0', 'stiffness nonlinearity, g21 and g22 start at 0',
     {'step': 'sec. III.D, Fig. 5, 7', 'ramp': 'sec. III.B (run with the step only in the thesis)'}),
    ('stiffness_damping_G0_zero', 0.2, 0.0, 'g21, g22', 'g21, g22', '0.0, 0.0', 'stiffness and damping nonlinearities, g21 and g22 start at 0',
     {'step': 'sec. III.D, Fig. 13, 14', 'ramp': 'sec. III.B (run with the step only in the thesis)'}),
]
for case, e1, e2, vary, inames, ivals, desc, thesis in cases:
    for prog, text in (('step', STEP), ('ramp', RAMP)):
        name = f'spring_{case}_{prog}'
        (out / f'{name}.yaml').write_text(SPRING.format(
            title=f'Nonlinear spring: {desc}, {prog} input.', thesis=thesis[prog], name=name,
            description=f'{desc}; {prog} input', eps1=e1, eps2=e2, program=text,
            init_names=inames, init_values=ivals, vary=vary))

EBF = '''# {title}
# Thesis: {thesis}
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
      name: {name}
      description: '{description}'
      thesis: '{thesis}'
    plant:
      model: ebf_stol
      thrust_input: T
      pitch_sign: S
    program:
{program}
    simulation:
      dt: 0.01                   # s
      duration: 100.0            # s
      integrator: hamming
    identifier:
{identifier_integrator}
      C: [-50.0, 0.0, 0.0, 0.0,  0.0, -50.0, 0.0, 0.0,  0.0, 0.0, -50.0, 0.0,  0.0, 0.0, 0.0, -50.0]
      P: [1000.0, 0.0, 0.0, 0.0,  0.0, 1000.0, 0.0, 0.0,  0.0, 0.0, 1000.0, 0.0,  0.0, 0.0, 0.0, 1000.0]
      # Table 2 (row-major 4 x 4 and 4 x 3); row 4 (thetadot = q) is exact and never varies.
      Gamma: [0.1, 10000.0, 0.0, 100.0,  0.0, 10000.0, 0.0, 0.0,  0.0, 1000.0, 0.0, 0.0,  0.0, 0.0, 0.0, 0.0]
      Lambda: [10.0, 10.0, 10.0,  0.0, 0.1, 0.0,  0.0, 0.0, 100.0,  0.0, 0.0, 0.0]
      G0: []                     # empty: the linearisation at the reference (Table 1)
      H0: []
      initial:
        names: [{init_names}]
        values: [{init_values}]
      vary: [{vary}]
      error_floor: [0.01, 0.0001, 0.0001, 0.0001]   # ft/s, rad, rad/s, rad
      # Table 2's schedules: a gain takes the value of the band that |perturbation| is in.
      schedules: [gamma_11, gamma_12, gamma_14, gamma_22, gamma_32, lambda_11, lambda_12, lambda_13, lambda_33]
      schedule:
        gamma_11: {{key: x1, lower: [0.0, 5.0, 20.0, 50.0], values: [0.1, 0.01, 0.001, 0.0001]}}
        gamma_12: {{key: x2, lower: [0.0, 0.015, 0.045], values: [10000.0, 1000.0, 100.0]}}
        gamma_14: {{key: x4, lower: [0.0, 0.04], values: [100.0, 10.0]}}
        gamma_22: {{key: x2, lower: [0.0, 0.022, 0.045], values: [10000.0, 1000.0, 100.0]}}
        gamma_32: {{key: x2, lower: [0.0, 0.065], values: [1000.0, 100.0]}}
        lambda_11: {{key: u1, lower: [0.0, 0.8], values: [10.0, 1.0]}}
        lambda_12: {{key: u2, lower: [0.0, 0.45, 1.6], values: [10.0, 1.0, 0.1]}}
        lambda_13: {{key: u3, lower: [0.0, 0.6, 1.0], values: [10.0, 1.0, 0.1]}}
        lambda_33: {{key: u3, lower: [0.0, 0.2, 0.7], values: [100.0, 10.0, 1.0]}}
'''
SIN = '''      kind: sinusoid             # eq. 48: C_T = 0.5399 + 0.1 sin(pi t / 10); delta_e, delta_f held
      input: 0
      amplitude: [0.1]
      period: 20.0               # s'''
TRANS = '''      kind: transition           # all three inputs linear from the reference to the target, then held
      # An equilibrium at V = 120 ft/s (gamma = -4 deg, q = 0, theta = 0.062579 rad): the thesis
      # does not publish its trim; this one is ebf_stol.transition_target(), a Newton trim for
      # u1, delta_e, theta with V = 120 ft/s, gamma = -4 deg, delta_f = 45 deg (docs/plants.md).
      target: [0.25288084, -11.33099914, 45.0]   # u1, delta_e deg, delta_f deg
      ramp_time: 50.0            # s'''
HAMMING = '      integrator: hamming'
HPCG_TRANSITION = """      # Hamming with step-size control, as the thesis's IBM SSP routine HPCG (sec. IV): on this
      # transition Table 2's gains give the adaptation loops eigenvalues -25 +- omega j 1/s,
      # omega from 72 to 96 rad/s in the row1 runs and up to 157 rad/s in the rows runs; they
      # need steps of 0.008 to 0.004 s, so fixed-step Hamming at dt = 0.01 s is unstable (it
      # diverges after 14-37 s). HPCG halves its sub-step where the predictor-corrector
      # difference exceeds the tolerance and keeps the output step 0.01 s. docs/scenarios.md.
      integrator: hpcg
      integrator_tolerance: 1.0e-6"""
ebf = [
    ('ebf_sinusoid', SIN, 'g11, g22, g32', '', '', 'sinusoidal thrust (eq. 48); g11, g22, g32 vary',
     'sec. IV.B, Fig. 19-26'),
    ('ebf_transition_row1_six', TRANS, 'g11, g12, g14, h11, h12, h13', '', '',
     'transition to 120 ft/s; first rows of G and H vary (six elements)', 'sec. IV.C, Fig. 27-32, 30a'),
    ('ebf_transition_row1_four', TRANS, 'g11, g14, h12, h13', '', '',
     'transition to 120 ft/s; four elements of the first rows vary (g12, h11 held)', 'sec. IV.C, Fig. 30b, 33, 34'),
    ('ebf_transition_row1_two', TRANS, 'g11, h12', '', '',
     'transition to 120 ft/s; g11 and h12 vary', 'sec. IV.C, Fig. 30c, 35a, 36a'),
    ('ebf_transition_rows', TRANS, 'g11, g22, g32, h12, h22, h33', '', '',
     'transition to 120 ft/s; one G and one H element per row vary', 'sec. IV.C, Fig. 35, 36, 39a-41a'),
    ('ebf_transition_rows_G0_zero', TRANS, 'g11, g22, g32, h12, h22, h33', 'g11, g22, g32', '0.0, 0.0, 0.0',
     'transition to 120 ft/s; one element per row vary, g11, g22, g32 start at 0', 'sec. IV.C, Fig. 37-42 (b)'),
]
for name, prog, vary, inames, ivals, desc, thesis in ebf:
    integ = HAMMING if prog is SIN else HPCG_TRANSITION
    (out / f'{name}.yaml').write_text(EBF.format(
        identifier_integrator=integ,
        title=f'EBF/STOL: {desc}.', thesis=thesis, name=name, description=desc, program=prog,
        init_names=inames, init_values=ivals, vary=vary))
