"""The report's figures: the kinds the thesis shows, drawn with matplotlib's Agg backend.

Every figure has the same fixed size, :data:`SIZE_PX` (``FIGSIZE`` inches at ``DPI``), so it
reads at 100 % zoom and tests can check its pixel size. Each ``*_figure`` function takes the
run's arrays (the keys of :mod:`ebf_identifier.io.results`), the plant and the scenario name,
and returns a :class:`matplotlib.figure.Figure`; :func:`save` writes it as a palette PNG.

Kinds (thesis figure numbers for the spring / the EBF/STOL):

- :func:`controls_figure`: inputs vs. time (Fig. 1, 19, 27);
- :func:`states_figure`: absolute states vs. time, reference and linear model drawn
  (Fig. 2, 3, 20, 21, 28, 29);
- :func:`error_figure`: for one state, the identifier's and the linear model's error, as the
  percent error of eq. 49 and as the normalised error (Fig. 4, 5, 23-26, 30, 39-42);
- :func:`coefficients_figure`: each varying element of G and H beside its reference
  (Fig. 6-18, 22, 31-38);
- :func:`lyapunov_figure`: e^T P e vs. time (not in the thesis).
"""

import functools
import io
import math
import pathlib

import matplotlib
matplotlib.use('Agg')
from matplotlib.figure import Figure  # noqa: E402  (after the backend is chosen)
import numpy as np  # noqa: E402

from ebf_identifier.core.config import element_index  # noqa: E402
from ebf_identifier.io.paths import atomic_write  # noqa: E402

__all__ = ['BAND_COLORS', 'DPI', 'FIGSIZE', 'SIZE_PX', 'coefficients_figure', 'controls_figure',
           'element_unit', 'error_figure', 'lyapunov_figure', 'save', 'states_figure']

#: Figure size in inches and resolution: 900 x 500 pixels.
FIGSIZE = (9.0, 5.0)
DPI = 100
SIZE_PX = (int(FIGSIZE[0] * DPI), int(FIGSIZE[1] * DPI))

_STYLE = {'font.size': 9.0, 'axes.titlesize': 9.0, 'axes.labelsize': 9.0,
          'legend.fontsize': 8.0, 'xtick.labelsize': 8.0, 'ytick.labelsize': 8.0,
          'lines.linewidth': 1.2, 'axes.grid': True, 'grid.alpha': 0.3}
_PLANT, _ID, _LIN, _REF = 'black', 'tab:blue', 'tab:red', 'tab:gray'
_RATE = {'ft/s': 'ft/s^2', 'rad': 'rad/s', 'rad/s': 'rad/s^2', 'deg': 'deg/s', '-': '1/s'}


def _styled(draw):
    """Run a figure function under the house style (fonts are fixed when artists are made)."""
    @functools.wraps(draw)
    def wrapper(*args, **kwargs):
        with matplotlib.rc_context(_STYLE):
            return draw(*args, **kwargs)
    return wrapper


def _legend(ax, **kwargs) -> None:
    ax.legend(loc=kwargs.pop('loc', 'best'), framealpha=0.7, **kwargs)


def _figure(nrows: int, ncols: int, title: str, sharex: bool = True):
    fig = Figure(figsize=FIGSIZE, dpi=DPI, layout='constrained')
    axes = fig.subplots(nrows, ncols, sharex=sharex, squeeze=False)
    fig.suptitle(title, fontsize=10.0)
    for ax in axes.flat:
        ax.tick_params(labelsize=8.0)
        ax.grid(True, alpha=0.3)
    return fig, axes


def _label(name: str, unit: str) -> str:
    return f'{name} ({unit})' if unit and unit != '-' else f'{name} (-)'


def element_unit(name: str, plant) -> str:
    """Unit of a G or H element: (unit of xdot_i) / (unit of x_j or u_j)."""
    which, r, c = element_index(name, plant.n, plant.m)
    num = plant.state_units[r]
    den = plant.state_units[c] if which == 'G' else plant.input_units[c]
    if num == den:
        return '1/s'
    rate = _RATE.get(num, f'{num}/s')
    return rate if den == '-' else f'({rate})/{den}'


def _finish_time_axis(axes) -> None:
    for ax in axes[-1]:
        ax.set_xlabel('t (s)')


