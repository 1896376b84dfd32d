# Hostile samples for the identifier's sample admission (ebf_identifier/core/admission.py),
# as data, so the core test (tests/unit/test_hostile_inputs.py) and the node tests can share
# them. Scenario: spring_stiffness_step (n = 2, m = 1, dt = 0.02 s). Each case feeds the
# `before` samples (accepted), then `sample`, which must be rejected with `reason` (one of
# admission.REJECT_REASONS) and leave the identifier as it was: the `after` sample (default:
# the next good one) is accepted.
#   index: int; t_ns: int (ns) or "dt*k" (k samples of dt); x: list of n; u: list of m;
#   x_len / u_len: instead of x / u, a vector of that many zeros (floods of big messages).
good:
  - {index: 0, t_ns: "dt*0", x: [0.0, 0.0], u: [0.0]}
  - {index: 1, t_ns: "dt*1", x: [0.001, 0.0], u: [0.4]}
  - {index: 2, t_ns: "dt*2", x: [0.002, 0.001], u: [0.4]}
cases:
  - {id: nan-state, before: 2, sample: {index: 2, t_ns: "dt*2", x: [.nan, 0.0], u: [0.4]},
     reason: non_finite}
  - {id: inf-input, before: 2, sample: {index: 2, t_ns: "dt*2", x: [0.0, 0.0], u: [.inf]},
     reason: non_finite}
  - {id: x-too-long, before: 2, sample: {index: 2, t_ns: "dt*2", x: [0.0, 0.0, 0.0], u: [0.4]},
     reason: shape}
  - {id: u-empty, before: 2, sample: {index: 2, t_ns: "dt*2", x: [0.0, 0.0], u: []},
     reason: shape}
  - {id: megabyte-x, before: 2, sample: {index: 2, t_ns: "dt*2", x_len: 131072, u: [0.4]},
     reason: shape}
  - {id: stamp-repeats, before: 2, sample: {index: 2, t_ns: "dt*1", x: [0.0, 0.0], u: [0.4]},
     reason: stamp_not_increasing}
  - {id: stamp-backwards, before: 2, sample: {index: 2, t_ns: 0, x: [0.0, 0.0], u: [0.4]},
     reason: stamp_not_increasing}
  - {id: index-repeats, before: 2, sample: {index: 1, t_ns: "dt*2", x: [0.0, 0.0], u: [0.4]},
     reason: index_not_increasing}
  - {id: absurd-state, before: 2, sample: {index: 2, t_ns: "dt*2", x: [1.0e+300, 0.0], u: [0.4]},
     reason: envelope}
  - {id: absurd-input, before: 2, sample: {index: 2, t_ns: "dt*2", x: [0.0, 0.0], u: [-1.0e+7]},
     reason: envelope}
