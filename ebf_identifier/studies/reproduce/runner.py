"""Run the shipped scenarios offline, judge them by the claims table, write the document.

:func:`reproduce` runs each scenario of ``config/`` twice: with the *joint* integration of
plant and identifier (:func:`~ebf_identifier.core.simulate.run_joint`, the thesis's set-up:
the primary column, with results and report written under a new folder of ``out``) and with
the offline *sampled* core (:func:`~ebf_identifier.core.simulate.run_sampled`, the numbers
the node graph computes: the second column). It judges both by the claims of
``config/claims/thesis.yaml`` (:func:`judge`; the table's extras carry no claim) and writes
the Markdown document (:func:`~.document.write_doc`).

The reports' figures are most of the time (matplotlib draws about a hundred): they are drawn
in ``jobs`` worker processes while the next scenarios run, from the ``results.npz`` files
just written (the same :func:`~ebf_identifier.offline.report.write_report` as ``ebf_identifier
report``), so the document and every figure are the same whatever ``jobs`` is.
"""

import concurrent.futures
import datetime
import math
import multiprocessing
import os
import pathlib
import pickle
import subprocess
import time

import numpy as np

from ebf_identifier.io.scenario_file import scenario_yaml
from ebf_identifier.offline import report
from ebf_identifier.io.scenario_file import config_dir
from ebf_identifier.io.scenario_file import list_scenarios
from ebf_identifier.io.scenario_file import load_scenario
from ebf_identifier.core.simulate import run_joint
from ebf_identifier.core.simulate import run_sampled
from ebf_identifier.core.errors import UserError
from ebf_identifier.io.paths import fresh_dir
from ebf_identifier.io.paths import output_dir
from ebf_identifier.studies.reproduce.claims import CLAIMS_FILE
from ebf_identifier.studies.reproduce.claims import load_claims
from ebf_identifier.studies.reproduce.claims import load_extras
from ebf_identifier.studies.reproduce.claims import load_notes
from ebf_identifier.studies.reproduce.convergence import CONVERGENCE_FILE
from ebf_identifier.studies.reproduce.convergence import joint_radau
from ebf_identifier.studies.reproduce.convergence import load_convergence
from ebf_identifier.studies.reproduce.document import previous_document
from ebf_identifier.studies.reproduce.document import write_doc
from ebf_identifier.studies.reproduce.measures import Run
from ebf_identifier.io.results import from_history
from ebf_identifier.io.results import save_results

__all__ = ['EXTRA', 'MODES', 'claims_table', 'extras_table', 'judge', 'reproduce',
           'rewrite_doc', 'run_offline', 'run_scenario_offline', 'scaled', 'verdict']


#: The verdict of an extra experiment (no thesis claim).
EXTRA = 'extra (no thesis claim)'

#: The ways of computing a scenario: name -> function(scenario) -> History (the document's
#: two columns, and the converged references of the convergence study).
MODES = {'joint': run_joint, 'sampled': run_sampled, 'radau': joint_radau,
         'radau_1e-9': lambda sc: joint_radau(sc, rtol=1e-9)}


def claims_table() -> dict:
    """The shipped claims table (``<scenario folder>/claims/thesis.yaml``), by scenario."""
    return load_claims(config_dir() / CLAIMS_FILE)


def extras_table() -> dict:
    """The shipped extras: scenario name -> why it carries no thesis claim."""
    return load_extras(config_dir() / CLAIMS_FILE)


def scaled(scenario, duration_scale: float):
    """The scenario with its duration scaled (whole samples, at least one step)."""
    if duration_scale == 1.0:
        return scenario
    steps = max(1, int(round(scenario.duration * duration_scale / scenario.dt)))
    return scenario.with_parameters(**{'simulation.duration': steps * scenario.dt})


def run_scenario_offline(name: str, out_dir: pathlib.Path | None, duration_scale: float = 1.0,
                         mode: str = 'joint', write_report=report.write_report) -> Run:
    """Run one scenario (``mode``: a key of :data:`MODES`); with ``out_dir``, write
    results.npz and the report there (through ``write_report(results, report_dir)``)."""
    return run_offline(scaled(load_scenario(name), duration_scale), out_dir, mode,
                       write_report)


