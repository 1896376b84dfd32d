"""The report of a mapped system's bag: the summary that ``identify`` writes, from a recorded run.

A live run of a system behind ``topic_adapter`` (vehicle -> topic_adapter -> identifier ->
recorder, docs/own_system.md), or the bag that ``identify`` writes, has a mapping where a
thesis run has a scenario: the recorder stores the description's ``scenario_yaml`` (the
mapping file), ``identify`` its ``mapping_yaml``. There is no plant model, so no
linearisation A, B. As ``identify`` does, the report fits the linear model by least squares
on the first ``train`` fraction of the recorded samples
(:func:`~ebf_identifier.offline.identify.fit_model`), or leaves the comparison out and says why; runs
it beside the samples with the core identifier's own ``x_linear``
(:func:`~ebf_identifier.offline.identify.linear_model_errors`; the live estimates' ``x_linear`` is
of G0, H0, the only model the live identifier had); and writes ``identify``'s summary
(:func:`~ebf_identifier.offline.identify.summary_lines`): which linear model, rms errors, free-run
errors, G and H, the fitted A and B. The estimates themselves are the recorded ones.
"""

import dataclasses
import pathlib

from ebf_identifier.io.bag import BagReader
from ebf_identifier.ros.history import history_from_bag
from ebf_identifier.core.mapping import Mapping
from ebf_identifier.core.mapping import mapping_from_parameters
from ebf_identifier.core.errors import ConfigError
from ebf_identifier.core.errors import UserError
from ebf_identifier.core.identifier_file import fit_model
from ebf_identifier.offline.identify import linear_model_errors
from ebf_identifier.offline.identify import summary_lines
from ebf_identifier.io.scenario_file import parse_parameter_text

__all__ = ['bag_mapping', 'mapped_summary']


def bag_mapping(source) -> Mapping | None:
    """The mapping of a bag of a mapped system; None for anything else (a thesis run's bag,
    a results file, a path that is not a bag: the ordinary report says what it is)."""
    path = pathlib.Path(source)
    if not (path.is_dir() or (path.is_file() and path.suffix == '.mcap')):
        return None
    try:
        custom = BagReader(path).custom_data()
        text = custom.get('mapping_yaml') or custom.get('scenario_yaml') or ''
        flat = parse_parameter_text(text, f'{path} (its mapping)') if text else {}
    except UserError:
        return None
    if not any(name.startswith('mapping.') for name in flat):
        return None
    try:
        return mapping_from_parameters(flat)
    except ConfigError as exc:
        raise exc.at(f'{path} (its mapping)') from None


def mapped_summary(source, mapping: Mapping, train: float = 0.5,
                   horizon: float = 1.0) -> str:
    """The markdown summary of a mapped system's bag (see the module).

    :param train: fraction of the samples the linear model is fitted on; errors over the rest.
    :param horizon: free-run prediction horizon, s.
    :raises UserError: no sample with an estimate, a bad ``train`` or ``horizon``.
    """
    if not 0.0 < train < 1.0:
        raise UserError(f'--train: expected a fraction between 0 and 1, got {train}')
    if not horizon > 0:
        raise UserError(f'--horizon: expected a positive number of seconds, got {horizon}')
    history = history_from_bag(source).history
    if (history.x.shape[1], history.u.shape[1]) != (mapping.n, mapping.m):
        raise UserError(f'{source}: the data have (n, m) = ({history.x.shape[1]}, '
                        f'{history.u.shape[1]}), its mapping {mapping.name} has '
                        f'({mapping.n}, {mapping.m})')
    model = fit_model(history.x, history.u, mapping.dt, train, history.index)
    if model.fitted:
        history = dataclasses.replace(history, e_linear=linear_model_errors(model, history))
    # the grid starts at sample 0 (topic_adapter, identify): the samples of 0 .. the last
    # that the bag has no estimate of, before the first one too
    missing = int(history.index[-1] + 1 - len(history.index))
    lines = summary_lines(mapping, history, model, horizon, train,
                          {'not in the bag': missing} if missing else {},
                          title=f'report of the bag {pathlib.Path(source).name}')
    return '\n'.join(lines) + '\n'
