"""Results files: the trajectories of one run, for numpy (``.npz``) and pandas (``.csv``).

One format for every source -- a live run (the orchestrator's monitor), a bag, the offline
core -- so the report and the user's own scripts read them alike.

``<name>.npz`` (``numpy.load``) holds, N samples first:

========================  ============  =============================================
key                       shape         meaning (units of the plant's states/inputs)
========================  ============  =============================================
index, t                  (N,)          sample index, simulation time (s)
x, u                      (N,n), (N,m)  state and input perturbations
x_abs, u_abs              (N,n), (N,m)  absolute state and input
y, e                      (N,n)         identifier state, e = y - x
x_linear, e_linear        (N,n)         linear model state, x_linear - x
percent_error(_linear)    (N,n)         eq. 49, percent (NaN where x_i = 0)
normalized_error(_linear) (N,n)         percent of the peak |x_i| so far
G, H                      (N,n,n/m)     estimated coefficients
gamma, lam                (N,n,n/m)     gains in force
lyapunov                  (N,)          e^T P e
scenario_yaml             ()            the scenario as a ROS 2 parameter file
source                    ()            'live', 'bag', 'offline-sampled', 'offline-joint'
========================  ============  =============================================

``<name>.csv`` (``pandas.read_csv``) has one row per sample and one column per scalar:
``t, index, x1.., u1.., y1.., e1.., x_linear1.., e_linear1.., g11.., h11.., lyapunov``.
"""

import pathlib

import numpy as np

__all__ = ['KEYS', 'from_history', 'load_results', 'save_csv', 'save_results']

KEYS = ('index', 't', 'x', 'u', 'x_abs', 'u_abs', 'y', 'e', 'x_linear', 'e_linear',
        'percent_error', 'percent_error_linear', 'normalized_error',
        'normalized_error_linear', 'G', 'H', 'gamma', 'lam', 'lyapunov')


def from_history(history, x_ref, u_ref) -> dict:
    """Arrays of a core :class:`~ebf_identifier.core.identifier.History`, absolute values added."""
    data = {k: np.asarray(getattr(history, k)) for k in KEYS if hasattr(history, k)}
    data['x_abs'] = data['x'] + np.asarray(x_ref)
    data['u_abs'] = data['u'] + np.asarray(u_ref)
    return data


def save_results(path, data: dict, scenario_yaml: str, source: str) -> pathlib.Path:
    """Write ``data`` (the :data:`KEYS`) as a compressed ``.npz``; refuses to overwrite."""
    path = pathlib.Path(path)
    if path.exists():
        raise FileExistsError(f'{path}: exists; results are never overwritten')
    missing = [k for k in KEYS if k not in data]
    if missing:
        raise KeyError(f'results: missing {missing}')
    with open(path, 'xb') as fh:
        np.savez_compressed(fh, **{k: np.asarray(data[k]) for k in KEYS},
                            scenario_yaml=np.array(scenario_yaml), source=np.array(source))
    return path


def load_results(path) -> tuple[dict, str, str]:
    """``(data, scenario_yaml, source)`` of a results file."""
    with np.load(path, allow_pickle=False) as z:
        data = {k: z[k] for k in KEYS}
        return data, str(z['scenario_yaml']), str(z['source'])


def save_csv(path, data: dict) -> pathlib.Path:
    """Write the scalar columns of ``data`` as CSV (one row per sample)."""
    path = pathlib.Path(path)
    n, m = data['x'].shape[1], data['u'].shape[1]
    cols, names = [data['t'], data['index']], ['t', 'index']
    for key, width in (('x', n), ('u', m), ('y', n), ('e', n), ('x_linear', n),
                       ('e_linear', n)):
        for i in range(width):
            cols.append(data[key][:, i])
            names.append(f'{key}{i + 1}')
    for key, letter, w in (('G', 'g', n), ('H', 'h', m)):
        for r in range(n):
            for c in range(w):
                cols.append(data[key][:, r, c])
                names.append(f'{letter}{r + 1}{c + 1}')
    cols.append(data['lyapunov'])
    names.append('lyapunov')
    table = np.column_stack(cols)
    with open(path, 'x') as fh:
        np.savetxt(fh, table, delimiter=',', header=','.join(names), comments='',
                   fmt='%.17g')
    return path