@_styled
def controls_figure(data: dict, plant, name: str) -> Figure:
    """Absolute inputs vs. time, the reference value dashed."""
    m = plant.m
    fig, axes = _figure(m, 1, f'{name}: controls vs. time')
    t = data['t']
    for j in range(m):
        ax = axes[j, 0]
        ax.plot(t, data['u_abs'][:, j], color=_PLANT, label=plant.input_names[j])
        ax.axhline(plant.u_ref[j], color=_REF, ls='--', lw=1.0, label='reference')
        ax.set_ylabel(_label(plant.input_names[j], plant.input_units[j]))
        _legend(ax)
    _finish_time_axis(axes)
    return fig


@_styled
def states_figure(data: dict, plant, name: str) -> Figure:
    """Absolute states vs. time: nonlinear plant, linear model, and the reference point."""
    n = plant.n
    ncols = 2 if n > 2 else 1
    nrows = math.ceil(n / ncols)
    fig, axes = _figure(nrows, ncols, f'{name}: states vs. time (nonlinear plant, linear '
                                      f'model, reference)')
    t = data['t']
    x_lin_abs = data['x_linear'] + np.asarray(plant.x_ref)
    for i in range(n):
        ax = axes.flat[i]
        ax.plot(t, data['x_abs'][:, i], color=_PLANT, label='plant')
        ax.plot(t, x_lin_abs[:, i], color=_LIN, ls='--', lw=1.0, label='linear model')
        ax.axhline(plant.x_ref[i], color=_REF, ls=':', lw=1.0, label='reference')
        ax.set_ylabel(_label(plant.state_names[i], plant.state_units[i]))
    _legend(axes.flat[0])
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    _finish_time_axis(axes)
    return fig


def _log_abs(ax, t, series: dict, what: str) -> None:
    """Plot |series| on a log axis; say so when a series is identically zero or undefined."""
    positive = []
    notes = []
    for label, (values, color) in series.items():
        mag = np.abs(np.asarray(values, float))
        ok = np.isfinite(mag) & (mag > 0)
        if not ok.any():
            notes.append(f'{label}: identically 0 or undefined')
            continue
        positive.append(mag[ok])
        ax.plot(t, np.where(ok, mag, np.nan), color=color, lw=1.0, label=label)
    ax.set_yscale('log')
    if positive:
        allv = np.concatenate(positive)
        lo, hi = np.percentile(allv, 0.5), allv.max()
        ax.set_ylim(max(lo / 3.0, hi * 1e-12), hi * 30.0)
        _legend(ax, loc='upper right', ncols=len(positive))
    if notes:
        ax.text(0.01, 0.03, '; '.join(notes), transform=ax.transAxes, fontsize=8.0,
                color='dimgray')
    ax.set_ylabel(what)


@_styled
def error_figure(data: dict, plant, name: str, i: int) -> Figure:
    """Errors of identifier and linear model in state ``i``: eq. 49 and normalised."""
    state = plant.state_names[i]
    fig, axes = _figure(2, 1, f'{name}: error in {state} ({plant.state_units[i]}), '
                              f'identifier y - x and linear model x_lin - x')
    t = data['t']
    _log_abs(axes[0, 0], t, {'identifier': (data['percent_error'][:, i], _ID),
                             'linear model': (data['percent_error_linear'][:, i], _LIN)},
             '|100 e / x| (%)')
    axes[0, 0].set_title('percent error of eq. 49 (undefined where x = 0: spikes at zero '
                         'crossings)', loc='left')
    _log_abs(axes[1, 0], t, {'identifier': (data['normalized_error'][:, i], _ID),
                             'linear model': (data['normalized_error_linear'][:, i], _LIN)},
             '|normalised error| (%)')
    axes[1, 0].set_title('normalised error: 100 e / (largest |x| so far), defined at zero '
                         'crossings', loc='left')
    _finish_time_axis(axes)
    return fig


#: Colours of the identifiability band: supported, unexcited, confounded
#: (:mod:`ebf_identifier.core.identifiability` status codes 0, 1, 2).
BAND_COLORS = ('tab:green', 'tab:red', 'tab:orange')


