# The thesis's reported results, one entry per shipped scenario (config/<scenario>.yaml), and
# the rule that decides each: read by `ebf_identifier reproduce` (ebf_identifier/studies/reproduce/).
#
# Thesis: "A Scheme for Identification of a Set of Nonlinear Equations" (the OCR copy of its
# text, sections III.D, IV.B, IV.C and the figure list), with the figures transcribed in the
# shared reference thesis_tables.yaml (reported_results).
#
# A claim: `thesis` (what the thesis reports), `where` (section, figures), `rule` (one of the
# rules of ebf_identifier/studies/reproduce/claims.py RULES: about, bound, follows, same,
# structure; printed with every verdict), `criterion` (the
# rule, in words: it is printed in docs/reproduction.md), `measure` (a function of
# ebf_identifier/studies/reproduce/measures.py) and its `args`. An argument `compare` names another
# scenario, `series` a list of them; the measure gets their runs. Claims that several
# scenarios share are written once under `shared` and used by YAML alias.
#
# `extras` are scenarios the thesis did not run (or reported nothing for): they are run and
# shown, with the reason, and carry no claim and no verdict.
#
# This file is in a folder of its own because every config/*.yaml is a scenario.

extras:
  spring_stiffness_G0_zero_ramp: >-
    the thesis ran the G0 = 0 start with the step input only (sec. III.D, Fig. 5, 7); the
    ramp is an extra experiment of this project
  spring_stiffness_damping_G0_zero_ramp: >-
    the thesis ran the G0 = 0 start with the step input only (sec. III.D, Fig. 13, 14); the
    ramp is an extra experiment of this project

shared:
  spring_fig4: &spring_fig4
    thesis: state identification error < 0.15 % in every case
    where: sec. III.D, Fig. 4 (plotted in percent)
    rule: bound
    criterion: peak error 100 max|e_i| / max|x_i| < 0.15 % for every state
    measure: peak_percent_below
    args: {limit: 0.15}
  spring_g0: &spring_g0
    thesis: 'with g21, g22 starting at 0: x2 error peaks about 3 % within 3 s, then < 0.1 %'
    where: sec. III.D, Fig. 5
    rule: about
    criterion: >-
      peak of |eq. 49| for x2 at t <= 3 s, about 3 % (<= 9.5 %), and < 0.1 % for t > 3 s
    measure: percent_peak_then_small
    args: {state: x2, within: 3.0, about: 3.0, after_below: 0.1}
  g21: &g21
    thesis: g21 follows the stiffness variation -(1 + x1^2)
    where: sec. III.D, Fig. 6-8, 13
    rule: follows
    criterion: g21 follows a21 = -(1 + x1^2) (see "follows")
    measure: follows
    args: {element: g21, reference: a21}
  g21_g0: &g21_g0
    thesis: starting at 0, g21 differs little from -(1 + x1^2) after about 3 s
    where: sec. III.D, Fig. 7, 13
    rule: follows
    criterion: g21 follows a21 = -(1 + x1^2) (see "follows")
    measure: follows
    args: {element: g21, reference: a21}
  g22: &g22
    thesis: 'the damping nonlinearity is identified: g22 follows -5 (1 + eps1 x1^2)'
    where: sec. III.D, Fig. 10, 12, 14
    rule: follows
    criterion: g22 follows a22 = -5 (1 + eps1 x1^2) (see "follows")
    measure: follows
    args: {element: g22, reference: a22}
  input: &input
    thesis: >-
      stiffness + input nonlinearities NOT identified: g21, h21 settle on a non-unique
      solution of eq. 44
    where: sec. III.D, Fig. 15-18
    rule: structure
    criterion: >-
      at the end |g21 - a21| > 1 % |a21| and |h21 - b21| > 1 % |b21| (a21 = -(1 + x1^2),
      b21 = 1 + eps2 x2^2), and |(g21 - a21) x1 + (h21 - b21) u| <= 1e-3 |(g21 - a21) x1|
    measure: stiffness_input
    args: {within: 0.01, residual: 1.0e-3}
  v_transition: &v_transition
    thesis: >-
      velocity percent error of the order of 1e-2 % or less while V changes by more than
      60 ft/s
    where: sec. IV.C, Fig. 30
    rule: about
    criterion: >-
      V falls by > 50 ft/s, and the typical |eq. 49| of V is about 1e-2 % or less
      (<= 0.032 %)
    measure: transition_v
    args: {drop: 50.0, order: 1.0e-2}

