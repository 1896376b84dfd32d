"""Results files: the trajectories of one run, for numpy (``.npz``) and pandas (``.csv``).

One format for every source -- a live run, a bag, the offline core -- so the report and the
user's own scripts read them alike. The keys derive from the estimate record
(:data:`ebf_identifier.core.estimate.FIELDS`): every field of it, N samples first, plus the
samples' states and inputs and the time in seconds.

``<name>.npz`` (``numpy.load``) holds:

========================  ============  =============================================
key                       shape         meaning (units of the plant's states/inputs)
========================  ============  =============================================
t                         (N,)          simulation time (s), from t_ns
x, u                      (N,n), (N,m)  state and input perturbations
x_abs, u_abs              (N,n), (N,m)  absolute state and input
*each record field*       (N, ...)      every field of
                                        :data:`~ebf_identifier.core.estimate.FIELDS`
                                        (index, t_ns, G, H, y, e, ...), its shape kind
                                        and unit as given there
scenario_yaml             ()            the scenario as a ROS 2 parameter file
source                    ()            'live', 'bag', 'offline-sampled', 'offline-joint'
========================  ============  =============================================

``<name>.csv`` (``pandas.read_csv``) has one row per sample and one column per scalar:
``t``, ``x1..``, ``u1..``, then every record field in order, a scalar as its name, an array
element by element with the message field as the stem (``y1``, ``g11``, ``gamma_gains11``).
"""

import pathlib

import numpy as np

from ebf_identifier.core.estimate import FIELDS
from ebf_identifier.io.paths import OutputGroup
from ebf_identifier.io.paths import atomic_write

__all__ = ['KEYS', 'csv_columns', 'from_history', 'load_results', 'save_csv', 'save_results']

#: The samples' part of a results file (not in the estimate record).
SAMPLE_KEYS = ('t', 'x', 'u', 'x_abs', 'u_abs')
#: Every key of a results file.
KEYS = SAMPLE_KEYS + tuple(spec.name for spec in FIELDS)


def from_history(history, x_ref=None, u_ref=None, *, x_abs=None, u_abs=None) -> dict:
    """Arrays of a core :class:`~ebf_identifier.core.estimate.History`, absolute values added.

    :param x_ref: reference state (n,): ``x_abs = x + x_ref`` (unless ``x_abs`` is given).
    :param u_ref: reference input (m,), likewise.
    :param x_abs: absolute states (N, n) as recorded; ``u_abs`` (N, m).
    """
    data = {k: np.asarray(getattr(history, k)) for k in KEYS if hasattr(history, k)}
    data['x_abs'] = np.asarray(x_abs) if x_abs is not None else data['x'] + np.asarray(x_ref)
    data['u_abs'] = np.asarray(u_abs) if u_abs is not None else data['u'] + np.asarray(u_ref)
    return data


def save_results(path, data: dict, scenario_yaml: str, source: str, *,
                 group: OutputGroup | None = None) -> pathlib.Path:
    """Write ``data`` (the :data:`KEYS`) as a compressed ``.npz``; refuses to overwrite.

    Written under a temporary name and put in place when complete
    (:func:`~ebf_identifier.io.paths.atomic_write`): a full disk leaves no partial file.

    :param group: Record the file in this group (removed again if the group fails).
    :raises FileExistsError: ``path`` exists; results are never overwritten.
    """
    path = pathlib.Path(path)
    missing = [k for k in KEYS if k not in data]
    if missing:
        raise KeyError(f'results: missing {missing}')
    with atomic_write(path, 'wb', group=group) as fh:
        np.savez_compressed(fh, **{k: np.asarray(data[k]) for k in KEYS},
                            scenario_yaml=np.array(scenario_yaml), source=np.array(source))
    return path


def load_results(path) -> tuple[dict, str, str]:
    """``(data, scenario_yaml, source)`` of a results file, its shapes checked.

    :raises KeyError: a key of :data:`KEYS` is missing (e.g. a file of an older version).
    :raises ValueError: an array has the wrong shape or is not numeric (N samples first,
        ``x`` (N, n) and ``u`` (N, m) giving n and m, each field's shape as in
        :data:`~ebf_identifier.core.estimate.FIELDS`), or the file is not an ``.npz``.
    """
    z = np.load(path, allow_pickle=False)
    if not isinstance(z, np.lib.npyio.NpzFile):
        raise ValueError('a single array (.npy), not an .npz archive')
    with z:
        missing = [k for k in KEYS + ('scenario_yaml', 'source') if k not in z.files]
        if missing:
            raise KeyError(f'missing {len(missing)} key(s): {", ".join(missing[:6])}'
                           + (', ...' if len(missing) > 6 else ''))
        data = {k: z[k] for k in KEYS}
        text, source = z['scenario_yaml'], z['source']
    _check_shapes(data)
    for key, value in (('scenario_yaml', text), ('source', source)):
        if value.shape != () or value.dtype.kind != 'U':
            raise ValueError(f'{key}: expected a string, got {value.dtype} {value.shape}')
    return data, str(text), str(source)


def _check_shapes(data: dict) -> None:
    """Raise ValueError naming the first key whose array does not fit the others."""
    for key, value in data.items():
        if value.dtype.kind not in 'biuf':
            raise ValueError(f'{key}: expected numbers, got dtype {value.dtype}')
    x, u = data['x'], data['u']
    if x.ndim != 2 or u.ndim != 2 or x.shape[1] < 1:
        raise ValueError(f'x, u: expected (N, n) and (N, m), got {x.shape} and {u.shape}')
    (N, n), m = x.shape, u.shape[1]
    if N < 1:
        raise ValueError('no samples (N = 0)')
    want = {'t': (N,), 'x': (N, n), 'u': (N, m), 'x_abs': (N, n), 'u_abs': (N, m)}
    want.update({spec.name: (N,) + spec.dims(n, m) for spec in FIELDS})
    for key in KEYS:
        if data[key].shape != want[key]:
            raise ValueError(f'{key}: expected shape {want[key]} for N = {N}, n = {n}, '
                             f'm = {m}, got {data[key].shape}')


def _elements(stem: str, values: np.ndarray):
    """``(name, column)`` of every element of ``values`` (N, ...): stem + 1-based indices."""
    if values.ndim == 1:
        yield stem, values
        return
    for where in np.ndindex(values.shape[1:]):
        yield stem + ''.join(str(i + 1) for i in where), values[(slice(None),) + where]


def csv_columns(data: dict) -> list[tuple[str, np.ndarray]]:
    """The CSV's ``(name, column)`` pairs: t, x, u, then every record field."""
    cols = list(_elements('t', np.asarray(data['t'])))
    cols += _elements('x', np.asarray(data['x']))
    cols += _elements('u', np.asarray(data['u']))
    for spec in FIELDS:
        stem = spec.name if spec.shape == 'scalar' else spec.msg
        cols += _elements(stem, np.asarray(data[spec.name]))
    return cols


def save_csv(path, data: dict, *, group: OutputGroup | None = None) -> pathlib.Path:
    """Write the scalar columns of ``data`` as CSV (one row per sample); never overwrites.

    Written as :func:`save_results` is (temporary name, then put in place).
    """
    path = pathlib.Path(path)
    cols = csv_columns(data)
    table = np.column_stack([c for _, c in cols])
    with atomic_write(path, 'w', group=group) as fh:
        np.savetxt(fh, table, delimiter=',', header=','.join(n for n, _ in cols),
                   comments='', fmt='%.17g')
    return path
