"""The claims table: what the thesis reports for each scenario, and the rule that decides it.

The table is data, ``config/claims/thesis.yaml`` (installed beside the scenarios): per scenario
a list of claims, each with the thesis's words, where the thesis says it, the criterion in
words and the measure (a name in :data:`~.measures.MEASURES` and its arguments). This module
reads and checks it; :meth:`Claim.apply` judges one run by one claim.
"""

from dataclasses import dataclass
from dataclasses import field
import inspect
import os
import pathlib

import numpy as np
import yaml

from ebf_identifier.core.errors import UserError
from ebf_identifier.studies.reproduce.measures import MEASURES
from ebf_identifier.studies.reproduce.measures import Outcome

__all__ = ['CLAIMS_FILE', 'Claim', 'RULES', 'RUN_ARGUMENTS', 'load_claims', 'load_extras',
           'load_notes']

#: The claims table, relative to the scenario folder (a subfolder: every ``*.yaml`` directly
#: in it is a scenario).
CLAIMS_FILE = pathlib.Path('claims', 'thesis.yaml')

#: Measure arguments that name other scenarios: one (``compare``) or a list (``series``).
RUN_ARGUMENTS = ('compare', 'series')

_KEYS = {'thesis', 'where', 'rule', 'criterion', 'measure', 'args'}

#: The rules a claim is judged by (printed in the document's Criteria, named in every row).
RULES = {
    'about': 'an error the thesis gives as "about X", "of the order of X (or less)": holds '
             'when the measured value is at most X or within half a decade above it '
             '(<= sqrt(10) X), in the units the thesis states X in (eq. 49 percent, or the '
             "figure's)",
    'bound': 'an inequality the thesis states ("< 0.15", "reaches 10 %", "falls by more than '
             '60 ft/s"): holds when the measured value meets it',
    'follows': 'an element "follows" its reference: after 5 s it stays within 10 % of the '
               "reference's range of variation over the run; the verdicts at 0.5x and 2x "
               'that tolerance are given beside it',
    'same': 'two quantities the thesis calls "the same", or a difference it calls not '
            'significant: within half a decade of each other (values: within the stated '
            'relative margin)',
    'structure': 'a structural statement (an exact row, a non-unique solution of eq. 44, an '
                 'ordering): holds when the measured structure is there',
}


@dataclass(frozen=True)
class Claim:
    """A result the thesis reports, the criterion that decides it, and how to measure it.

    :param thesis: What the thesis says.
    :param where: Where it says it (section, figures).
    :param rule: Which of :data:`RULES` decides it.
    :param criterion: The rule, in words.
    :param measure: A name in :data:`~.measures.MEASURES`.
    :param args: The measure's keyword arguments; ``compare`` / ``series`` name scenarios.
    """

    thesis: str
    where: str
    rule: str
    criterion: str
    measure: str
    args: dict = field(default_factory=dict)

    @property
    def quote(self) -> str:
        """The thesis's words with where it says them."""
        return f'{self.thesis} ({self.where})'

    @property
    def needs(self) -> tuple:
        """The other scenarios whose runs the measure compares with."""
        names = []
        for key in RUN_ARGUMENTS:
            value = self.args.get(key)
            names += [value] if isinstance(value, str) else list(value or ())
        return tuple(names)

    def apply(self, run, runs: dict) -> Outcome:
        """Judge ``run`` (the other scenarios' runs in ``runs``, by name)."""
        missing = [n for n in self.needs if n not in runs]
        if missing:
            return Outcome(f'needs {", ".join(missing)}', None, 'compared run missing')
        args = dict(self.args)
        if 'compare' in args:
            args['compare'] = runs[args['compare']]
        if 'series' in args:
            args['series'] = [runs[n] for n in args['series']]
        with np.errstate(all='ignore'):
            return MEASURES[self.measure](run, **args)


