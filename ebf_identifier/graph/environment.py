"""The environment of a run's nodes: ROS domain, discovery, the Fast DDS profile.

A run's nodes go on a private ROS domain with discovery limited to this machine and,
through ``config/fastdds/localhost_only.xml``, every socket they receive on bound to
loopback (unless told otherwise; docs/failure.md, "The network"). Across hosts the discovery
range and static peers come from :class:`~ebf_identifier.ros.discovery.Discovery`.
"""

import os
import pathlib

from ebf_identifier.core.errors import UserError
from ebf_identifier.io.scenario_file import config_dir
from ebf_identifier.ros.discovery import Discovery

__all__ = ['DEFAULT_DOMAIN_ID', 'check_domain', 'choose_fastdds_profile', 'fastdds_profile',
           'node_environment']

#: The ROS domain a run uses unless told otherwise (not 0, the domain of every default node).
DEFAULT_DOMAIN_ID = 47


def check_domain(domain_id: int | None) -> int:
    """``domain_id`` (None: :data:`DEFAULT_DOMAIN_ID`) as an int.

    :raises UserError: outside 0..232, naming it.
    """
    domain_id = DEFAULT_DOMAIN_ID if domain_id is None else int(domain_id)
    if not 0 <= domain_id <= 232:
        raise UserError(f'domain id: expected 0..232 (0..101 are safe), got {domain_id}')
    return domain_id


def node_environment(domain_id: int, discovery: Discovery) -> dict:
    """The environment of a run's nodes: domain, discovery, Fast DDS profile.

    The discovery settings and the profile are also set in this process's environment: the
    monitor reads them when its participant is created.
    """
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), PYTHONUNBUFFERED='1')
    discovery.apply(env)
    discovery.apply(os.environ)
    choose_fastdds_profile(env, discovery.loopback_only)
    if 'FASTRTPS_DEFAULT_PROFILES_FILE' in env:
        os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] = env['FASTRTPS_DEFAULT_PROFILES_FILE']
    else:
        os.environ.pop('FASTRTPS_DEFAULT_PROFILES_FILE', None)
    return env


def choose_fastdds_profile(env: dict, localhost_only: bool) -> None:
    """Set FASTRTPS_DEFAULT_PROFILES_FILE in ``env`` as docs/failure.md, "The network", says.

    LOCALHOST discovery: the shipped loopback profile unless the user has set one; set empty,
    none (removed, as Fast DDS logs an error for an empty name). Subnet discovery: never the
    shipped loopback profile (it would keep every node on this machine), a user's own stays.
    """
    name = 'FASTRTPS_DEFAULT_PROFILES_FILE'
    current = env.get(name)
    if current == '':
        del env[name]
    elif current is None and localhost_only:
        profile = fastdds_profile()
        if profile is not None:
            env[name] = str(profile)
    elif current is not None and not localhost_only and _is_loopback_profile(current):
        del env[name]


def _is_loopback_profile(path: str) -> bool:
    p = pathlib.Path(path)
    return p.name == 'localhost_only.xml' and p.parent.name == 'fastdds'


def fastdds_profile() -> pathlib.Path | None:
    """The shipped Fast DDS profile that binds every transport to loopback, if installed.

    ``config/fastdds/localhost_only.xml`` (installed to ``share/ebf_identifier/config``);
    see docs/failure.md, "The network".
    """
    path = config_dir() / 'fastdds' / 'localhost_only.xml'
    return path if path.is_file() else None