def run_offline(scenario, out_dir: pathlib.Path | None = None, mode: str = 'joint',
                write_report=report.write_report) -> Run:
    """Run ``scenario`` (``mode``: a key of :data:`MODES`) into a :class:`Run` the measures
    judge; with ``out_dir``, write results.npz and the report there (through
    ``write_report(results, report_dir)``: :func:`~ebf_identifier.offline.report.write_report`, or
    one that hands it to a worker process)."""
    t0 = time.monotonic()
    plant = scenario.make_plant()
    with np.errstate(all='ignore'):
        data = from_history(MODES[mode](scenario), plant.x_ref, plant.u_ref)
    if out_dir is not None:
        out_dir.mkdir(parents=True)
        results = save_results(out_dir / 'results.npz', data, scenario_yaml(scenario),
                               f'offline-{mode}')
        write_report(results, out_dir / 'report')
    with np.errstate(all='ignore'):
        summary = report.summarise(data, scenario, plant)
    return Run(scenario=scenario, plant=plant, data=data, summary=summary,
               report_dir=None if out_dir is None else out_dir / 'report',
               elapsed=time.monotonic() - t0)


def verdict(outcomes: list) -> str:
    """*reproduced* if every outcome holds, *not reproduced* if none does, else *partly*;
    :data:`EXTRA` when there is no claim to judge."""
    if not outcomes:
        return EXTRA
    held = [o.ok is True for o in outcomes]
    if outcomes and all(held):
        return 'reproduced'
    return 'partly' if any(held) else 'not reproduced'


def judge(runs: dict, claims: dict, extras: dict | None = None) -> list[dict]:
    """One row per run (in ``runs``' order): its claims' outcomes and the verdict.

    :param runs: scenario name -> :class:`~.measures.Run`.
    :param claims: scenario name -> its claims (:func:`load_claims`).
    :param extras: scenario name -> why it has no claim (:func:`load_extras`).
    :returns: dicts with ``name``, ``run``, ``outcomes`` (pairs of claim and outcome),
        ``verdict``, ``reasons`` (why claims failed, each once) and ``extra`` (the reason
        of an extra, else '').
    """
    extras = extras or {}
    rows = []
    for name, run in runs.items():
        outcomes = [(c, c.apply(run, runs)) for c in claims.get(name, [])]
        reasons = [o.reason or 'cannot be judged' for _, o in outcomes if o.ok is not True]
        extra = extras.get(name, '' if outcomes else 'no claim in the table')
        rows.append({'name': name, 'run': run, 'outcomes': outcomes,
                     'verdict': verdict([o for _, o in outcomes]),
                     'reasons': list(dict.fromkeys(reasons)), 'extra': extra})
    return rows