def _band(ax, t_reports: np.ndarray, status: np.ndarray, t_end: float) -> None:
    """The monitor's status of one element as coloured spans, one per run of reports."""
    edges = np.append(t_reports, max(t_end, t_reports[-1]))
    change = np.flatnonzero(np.diff(status)) + 1
    starts = np.concatenate(([0], change))
    stops = np.concatenate((change, [len(status)]))
    for code, color in enumerate(BAND_COLORS):
        spans = [(edges[a], edges[b] - edges[a]) for a, b in zip(starts, stops)
                 if status[a] == code]
        if spans:
            ax.broken_barh(spans, (0.0, 1.0), color=color)
    ax.set_ylim(0.0, 1.0)
    ax.set_yticks([])
    ax.grid(False)


@_styled
def coefficients_figure(data: dict, plant, name: str, names, sub: np.ndarray,
                        reference: np.ndarray, reference_kind: str, bands=None) -> Figure:
    """Each varying element vs. time beside its reference (on the samples ``sub``).

    :param bands: the identifiability monitor's reports, ``(t (R,), status (R, len(names)))``,
        drawn as a band under each plot (:data:`BAND_COLORS`); None: no band.
    """
    k = max(len(names), 1)
    ncols = min(3, k)
    nrows = math.ceil(k / ncols)
    fig, axes = _figure(nrows, ncols, f'{name}: varying elements of G and H vs. time')
    if bands is not None and names:
        fig.clear()
        fig.suptitle(f'{name}: varying elements of G and H vs. time\nband: identifiability '
                     f'(green supported, red unexcited, orange confounded)', fontsize=10.0)
        grid = fig.subplots(2 * nrows, ncols, squeeze=False, sharex=True,
                            gridspec_kw={'height_ratios': [8, 1] * nrows})
        axes = grid[0::2]
        for j in range(len(names)):
            _band(grid[1::2].flat[j], bands[0], bands[1][:, j], float(data['t'][-1]))
        for ax in grid[1::2].flat[len(names):]:
            ax.set_visible(False)
        for ax in axes.flat:
            ax.grid(True, alpha=0.3)
    ref_label = f'reference: {reference_kind.split(" along")[0]}'
    t = data['t']
    for j, el in enumerate(names):
        ax = axes.flat[j]
        which, r, c = element_index(el, plant.n, plant.m)
        series = (data['G'] if which == 'G' else data['H'])[:, r, c]
        ax.plot(t, series, color=_ID, label=f'{el} identifier')
        ax.plot(t[sub], reference[:, j], color=_PLANT, ls='--', lw=1.0, label=ref_label)
        ax.set_ylabel(f'{el} ({element_unit(el, plant)})')
        _legend(ax)
    if not names:
        axes.flat[0].text(0.5, 0.5, 'no varying element', ha='center',
                          transform=axes.flat[0].transAxes)
    for ax in axes.flat[len(names) or 1:]:
        ax.set_visible(False)
    # the time axis under the band when there is one
    for ax in (axes if bands is None or not names else grid[1::2]).flat:
        ax.xaxis.set_tick_params(labelbottom=True)
        ax.set_xlabel('t (s)')
    return fig


@_styled
def lyapunov_figure(data: dict, plant, name: str) -> Figure:
    """The computable part of the Lyapunov function, e^T P e, on a log axis."""
    fig, axes = _figure(1, 1, f'{name}: Lyapunov term e^T P e vs. time')
    units = ', '.join(f'{s} in {u}' for s, u in zip(plant.state_names, plant.state_units))
    _log_abs(axes[0, 0], data['t'], {'e^T P e': (data['lyapunov'], _ID)},
             'e^T P e (state units squared)')
    axes[0, 0].set_title(f'e = y - x ({units})', loc='left')
    _finish_time_axis(axes)
    return fig


def save(fig: Figure, path, colors: int = 96, *, group=None) -> pathlib.Path:
    """Write ``fig`` as a palette PNG of :data:`SIZE_PX`; refuses to overwrite ``path``.

    Written under a temporary name and put in place when complete
    (:func:`~ebf_identifier.io.paths.atomic_write`; ``group``: its
    :class:`~ebf_identifier.io.paths.OutputGroup`), so a full disk leaves no truncated PNG.
    """
    from PIL import Image
    path = pathlib.Path(path)
    buf = io.BytesIO()
    fig.savefig(buf, format='png', dpi=DPI)
    buf.seek(0)
    with Image.open(buf) as im:
        small = im.convert('RGB').quantize(colors=colors, method=Image.Quantize.MEDIANCUT)
        with atomic_write(path, 'wb', group=group) as fh:
            small.save(fh, format='PNG', optimize=True)
    return path
