"""Plant models: spring (eq. 36) and EBF/STOL (appendix A) against the thesis's numbers."""

import math
import subprocess
import sys

import numpy as np
import pytest

from ebf_identifier.core.linearize import jacobians
from ebf_identifier.core.linearize import trim
from ebf_identifier.core.plants import PLANTS
from ebf_identifier.core.plants import EbfStolPlant
from ebf_identifier.core.plants import SpringPlant
from ebf_identifier.core.plants import make_plant
from ebf_identifier.core.plants import transition_target
from ebf_identifier.core.programs import make_program

# Table 1 of the thesis, copied from the shared reference thesis_tables.yaml (ebf_stol.table_1).
# State order (V, gamma, q, theta), input order (C_T, delta_e, delta_f).
TABLE_1_A = np.array([[-0.04990, -5.61796, 0.0, -26.53200],
                      [0.00089, -1.11252, 0.0, 1.11252],
                      [0.03169, 22.92350, -26.06740, 22.92350],
                      [0.0, 0.0, 1.0, 0.0]])
TABLE_1_B = np.array([[8.31729, -0.07941, -0.36385],
                      [0.18315, -0.00173, -0.00220],
                      [-5.28127, -0.93662, 0.51330],
                      [0.0, 0.0, 0.0]])
G = 32.14996  # ft/s^2, the coefficient set's g (Table 1's V row gives 32.150)
V_REF = 180.0

# The documented exceptions (docs/plants.md): the V column under thrust convention 'T'
# reproduces Table 1 to a few 1e-4 only, and A[q, theta] has the opposite sign.
V_COLUMN = {(0, 0), (1, 0), (2, 0)}
PITCH_SIGN = (2, 3)
EXACT_A = [(i, j) for i in range(4) for j in range(4)
           if (i, j) not in V_COLUMN and (i, j) != PITCH_SIGN and TABLE_1_A[i, j] != 0.0]
ZERO_A = [(i, j) for i in range(4) for j in range(4) if TABLE_1_A[i, j] == 0.0]
EXACT_B = [(i, j) for i in range(4) for j in range(3) if TABLE_1_B[i, j] != 0.0]
ZERO_B = [(i, j) for i in range(4) for j in range(3) if TABLE_1_B[i, j] == 0.0]
NAMES = ('V', 'gamma', 'q', 'theta')
INPUTS = ('u1', 'de', 'df')


def _id_a(ij):
    return f'A[{NAMES[ij[0]]},{NAMES[ij[1]]}]'


def _id_b(ij):
    return f'B[{NAMES[ij[0]]},{INPUTS[ij[1]]}]'


@pytest.fixture(scope='module')
def ebf():
    return EbfStolPlant()


@pytest.fixture(scope='module')
def ref_jacobians(ebf):
    return jacobians(ebf, ebf.x_ref, ebf.u_ref)


# ---------------------------------------------------------------------------- the core is ROS-free

def test_core_imports_numpy_only():
    code = ('import sys; import ebf_identifier.core.plants, ebf_identifier.core.linearize, '
            'ebf_identifier.core.programs; '
            'bad = [m for m in ("rclpy", "scipy", "yaml") if m in sys.modules]; '
            'print(",".join(bad)); sys.exit(1 if bad else 0)')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True)
    assert out.returncode == 0, f'core imported {out.stdout.strip()} {out.stderr}'


# ------------------------------------------------------------------------------------- spring

@pytest.mark.parametrize('eps1, eps2', [(0.0, 0.0), (0.2, 0.0), (0.0, 0.3), (0.2, 0.3)],
                         ids=['plain', 'damping', 'input', 'both'])