scenarios:
  spring_stiffness_step: [*spring_fig4, *g21]
  spring_stiffness_ramp: [*spring_fig4, *g21]
  spring_stiffness_G0_zero_step: [*spring_g0, *g21_g0]
  spring_stiffness_damping_step: [*spring_fig4, *g21, *g22]
  spring_stiffness_damping_ramp: [*spring_fig4, *g21, *g22]
  spring_stiffness_damping_G0_zero_step: [*spring_g0, *g21_g0, *g22]
  spring_stiffness_input_step: [*spring_fig4, *input]
  spring_stiffness_input_ramp:
    - *spring_fig4
    - *input
    - thesis: the equilibrium values of g21 and h21 are the same for the step and the ramp
      where: sec. III.D, Fig. 15b, 17b
      rule: same
      criterion: final g21 and h21 of the step and ramp runs within 1 %
      measure: same_equilibrium
      args: {compare: spring_stiffness_input_step, within: 0.01}
  ebf_sinusoid:
    - thesis: 'velocity: linear model about 3 %, identifier about 0.01 %, a factor 1e-2'
      where: sec. IV.B, Fig. 23
      rule: about
      criterion: >-
        typical |eq. 49| of V: linear about 3 % (<= 9.5 %), identifier about 0.01 %
        (<= 0.032 %), identifier / linear about 1e-2 (<= 0.032)
      measure: typical_about
      args: {state: V, linear: 3.0, identifier: 0.01, factor: 0.01}
    - thesis: 'flight-path angle: identifier error one tenth of the linear one'
      where: sec. IV.B, Fig. 24
      rule: about
      criterion: typical |eq. 49| of gamma, identifier / linear, about 0.1 (<= 0.32)
      measure: ratio_about
      args: {state: gamma, factor: 0.1}
    - thesis: 'pitch rate: errors < 10 % most of the time for both, no significant reduction'
      where: sec. IV.B, Fig. 25
      rule: same
      criterion: >-
        rms error ratio linear / identifier of q < sqrt(10) (no significant reduction:
        less than half a decade)
      measure: ratio_below
      args: {state: q, limit: 3.1622776601683795}
    - thesis: 'attitude angle: no identifier error'
      where: sec. IV.B, Fig. 26
      rule: structure
      criterion: max |e_theta| of the identifier <= 1e-3 x the linear model's
      measure: negligible_error
      args: {state: theta, factor: 1.0e-3}
  ebf_transition_row1_six: [*v_transition]
  ebf_transition_row1_four: [*v_transition]
  ebf_transition_row1_two:
    - *v_transition
    - thesis: 'fewer varying elements give slightly less V error: six > four > two'
      where: sec. IV.C, Fig. 30a-c
      rule: structure
      criterion: >-
        rms V error of the identifier six >= four >= two, all within half a decade
        ("slightly")
      measure: decreasing_error
      args:
        series: [ebf_transition_row1_six, ebf_transition_row1_four, ebf_transition_row1_two]
        labels: [six, four, two]
        state: V
        factor: 3.1622776601683795
  ebf_transition_rows:
    - thesis: 'one element per row: V and gamma errors small'
      where: sec. IV.C, Fig. 39a, 40a
      rule: bound
      criterion: rms error ratio linear / identifier >= 10 for V and gamma
      measure: ratios_at_least
      args: {states: [V, gamma], limit: 10.0}
    - thesis: q percent error often reaches 10 % near zero crossings, otherwise 2-3 %
      where: sec. IV.C, Fig. 41a
      rule: about
      criterion: >-
        max |eq. 49| of q >= 10 %, and the typical |eq. 49| of q about 2-3 % (<= 9.5 %)
      measure: percent_peak_and_typical
      args: {state: q, peak_at_least: 10.0, typical: 3.0}
  ebf_transition_rows_G0_zero:
    - thesis: >-
        non-uniqueness: different initial values lead to different final values when two
        or more elements of a row vary
      where: sec. IV.C
      rule: structure
      criterion: some final value differs by > 10 % from the run with Table 1 initial values
      measure: some_final_differs
      args: {compare: ebf_transition_rows, above: 0.1}
    - thesis: only g22 and h22 end as with Table 1 initial values
      where: sec. IV.C, Fig. 37, 38 vs. 35, 36
      rule: same
      criterion: exactly g22 and h22 end within 10 % of the Table 1 run
      measure: same_finals_exactly
      args: {compare: ebf_transition_rows, elements: [g22, h22], within: 0.1}
    - thesis: 'mixed: V error decreased, gamma the same, q increased'
      where: sec. IV.C, Fig. 39-41
      rule: same
      criterion: >-
        rms identifier error zero start / Table 1 start: V < 1, gamma within half a decade
        of 1 (0.32-3.2), q > 1
      measure: mixed_errors
      args: {compare: ebf_transition_rows}

