"""What ``tune`` and ``sweep`` write: the scenario fragment, the report and its figures.

- ``tuned.yaml``: a ROS 2 parameter file with only the tuned ``identifier.*`` values, to
  give after the scenario's own file (``--params-file scenario.yaml --params-file
  tuned.yaml``: the later file wins; :func:`fragment`);
- ``tuned_scenario.yaml``: the whole scenario with the tuned values, for ``run``,
  ``offline`` or ``replay --offline --scenario``;
- ``report.md`` with ``landscape.png`` (the objective of every member against each tuned
  gain) and ``convergence.png`` (the best and median objective of each generation), and the
  held-out validation; ``evaluations.csv``, every member evaluated.
"""

import csv
import io
import math

import numpy as np

from ebf_identifier.offline.figures import _figure
from ebf_identifier.offline.figures import _styled
from ebf_identifier.offline.figures import save
from ebf_identifier.io.paths import atomic_write
from ebf_identifier.io.scenario_file import to_yaml

__all__ = ['convergence_figure', 'evaluations_csv', 'fragment', 'landscape_figure',
           'score_table']

_SCORE_ORDER = ('free_run', 'ident_error', 'coef_jacobian', 'drift', 'divergences',
                'claims_held', 'claims', 'judged')


def fragment(original: dict, member: dict, elements) -> dict:
    """The flat parameters of the fragment: the member's values and ``identifier.vary``.

    A tuned element whose gain the scenario schedules (Table 2) keeps its schedule, made one
    band from 0 with the tuned value: laid over the scenario file (the later
    ``--params-file`` wins, and a node refuses parameters of schedules it does not have),
    the gain in force is then the tuned constant, as in the search.

    :param original: the scenario's own flat parameters.
    """
    from ebf_identifier.studies.tuning.problem import schedule_name
    out = {k: v for k, v in member.items()}
    out['identifier.vary'] = list(elements)
    scheduled = set(original.get('identifier.schedules') or [])
    n = int(round(math.sqrt(len(original['identifier.C']))))
    m = len(original['identifier.Lambda']) // n
    for e in elements:
        name = schedule_name(e)
        if name not in scheduled:
            continue
        from ebf_identifier.core.schedule import element_index
        which, r, c = element_index(e, n, m)
        value = (member['identifier.Gamma'][r * n + c] if which == 'G'
                 else member['identifier.Lambda'][r * m + c])
        out[f'identifier.schedule.{name}.lower'] = [0.0]
        out[f'identifier.schedule.{name}.values'] = [float(value)]
    return out


def fragment_yaml(flat: dict, header: list[str]) -> str:
    """The fragment as a ``/**`` parameter file, with comment lines ``header`` on top."""
    return ''.join(f'# {line}\n' for line in header) + to_yaml(flat)


def _fmt(v) -> str:
    if isinstance(v, str):
        return v
    if isinstance(v, (int, np.integer)) and not isinstance(v, bool):
        return str(int(v))
    if v is None or not math.isfinite(v):
        return 'n/a' if v is None else str(v)
    return f'{v:.4g}'


def score_table(rows: list[tuple[str, dict]]) -> list[str]:
    """A markdown table: one row per ``(label, scores)``, the scores in a fixed order."""
    keys = [k for k in _SCORE_ORDER if any(k in s for _, s in rows)]
    keys = ['objective'] + keys
    lines = ['| gains | ' + ' | '.join(keys) + ' |', '|---' * (len(keys) + 1) + '|']
    for label, s in rows:
        lines.append(f'| {label} | ' + ' | '.join(_fmt(s.get(k)) for k in keys) + ' |')
    return lines


def evaluations_csv(path, result, group=None) -> None:
    """Every member of a search: generation, coordinates, objective, scores."""
    names = result.space.names
    keys = sorted({k for _, _, r in result.evaluated() for k in r.scores})
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(['generation'] + names + ['objective'] + keys + ['error'])
    for g, v, r in result.evaluated():
        w.writerow([g] + [repr(v[n]) for n in names] + [repr(r.objective)]
                   + [repr(r.scores.get(k, '')) for k in keys] + [r.error or ''])
    with atomic_write(path, 'w', group=group) as fh:
        fh.write(buf.getvalue())


@_styled
def landscape_figure(result, title: str):
    """The objective of every member against each tuned coordinate (log-log), coloured by
    generation; the best member marked."""
    names = result.space.names
    fig, axes = _figure(1, len(names), title, sharex=False)
    rows = list(result.evaluated())
    gens = np.array([g for g, _, _ in rows])
    f = np.array([r.objective for _, _, r in rows])
    ok = np.isfinite(f)
    best_v, best_r = result.best
    for ax, name in zip(axes[0], names):
        x = np.abs(np.array([v[name] for _, v, _ in rows]))
        sc = ax.scatter(x[ok], f[ok], c=gens[ok], s=12, cmap='viridis')
        ax.scatter([abs(best_v[name])], [best_r.objective], marker='*', s=120, c='tab:red',
                   label='best')
        ax.set_xscale('log')
        if np.all(f[ok] > 0):
            ax.set_yscale('log')
        ax.set_xlabel(f'|{name}| (1/s)' if name == 'C' else f'gain of {name}')
        ax.legend(loc='best', framealpha=0.7)
    axes[0, 0].set_ylabel('objective (%)')
    fig.colorbar(sc, ax=axes[0, -1], label='generation')
    return fig


@_styled
def convergence_figure(result, title: str):
    """Per generation: its best and median objective, and the best so far."""
    fig, axes = _figure(1, 1, title)
    ax = axes[0, 0]
    g = np.arange(len(result.generations))
    best = np.array([min(r.objective for r in gen.results) for gen in result.generations])
    med = np.array([float(np.median([r.objective for r in gen.results]))
                    for gen in result.generations])
    ax.plot(g, np.minimum.accumulate(best), color='black', label='best so far')
    ax.plot(g, best, 'o', color='tab:blue', ms=4, label='generation best')
    ax.plot(g, med, '.', color='tab:gray', label='generation median')
    if np.all(np.isfinite(med)) and np.all(best > 0):
        ax.set_yscale('log')
    ax.set_xlabel('generation')
    ax.set_ylabel('objective (%)')
    ax.legend(loc='best', framealpha=0.7)
    return fig


def save_figure(fig, path, group=None):
    """Write a figure (:func:`ebf_identifier.offline.figures.save`)."""
    return save(fig, path, group=group)
