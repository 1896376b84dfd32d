"""Roles of a run across hosts: ``run SCENARIO --role plant|identifier|recorder|all``.

Each host runs its role with the same scenario file and ROS domain; each role's orchestrator
starts only its part and an in-process monitor (:mod:`ebf_identifier.graph.orchestrate`):

============  =====================  ====================================================
role          nodes started here     the run ends for it when
============  =====================  ====================================================
all           recorder, identifier,  the plant simulator has exited 0 (today's ``run``)
              plant_simulator
plant         plant_simulator        the plant simulator has exited 0
identifier    identifier             the plant's latched RunStatus (``/ebf/plant/status``)
recorder      recorder               says FINISHED (FAILED: the run failed), and every
                                     estimate of the samples it published has arrived
============  =====================  ====================================================

Flow control across hosts. Before its first sample the plant simulator waits for a number of
subscriptions to the sample and estimate topics (``wait_for_*_subscribers``). With ``all`` the
orchestrator knows them; the plant role cannot see what will join from elsewhere, so it is
told: ``--wait-for identifier,recorder`` (the default) names the roles that run on other
hosts, a role once per host that runs it. Each stands for its node and the monitor of the
orchestrator that runs it (:func:`plant_subscriptions`). An explicit list rather than a
fixed rule because a run without a recorder, or with a recorder on each of two hosts, is as
legitimate as the default, and because waiting for fewer than will come loses the first
samples to the late ones (a bag with samples missing), while waiting for more never starts.
The plant role also waits until those nodes are on the graph (by name, up to the run's
timeout) before it starts the plant simulator, so the hosts may be started in any order.
"""

from ebf_identifier.core.errors import UserError

__all__ = ['REMOTE_ROLES', 'ROLES', 'expected_nodes', 'local_nodes', 'parse_wait_for',
           'plant_subscriptions', 'role_lines']

#: values of ``--role``; ``all`` is the default (one host, as before roles existed)
ROLES = ('all', 'plant', 'identifier', 'recorder')
#: roles another host can run for a plant role (``--wait-for``)
REMOTE_ROLES = ('identifier', 'recorder')
#: the default of ``--wait-for``
DEFAULT_WAIT_FOR = ('identifier', 'recorder')
#: the node name of each orchestrator's monitor
MONITOR = 'orchestrator_monitor'


def check_role(role: str) -> str:
    """``role`` if it is one of :data:`ROLES`; else a UserError naming it."""
    if role not in ROLES:
        raise UserError(f"--role: expected one of {', '.join(ROLES)}, got {role!r}")
    return role


def parse_wait_for(text: str | None, role: str, mode: str) -> tuple[str, ...]:
    """The roles a plant role waits for, from ``--wait-for`` (None: the default).

    :raises UserError: naming the value: not the plant role, an unknown role, or no
        identifier in fast mode (its estimates pace the plant: without one waited for, the
        first samples go before it listens).
    """
    if text is None:
        return DEFAULT_WAIT_FOR if role == 'plant' else ()
    if role != 'plant':
        raise UserError(f'--wait-for: only with --role plant, got --role {role}')
    roles = tuple(r.strip() for r in text.split(',')) if text.strip() else ()
    for r in roles:
        if r not in REMOTE_ROLES:
            raise UserError(f'--wait-for: expected roles from {", ".join(REMOTE_ROLES)} '
                            f'separated by commas, got {text!r}')
    if mode == 'fast' and 'identifier' not in roles:
        raise UserError(f'--wait-for: fast mode needs an identifier elsewhere (its estimates '
                        f'pace the plant), got {text!r}')
    return roles


def local_nodes(role: str, record: bool) -> tuple[str, ...]:
    """The nodes a role starts on this host, in the order they are started."""
    return {'all': ('recorder',) * record + ('identifier', 'plant_simulator'),
            'plant': ('plant_simulator',),
            'identifier': ('identifier',),
            'recorder': ('recorder',)}[role]


def expected_nodes(role: str, record: bool, remote: tuple[str, ...]) -> dict[str, int]:
    """Node names (and how many of each) to see on the graph before the plant starts.

    ``all``: its identifier and recorder (as before roles). ``plant``: every remote role's
    node and the monitor of each remote orchestrator, besides this one's.
    """
    if role == 'all':
        return {'identifier': 1, 'recorder': int(record)}
    return {'identifier': remote.count('identifier'), 'recorder': remote.count('recorder'),
            MONITOR: 1 + len(remote)}


def plant_subscriptions(role: str, mode: str, record: bool, remote: tuple[str, ...],
                        others: int) -> tuple[int, int]:
    """``(sample, estimate)`` subscriptions the plant simulator waits for.

    Who subscribes: every monitor (samples, estimates), every identifier (samples), every
    recorder (samples, estimates) and, in fast mode, the plant itself (estimates);
    ``others`` are recorders that were on the graph before the run (each: both topics).

    :param remote: the roles elsewhere (plant role), each with its orchestrator's monitor.
    """
    fast = int(mode == 'fast')
    if role == 'all':
        identifiers, recorders, monitors = 1, int(record), 1
    else:
        identifiers = remote.count('identifier')
        recorders = remote.count('recorder')
        monitors = 1 + len(remote)
    return (monitors + identifiers + recorders + others,
            monitors + recorders + fast + others)


def role_lines(role: str, *, published: int | None, total: int, samples: int, estimates: int,
               samples_missed: int | None, bag_counts: dict | None, bag) -> list[str]:
    """The lines of a role's summary that say what it saw (none for ``all``).

    :param published: samples the plant published (its FINISHED status), None if unknown.
    :param samples: distinct samples this host received; ``estimates`` likewise.
    :param samples_missed: the last estimate's ``samples_missed`` (the identifier's count).
    :param bag_counts: messages recorded per topic (recorder role).
    """
    plant = (f'the plant published {published} of {total} samples' if published is not None
             else f'no FINISHED status from the plant ({total} samples in the program)')
    if role == 'plant':
        return [f'plant role: {plant}; {estimates} estimates came back from the identifier']
    if role == 'identifier':
        missed = '' if samples_missed is None else f', {samples_missed} samples missed'
        return [f'identifier role: {samples} samples in, {estimates} estimates out{missed} '
                f'({plant})']
    if role == 'recorder':
        counts = ', '.join(f'{topic} {n}' for topic, n in sorted((bag_counts or {}).items()))
        return [f'recorder role: {sum((bag_counts or {}).values())} messages recorded in '
                f'{bag} ({counts}); {plant}']
    return []