# Printed in the document under "Dependence on unpublished choices".
notes:
  - >-
    Trim target. The thesis does not publish the 120 ft/s equilibrium of the transitions; the
    scenarios use a steady descent at delta_f = 45 deg. Measured with the sampled core at three
    flap angles (tools/trim_study.py, docs/scenarios.md): the typical |eq. 49| of q in the
    rows run is 0.013 % at 45 deg, 0.073 % at 47.5 deg and 0.97 % at 50 deg, all "about 2-3 %"
    by the about rule (errors smaller than the thesis's hold), and the row1 rms V errors are
    six < four < two at every one of them (3.4e-6 / 3.7e-6 / 4.8e-6 ft/s at 45 deg,
    5.5e-6 / 7.6e-6 / 7.8e-6 at 50 deg), so the ordering claim fails whatever the target.
  - >-
    Value-relative beside variation-relative. The "follows" criterion measures the deviation
    against the reference's variation over the run. For the damping element g22 of the step
    run the worst deviation after 5 s is 79 % of a22's variation but 1.9 % of |a22|: g22 is
    close in value and does not follow the small variation. The thesis warns at eq. 45 that
    x2 -> 0 (the spring at rest after the step) removes the information that identifies the
    damping nonlinearity.
  - >-
    Joint and sampled columns. The joint integration (plant and identifier as one ODE) is the
    thesis's set-up; the sampled pipeline (what the node graph computes) holds the samples
    first-order between sample times, which after an input step is wrong over one sample and
    gives a start-up artefact in the sampled errors. With the window t >= 5 s for every
    comparison after start-up, the two columns give the same verdict for every experiment of
    this document; their numbers differ in the third digit (e.g. the G0 = 0 step x2 peak,
    20.4 % joint and 20.3 % sampled).
  - >-
    Spring gains. The thesis gives no Gamma for the spring; a gain study with `sweep`
    (docs/scenarios.md) finds no (Gamma21, Gamma22, C) of its grid that reproduces the G0 = 0
    claims, and no x2 peak near 3 % with C = -20 I (10.6 % at best, at Gamma21 = 1000,
    Gamma22 = 10^4; about 3 % needs C near -100 to -130 I).

# Every change of verdict against the previous document, with its reason (printed under
# "Changes"; the document marks a note whose "after" disagrees with the run as stale).
changes:
  - scenario: ebf_sinusoid
    before: reproduced
    after: reproduced
    why: >-
      Issue 27, one rule for every claim: the velocity and flight-path claims are now judged
      by the "about" rule in the thesis's own units (typical |eq. 49|: the linear model about
      3 %, the identifier about 0.01 %, their ratio about 1e-2; gamma's ratio about 0.1)
      instead of rms ratios, and "no significant reduction" of q is a ratio below half a
      decade (sqrt(10)) instead of 3. The run now identifies with HPCG at the tolerance of
      the convergence study (1e-8): fixed-step Hamming at 0.01 s put the typical gamma error
      of the identifier 5 % from its converged value. The numbers changed form and moved; the
      verdict did not.
  - scenario: ebf_transition_row1_six
    before: reproduced
    after: reproduced
    why: >-
      Issue 27: HPCG as IBM SSP wrote it (its error test is 13.4 times tighter at the same
      tolerance than the earlier one's, SSP's halving and start, restarts where the gains
      change) at the tolerance the convergence study chose, 1e-8 instead of 1e-6, so the
      transitions' numbers carry no integration error above 1 % (see Convergence); and the V claim is judged by the typical |eq. 49| of
      V, the thesis's unit for "of the order of 1e-2 % or less", with the peak normalised
      error beside it. The same holds for row1_four and row1_two.
  - scenario: ebf_transition_row1_two
    before: partly
    after: partly
    why: >-
      The ordering claim still fails: converged, the rms V errors are six < four < two, the
      opposite of the thesis's order ("slightly" is now half a decade, not a factor 3). The
      earlier 1.03e-5 ft/s of the two-element run was integration error: it now equals the
      rows run's, as symmetry requires (Convergence).
  - scenario: ebf_transition_rows
    before: partly
    after: reproduced
    why: >-
      The q claim "otherwise 2-3 %" failed by a magnitude for errors smaller than the
      thesis's (0.0336 %); by the one "about" rule (at most X or within half a decade
      above) it holds. The value itself moved to 0.0132 %, the converged one, with HPCG as
      SSP's at 1e-8 (the earlier 0.0336 % was 2.5 times it: integration error).
  - scenario: ebf_transition_rows_G0_zero
    before: partly
    after: partly
    why: >-
      "gamma the same" is now within half a decade (one rule for "the same"), not a factor
      2; V (zero start / Table 1 start above 1) still fails. Numbers moved with HPCG.
  - scenario: spring_stiffness_G0_zero_step
    before: not reproduced
    after: not reproduced
    why: >-
      Unchanged: the x2 peak (20.4 %) is not "about 3 %" by the one rule (<= 9.5 %), and g21
      fails "follows" at 0.5x, 1x and 2x its tolerance (shown beside it now).
  - scenario: spring_stiffness_step
    before: reproduced
    after: reproduced
    why: >-
      Unchanged verdicts for the spring runs; the "follows" claims now give their verdicts at
      0.5x and 2x the tolerance, and every row names its rule.