def test_spring_f_matches_eq36(eps1, eps2):
    rng = np.random.default_rng(36)
    plant = SpringPlant(eps1=eps1, eps2=eps2)
    xs = rng.uniform(-2.0, 2.0, size=(200, 2))
    us = rng.uniform(-1.0, 1.0, size=(200, 1))
    x1, x2, u = xs[:, 0], xs[:, 1], us[:, 0]
    # eq. 36 written out independently
    expected = np.stack([x2, -5 * (1 + eps1 * x1**2) * x2 - (1 + x1**2) * x1
                         + (1 + eps2 * x2**2) * u], axis=1)
    got = np.array([plant.f(0.0, x, uu) for x, uu in zip(xs, us)])
    np.testing.assert_allclose(got, expected, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(plant.f(0.0, xs, us), expected, rtol=1e-14, atol=1e-14)


@pytest.mark.parametrize('eps1, eps2', [(0.0, 0.0), (0.2, 0.0), (0.0, 0.3), (0.2, 0.3)],
                         ids=['plain', 'damping', 'input', 'both'])
def test_spring_exact_coefficients_reproduce_f(eps1, eps2):
    rng = np.random.default_rng(40)
    plant = SpringPlant(eps1=eps1, eps2=eps2)
    for _ in range(50):
        x = rng.uniform(-2.0, 2.0, size=2)
        u = rng.uniform(-1.0, 1.0, size=1)
        c = plant.exact_coefficients(x, u)
        xdot = plant.f(0.0, x, u)
        # x1dot = g11 x1 + g12 x2 + h11 u ; x2dot = g21 x1 + g22 x2 + h21 u   (eq. 40)
        assert abs(c['g11'] * x[0] + c['g12'] * x[1] + c['h11'] * u[0] - xdot[0]) < 1e-12
        assert abs(c['g21'] * x[0] + c['g22'] * x[1] + c['h21'] * u[0] - xdot[1]) < 1e-12
        assert c['g21'] == pytest.approx(-(1 + x[0]**2), rel=1e-15)


def test_spring_jacobians_at_reference_are_eq39():
    plant = SpringPlant(eps1=0.2, eps2=0.3)
    A, B = jacobians(plant, plant.x_ref, plant.u_ref)
    np.testing.assert_allclose(A, [[0.0, 1.0], [-1.0, -5.0]], atol=1e-14)
    np.testing.assert_allclose(B, [[0.0], [1.0]], atol=1e-14)


def test_spring_envelope():
    plant = SpringPlant()
    assert plant.check_envelope(plant.x_ref, plant.u_ref) is None
    assert plant.check_envelope([1e3, -1e3], [5.0]) is None
    reason = plant.check_envelope([np.nan, 0.0], [0.0])
    assert reason is not None and 'x1' in reason


@pytest.mark.parametrize('field, value', [('eps1', float('nan')), ('eps2', 'a'),
                                          ('eps1', True)], ids=['nan', 'str', 'bool'])
def test_spring_rejects_bad_parameters(field, value):
    with pytest.raises(ValueError, match=field):
        SpringPlant(**{field: value})


# ------------------------------------------------------------------------------- make_plant

@pytest.mark.parametrize('name, params, cls', [('spring', {'eps1': 0.2}, SpringPlant),
                                               ('ebf_stol', {'pitch_sign': 'U'}, EbfStolPlant)],
                         ids=['spring', 'ebf_stol'])
def test_make_plant_builds(name, params, cls):
    plant = make_plant(name, **params)
    assert isinstance(plant, cls) and plant.name == name and PLANTS[name] is cls
    assert plant.x_ref.shape == (plant.n,) and plant.u_ref.shape == (plant.m,)
    assert len(plant.state_units) == plant.n and len(plant.input_units) == plant.m
    assert all(isinstance(v, float) for v in plant.parameters().values())


@pytest.mark.parametrize('name, params, match', [
    ('pendulum', {}, r"'pendulum'.*spring, ebf_stol"),
    ('spring', {'eps3': 1.0}, r"'eps3'.*eps1, eps2"),
    ('ebf_stol', {'thrust': 'T'}, r"'thrust'.*thrust_input, pitch_sign, coefficients"),
    ('ebf_stol', {'thrust_input': 'X'}, r'thrust_input.*T.*CT'),
    ('ebf_stol', {'pitch_sign': 'X'}, r'pitch_sign'),
    ('ebf_stol', {'coefficients': '/nonexistent.json'}, r'coefficients'),
], ids=['unknown-plant', 'unknown-spring-param', 'unknown-ebf-param', 'bad-thrust-input',
        'bad-pitch-sign', 'missing-file'])
def test_make_plant_rejects(name, params, match):
    with pytest.raises(ValueError, match=match):
        make_plant(name, **params)


# ---------------------------------------------------------------------------- EBF/STOL: Table 1

def test_ebf_reference_is_equilibrium(ebf):
    xdot = ebf.f(0.0, ebf.x_ref, ebf.u_ref)
    assert np.all(np.abs(xdot) < 1e-9), xdot


def test_ebf_f_accepts_complex_and_batches(ebf):
    xdot = ebf.f(0.0, ebf.x_ref.astype(complex), ebf.u_ref.astype(complex))
    assert np.iscomplexobj(xdot) and np.all(np.abs(xdot) < 1e-9)
    xs = np.stack([ebf.x_ref, ebf.x_ref + [10.0, 0.01, 0.0, 0.02]])
    batch = ebf.f(0.0, xs, ebf.u_ref)
    np.testing.assert_array_equal(batch[1], ebf.f(0.0, xs[1], ebf.u_ref))


@pytest.mark.parametrize('ij', EXACT_A, ids=_id_a)
def test_ebf_A_matches_table_1(ref_jacobians, ij):
    A, _ = ref_jacobians
    assert A[ij] == pytest.approx(TABLE_1_A[ij], rel=1e-6)


@pytest.mark.parametrize('ij', EXACT_B, ids=_id_b)
def test_ebf_B_matches_table_1(ref_jacobians, ij):
    _, B = ref_jacobians
    assert B[ij] == pytest.approx(TABLE_1_B[ij], rel=1e-6)


@pytest.mark.parametrize('ij', ZERO_A, ids=_id_a)
def test_ebf_A_zeros_of_table_1(ref_jacobians, ij):
    A, _ = ref_jacobians
    assert abs(A[ij]) < 1e-9


@pytest.mark.parametrize('ij', ZERO_B, ids=_id_b)
def test_ebf_B_zeros_of_table_1(ref_jacobians, ij):
    _, B = ref_jacobians
    assert abs(B[ij]) < 1e-9


# Measured relative errors: A[V,V] -1.10e-4, A[q,V] -2.60e-4 (both well inside 5e-4);
# A[gamma,V] = 8.8587e-4 vs the printed 0.00089: -4.6e-3 relative, but Table 1 prints this
# entry to 1e-5 only, so the right check is the half-unit of its last digit, 5e-6 absolute
# (measured difference 4.1e-6).
@pytest.mark.parametrize('ij, rel, abs_', [((0, 0), 5e-4, 0.0), ((1, 0), 0.0, 5e-6),
                                           ((2, 0), 5e-4, 0.0)],
                         ids=['A[V,V]', 'A[gamma,V]', 'A[q,V]'])
def test_ebf_V_column_matches_table_1_to_its_print_precision(ref_jacobians, ij, rel, abs_):
    A, _ = ref_jacobians
    assert A[ij] == pytest.approx(TABLE_1_A[ij], rel=rel, abs=abs_)


def test_ebf_V_column_follows_from_constant_thrust(ref_jacobians):
    # Thrust convention 'T': A[:, V] = (2 g / V^2) e_gamma - (2 C_T / V) B[:, C_T]
    A, B = ref_jacobians
    expected = 2 * G / V_REF**2 * np.eye(4)[1] - 2 * 0.5399 / V_REF * B[:, 0]
    np.testing.assert_allclose(A[:, 0], expected, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize('pitch_sign, dtheta, dgamma', [('S', -22.9235, 22.9235),
                                                         ('U', 22.9235, -22.9235)],
                         ids=['S-stable', 'U-printed-theta'])
def test_ebf_pitch_sign_conventions(pitch_sign, dtheta, dgamma):
    plant = EbfStolPlant(pitch_sign=pitch_sign)
    A, B = jacobians(plant, plant.x_ref, plant.u_ref)
    assert A[2, 3] == pytest.approx(dtheta, rel=1e-6)
    assert A[2, 1] == pytest.approx(dgamma, rel=1e-6)
    # alpha = theta - gamma: the two always have opposite signs (Table 1 misprint)
    assert A[2, 3] == pytest.approx(-A[2, 1], rel=1e-12)
    # everything else is unchanged by the mirroring
    ref_A, ref_B = jacobians(EbfStolPlant(), plant.x_ref, plant.u_ref)
    mask = np.ones((4, 4), dtype=bool)
    mask[2, [1, 3]] = False
    np.testing.assert_allclose(A[mask], ref_A[mask], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(B, ref_B, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize('pitch_sign, stable', [('S', True), ('U', False)], ids=['S', 'U'])
def test_ebf_pitch_sign_stability_at_reference(pitch_sign, stable):
    plant = EbfStolPlant(pitch_sign=pitch_sign)
    A, _ = jacobians(plant, plant.x_ref, plant.u_ref)
    assert (np.max(np.linalg.eigvals(A).real) < 0.0) == stable


def test_ebf_CT_convention_V_column_cannot_match_table_1():
    plant = EbfStolPlant(thrust_input='CT')
    A, B = jacobians(plant, plant.x_ref, plant.u_ref)
    # C_T held while V changes: only the gravity term of gammadot depends on V
    np.testing.assert_allclose(A[:, 0], [0.0, 2 * G / V_REF**2, 0.0, 0.0], atol=1e-12)
    assert abs(A[0, 0] - TABLE_1_A[0, 0]) > 0.04
    assert abs(A[2, 0] - TABLE_1_A[2, 0]) > 0.03
    # the other columns are the same as with 'T'
    ref_A, ref_B = jacobians(EbfStolPlant(), plant.x_ref, plant.u_ref)
    np.testing.assert_allclose(A[:, 1:], ref_A[:, 1:], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(B, ref_B, rtol=1e-12, atol=1e-14)


def test_ebf_C_M_q_units_are_rad_per_s(ebf):
    # dqdot/dq = qbar S cbar C_M_q / I_y with q in rad/s equals Table 1's -26.0674
    p = ebf.parameters()
    qbar = 0.5 * p['rho'] * V_REF**2
    assert qbar * p['S'] * p['cbar'] * p['C_M_q'] / p['Iy'] == pytest.approx(-26.0674, rel=1e-6)


def test_ebf_exact_coefficients_are_local_jacobian(ebf, ref_jacobians):
    A, B = ref_jacobians
    c = ebf.exact_coefficients(ebf.x_ref, ebf.u_ref)
    assert len(c) == 16 + 12
    assert c['g11'] == A[0, 0] and c['g32'] == A[2, 1] and c['h33'] == B[2, 2]
    assert c['h11'] == pytest.approx(8.31729, rel=1e-6)


# ------------------------------------------------------------------------------- EBF envelope

def test_ebf_envelope_at_reference(ebf):
    assert ebf.check_envelope(ebf.x_ref, ebf.u_ref) is None


@pytest.mark.parametrize('dx, du, word', [
    ([0.0, 0.0, 0.0, 0.5], [0.0, 0.0, 0.0], 'alpha'),
    ([0.0, 0.4, 0.0, 0.0], [0.0, 0.0, 0.0], 'alpha'),
    ([-180.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0], 'V'),
    ([-200.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0], 'V'),
    ([0.0, 0.0, 0.0, 0.0], [2.0, 0.0, 0.0], 'C_T'),
    ([0.0, 0.0, 0.0, 0.0], [-0.4, 0.0, 0.0], 'C_T'),
    ([0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 15.0], 'delta_f'),
    ([0.0, 0.0, 0.0, 0.0], [0.0, 0.0, -25.0], 'delta_f'),
    ([0.0, np.nan, 0.0, 0.0], [0.0, 0.0, 0.0], 'gamma'),
    ([0.0, 0.0, 0.0, 0.0], [0.0, np.inf, 0.0], 'delta_e'),
], ids=['alpha-high', 'alpha-low', 'V-zero', 'V-negative', 'C_T-high', 'C_T-low',
        'delta_f-high', 'delta_f-low', 'nan', 'inf'])
def test_ebf_envelope_names_the_violation(ebf, dx, du, word):
    reason = ebf.check_envelope(ebf.x_ref + dx, ebf.u_ref + du)
    assert reason is not None and reason.startswith(word + ' '), reason
    assert '\n' not in reason


def test_ebf_envelope_C_T_follows_thrust_convention(ebf):
    # u1 = 0.5399 at 80 ft/s means C_T = 0.5399 (180/80)^2 = 2.73 under 'T', 0.54 under 'CT'
    x = np.array([80.0, 0.0, 0.0, -0.09848])
    assert 'C_T = 2.73' in ebf.check_envelope(x, ebf.u_ref)
    assert EbfStolPlant(thrust_input='CT').check_envelope(x, ebf.u_ref) is None


# ------------------------------------------------------------------------- EBF level trims

@pytest.fixture(scope='module', params=[100.0, 120.0, 150.0, 180.0, 200.0],
                ids=lambda v: f'V={v:g}')
def level_trim(request, ebf):
    # gamma = 0, delta_f = 50 deg and V fixed; theta, u1, delta_e (and q, forced to 0 by
    # thetadot = q) solved
    V = request.param
    x, u = trim(ebf, [V, 0.0, 0.0, -0.05], [0.54, -4.0, 50.0], free_states=['q', 'theta'],
                free_inputs=['u1', 'delta_e'])
    return V, x, u


def test_ebf_level_trim_is_equilibrium_in_envelope(ebf, level_trim):
    V, x, u = level_trim
    assert x[0] == V and x[1] == 0.0 and u[2] == 50.0 and abs(x[2]) < 1e-12
    assert np.all(np.abs(ebf.f(0.0, x, u)) < 1e-10)
    assert ebf.check_envelope(x, u) is None


def test_ebf_level_trim_is_stable(ebf, level_trim):
    _, x, u = level_trim
    A, _ = jacobians(ebf, x, u)
    # slowest measured: -1.5e-3 1/s (phugoid at 100 ft/s)
    assert np.max(np.linalg.eigvals(A).real) < -1e-3


def test_ebf_level_trim_at_reference_speed_recovers_reference(ebf):
    x, u = trim(ebf, [180.0, 0.0, 0.0, 0.0], [0.5, 0.0, 49.97], free_states=['q', 'theta'],
                free_inputs=['u1', 'delta_e'])
    np.testing.assert_allclose(x, ebf.x_ref, atol=1e-12)
    np.testing.assert_allclose(u, ebf.u_ref, atol=1e-9)


# --------------------------------------------------------------- EBF transition to 120 ft/s

def test_transition_target_values(ebf):
    # ebf_model_notes.md: theta = 0.06258 rad, delta_e = -11.331 deg, u1 = 0.2529 (C_T 0.5690)
    x, u = transition_target(ebf)
    assert x[0] == 120.0 and x[1] == pytest.approx(math.radians(-4.0), abs=1e-15)
    assert u[2] == 45.0 and abs(x[2]) < 1e-12
    assert x[3] == pytest.approx(0.06258, abs=5e-6)
    assert u[1] == pytest.approx(-11.331, abs=5e-4)
    assert u[0] == pytest.approx(0.2529, abs=5e-5)
    assert ebf.thrust_coefficient(x[0], u[0]) == pytest.approx(0.5690, abs=5e-5)
    assert np.all(np.abs(ebf.f(0.0, x, u)) < 1e-10)
    assert ebf.check_envelope(x, u) is None


def _rk4(plant, program, x0, dt, n_steps):
    """Classic RK4 of plant.f under program.u; returns (t, x) samples, shapes (N+1,), (N+1, n)."""
    ts = dt * np.arange(n_steps + 1)
    u_full = program.values(ts)
    u_half = program.values(ts[:-1] + dt / 2)
    xs = np.empty((n_steps + 1, x0.size))
    xs[0] = x = x0
    for k in range(n_steps):
        t = ts[k]
        k1 = plant.f(t, x, u_full[k])
        k2 = plant.f(t + dt / 2, x + dt / 2 * k1, u_half[k])
        k3 = plant.f(t + dt / 2, x + dt / 2 * k2, u_half[k])
        k4 = plant.f(t + dt, x + dt * k3, u_full[k + 1])
        xs[k + 1] = x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ts, xs


@pytest.fixture(scope='module')
def transition_run(ebf):
    x_eq, u_eq = transition_target(ebf)
    program = make_program('transition', u_ref=ebf.u_ref, u_target=u_eq, ramp_time=50.0)
    ts, xs = _rk4(ebf, program, ebf.x_ref, 0.01, 60000)
    return x_eq, ts, xs


def test_transition_settles_on_target(transition_run):
    # measured: |V - 120| = 4.1e-7 ft/s at 600 s; other states within 2e-9
    x_eq, ts, xs = transition_run
    assert ts[-1] == pytest.approx(600.0)
    assert abs(xs[-1, 0] - x_eq[0]) < 1e-5
    np.testing.assert_allclose(xs[-1, 1:], x_eq[1:], atol=1e-7)


def test_transition_keeps_V_above_117(transition_run):
    # measured minimum 117.85 ft/s during the transient (the brief's bound is 110 ft/s)
    _, _, xs = transition_run
    assert xs[:, 0].min() > 117.5


def test_transition_stays_in_envelope(transition_run, ebf):
    x_eq, ts, xs = transition_run
    _, u_eq = transition_target(ebf)
    program = make_program('transition', u_ref=ebf.u_ref, u_target=u_eq, ramp_time=50.0)
    us = program.values(ts)
    reasons = {ebf.check_envelope(x, u) for x, u in zip(xs[::50], us[::50])}
    assert reasons == {None}