def _claim(entry, where: str) -> Claim:
    if not isinstance(entry, dict) or set(entry) != _KEYS:
        keys = sorted(entry) if isinstance(entry, dict) else type(entry).__name__
        raise UserError(f'{where}: a claim has the keys {sorted(_KEYS)}, got {keys}')
    for key in ('thesis', 'where', 'rule', 'criterion', 'measure'):
        if not isinstance(entry[key], str) or not entry[key].strip():
            raise UserError(f'{where}: {key} must be a non-empty string, got {entry[key]!r}')
    if entry['rule'] not in RULES:
        raise UserError(f'{where}: unknown rule {entry["rule"]!r} (known: {", ".join(RULES)})')
    name, args = entry['measure'], entry['args']
    if name not in MEASURES:
        raise UserError(f'{where}: unknown measure {name!r} (known: {", ".join(MEASURES)})')
    if not isinstance(args, dict):
        raise UserError(f'{where}: args of {name} must be a mapping, got {args!r}')
    try:
        inspect.signature(MEASURES[name]).bind(None, **args)
    except TypeError as exc:
        raise UserError(f'{where}: args {args} do not fit measure {name} ({exc})') from None
    for key in RUN_ARGUMENTS:
        value = args.get(key, [])
        if not (isinstance(value, str) or isinstance(value, list)
                and all(isinstance(v, str) for v in value)):
            raise UserError(f'{where}: {key} of {name} must name scenarios, got {value!r}')
    return Claim(thesis=entry['thesis'], where=entry['where'], rule=entry['rule'],
                 criterion=entry['criterion'],
                 measure=name, args=dict(args))


def _read(path: pathlib.Path) -> dict:
    try:
        doc = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise UserError(f'{path}: cannot read the claims table '
                        f'({str(exc).splitlines()[0]})') from None
    return doc if isinstance(doc, dict) else {}


def load_extras(path: 'os.PathLike[str] | str') -> dict[str, str]:
    """The extra experiments of ``path`` (``extras:``): scenario name -> why it carries no
    thesis claim.

    :raises UserError: a reason that is not a non-empty string, or an extra that also has
        claims.
    """
    path = pathlib.Path(path)
    doc = _read(path)
    extras = doc.get('extras') or {}
    if not isinstance(extras, dict):
        raise UserError(f'{path}: expected a mapping "extras: {{name: reason}}"')
    claimed = set(doc.get('scenarios') or {})
    for name, why in extras.items():
        if not isinstance(why, str) or not why.strip():
            raise UserError(f'{path}: extras: {name}: the reason must be a non-empty string, '
                            f'got {why!r}')
        if name in claimed:
            raise UserError(f'{path}: {name} is an extra and has claims: it is one or the '
                            'other')
    return {str(k): v for k, v in extras.items()}


def load_notes(path: 'os.PathLike[str] | str') -> tuple[list[str], list[dict]]:
    """The table's ``notes`` (strings for the document) and ``changes`` (each a mapping of
    ``scenario``, ``before``, ``after``, ``why``: a change of verdict and its reason).

    :raises UserError: a note that is not a string, a change missing one of its keys.
    """
    path = pathlib.Path(path)
    doc = _read(path)
    notes, changes = doc.get('notes') or [], doc.get('changes') or []
    if not all(isinstance(n, str) for n in notes):
        raise UserError(f'{path}: notes must be a list of strings')
    keys = {'scenario', 'before', 'after', 'why'}
    for c in changes:
        if not isinstance(c, dict) or set(c) != keys:
            raise UserError(f'{path}: changes: each has the keys {sorted(keys)}, got {c!r}')
    return list(notes), list(changes)


def load_claims(path: 'os.PathLike[str] | str') -> dict[str, list[Claim]]:
    """The claims table of ``path``: scenario name -> its claims, in the file's order.

    :raises UserError: One line naming the file, the scenario and the bad value (a missing
        key, an unknown measure, arguments the measure does not take).
    """
    path = pathlib.Path(path)
    table = _read(path).get('scenarios')
    if not isinstance(table, dict):
        raise UserError(f'{path}: expected a mapping "scenarios: {{name: [claims]}}"')
    claims = {}
    for name, entries in table.items():
        if not isinstance(entries, list):
            raise UserError(f'{path}: {name}: expected a list of claims, got {entries!r}')
        claims[str(name)] = [_claim(e, f'{path}: {name}') for e in entries]
    return claims