def _git(*args) -> str | None:
    root = pathlib.Path(__file__).resolve().parents[3]
    try:
        out = subprocess.run(['git', *args], cwd=root, capture_output=True, text=True,
                             timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


class _ReportWriter:
    """``write_report(results, report_dir)`` for :func:`run_offline`, in ``jobs`` worker
    processes; leaving the ``with`` block waits for every report and raises the first
    error one of them raised (after the others have finished)."""

    def __init__(self, jobs: int):
        self.jobs = jobs
        self.pool = None
        self.futures: list = []

    def __enter__(self):
        if self.jobs > 1:
            self.pool = concurrent.futures.ProcessPoolExecutor(
                self.jobs, mp_context=multiprocessing.get_context('spawn'))
        return self

    def __call__(self, results, report_dir) -> None:
        if self.pool is None:
            report.write_report(results, report_dir)
        else:
            self.futures.append(self.pool.submit(report.write_report, results, report_dir))

    def __exit__(self, *exc) -> None:
        if self.pool is None:
            return
        # an error in the runs: the queued reports are not wanted any more
        self.pool.shutdown(wait=True, cancel_futures=exc[0] is not None)
        if exc[0] is None:
            for f in self.futures:
                f.result()


def reproduce(out, doc, duration_scale: float = 1.0, names=None, echo=print,
              jobs: int | None = None) -> pathlib.Path:
    """Run every scenario (or ``names``), judge, write ``doc``; return its path.

    :param out: folder under which a new ``<date>-<time>`` folder holds the runs.
    :param doc: path of the Markdown document (overwritten: it is generated).
    :param duration_scale: factor on every scenario's duration (tests use 0.1).
    :param names: scenario names to run (default: every shipped one).
    :param echo: where progress lines go.
    :param jobs: worker processes drawing the reports (default: the CPUs this process may
        use); 1 draws them in this process.
    """
    if not (math.isfinite(duration_scale) and 0.0 < duration_scale <= 1.0):
        raise UserError(f'--duration-scale: expected 0 < F <= 1, got {duration_scale}')
    if jobs is None:
        jobs = len(os.sched_getaffinity(0))
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise UserError(f'--jobs: expected a whole number >= 1, got {jobs!r}')
    doc = pathlib.Path(doc)
    if doc.suffix != '.md':
        raise UserError(f'{doc}: the document must be a .md file')
    if doc.parent.exists() and not doc.parent.is_dir():
        raise UserError(f'--doc {doc}: {doc.parent} is not a folder')
    output_dir(out, '--out')   # a file in the way is refused before the runs, not after
    claims, extras = claims_table(), extras_table()
    stamp = datetime.datetime.now().strftime('%Y%m%d-%H%M%S')
    base = fresh_dir(pathlib.Path(out) / stamp)
    t0 = time.monotonic()
    runs, sampled = {}, {}
    with _ReportWriter(jobs) as write_report:
        for name in names or list_scenarios():
            run = run_scenario_offline(name, base / name, duration_scale, 'joint',
                                       write_report)
            runs[name] = run
            sampled[name] = run_scenario_offline(name, None, duration_scale, 'sampled')
            echo(f'  {name}: {len(run.data["t"])} samples, joint {run.elapsed:.1f} s, '
                 f'sampled {sampled[name].elapsed:.1f} s')
    rows = judge(runs, claims, extras)
    for row, other in zip(rows, judge(sampled, claims, extras)):
        row['sampled'] = other
    commit = _git('rev-parse', 'HEAD') or 'unknown'
    if _git('status', '--porcelain'):
        commit += ' (the working tree had uncommitted changes)'
    scale = '' if duration_scale == 1.0 else f' --duration-scale {duration_scale:g}'
    meta = {'command': f'python -m ebf_identifier reproduce --out {out} --doc {doc}{scale}',
            'date': datetime.datetime.now().astimezone().isoformat(timespec='seconds'),
            'commit': commit, 'duration_scale': duration_scale,
            'runtime': time.monotonic() - t0, 'out': os.fspath(base)}
    meta['notes'], meta['changes'] = load_notes(config_dir() / CLAIMS_FILE)
    meta['convergence'] = load_convergence(config_dir() / CONVERGENCE_FILE)
    meta['previous'] = previous_document(doc.read_text() if doc.is_file() else '')
    # the judged runs, so that the document can be written again from them (rewrite_doc)
    with open(base / 'reproduce.pickle', 'wb') as fh:
        pickle.dump({'rows': rows, 'meta': meta}, fh)
    path = write_doc(rows, doc, meta)
    for r in rows:
        echo(f'{r["name"]:40s} {r["verdict"]} (sampled: {r["sampled"]["verdict"]})')
    return path


def rewrite_doc(run_folder, doc, notes: bool = True) -> pathlib.Path:
    """Write ``doc`` again from the judged runs :func:`reproduce` kept in ``run_folder``
    (``reproduce.pickle``), with the claims table's notes and changes and the convergence
    study as they are now; the previous document stays the one that run replaced."""
    with open(pathlib.Path(run_folder) / 'reproduce.pickle', 'rb') as fh:
        kept = pickle.load(fh)
    meta = dict(kept['meta'])
    if notes:
        meta['notes'], meta['changes'] = load_notes(config_dir() / CLAIMS_FILE)
    meta['convergence'] = load_convergence(config_dir() / CONVERGENCE_FILE)
    return write_doc(kept['rows'], pathlib.Path(doc), meta)
