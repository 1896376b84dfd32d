"""Scenario files: reading and writing the ROS 2 parameter files of ``config/``, safely.

One parse path serves a scenario file, the scenario a bag stores (``scenario_yaml`` in its
custom data, the ``PlantDescription``), and the scenario of a results file alike:
:func:`parse_parameter_text` turns the text into the flat ``{dotted name: value}`` dict of
its ``/**: ros__parameters:`` section and :func:`scenario_from_text` validates it with the
core (:func:`~ebf_identifier.core.scenario.from_parameters`); ``source`` (a path, a bag)
begins every error message.

The text is hostile until proven otherwise (a bag's scenario can come from anything on the
graph), so the loader is bounded:

- aliases and anchors are refused, as rcl's parser refuses them, by a loader that stops at
  the first one it composes: an alias bomb ("billion laughs") or a self-referencing map is
  one line naming the source and the line, never an expansion;
- nesting is at most :data:`MAX_DEPTH` levels;
- a text or file over ``max_bytes`` (default :data:`MAX_BYTES`, 1 MiB; the shipped files
  are about 2 kB) is refused before it is parsed, a file that is not a regular file (a FIFO,
  a device) before it is opened.

Every failure is one :class:`~ebf_identifier.core.errors.ConfigError` line. Shipped scenarios are
found in the installed ``share/ebf_identifier/config`` (:mod:`ebf_identifier.io.ament`), else in
the source tree's ``config/``.
"""

import os
import pathlib
import stat

import yaml

from ebf_identifier.io import ament
from ebf_identifier.core.scenario import from_parameters
from ebf_identifier.core.scenario import Scenario
from ebf_identifier.core.errors import ConfigError

__all__ = ['MAX_BYTES', 'MAX_DEPTH', 'config_dir', 'find_scenario', 'flatten',
           'list_scenarios', 'load_scenario', 'parse_parameter_file', 'parse_parameter_text',
           'scenario_from_text', 'scenario_yaml', 'to_yaml']

#: Largest scenario text or file accepted, bytes (override with ``max_bytes=``).
MAX_BYTES = 1 << 20
#: Deepest nesting of maps and lists accepted (a scenario has 4 levels).
MAX_DEPTH = 32


class _Refused(yaml.MarkedYAMLError):
    """What the loader does not accept, at a place in the text."""


class _ParameterLoader(yaml.SafeLoader):
    """PyYAML's safe loader without anchors and aliases (as rcl) and with a nesting bound.

    The check is made on the composer's events, before any node is built, so nothing an
    alias points to is ever expanded.
    """

    def __init__(self, stream):
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent, index):
        event = self.peek_event()
        # an AliasEvent's anchor is the name it refers to; a node's, the name it defines
        if event.anchor is not None:
            what = 'alias' if isinstance(event, yaml.AliasEvent) else 'anchor'
            raise _Refused(problem=f'{what} {event.anchor!r}: anchors and aliases are not '
                                   f'allowed in a parameter file (rcl refuses them too)',
                           problem_mark=event.start_mark)
        if self._depth >= MAX_DEPTH:
            raise _Refused(problem=f'nested deeper than {MAX_DEPTH} levels',
                           problem_mark=event.start_mark)
        self._depth += 1
        try:
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


def _too_big(size: int, max_bytes: int, source) -> ConfigError:
    return ConfigError(f'{size} bytes or more, over the {max_bytes} bytes a scenario may have',
                       source=str(source))


def flatten(tree: dict, prefix: str = '') -> dict:
    """``{'a': {'b': 1}}`` -> ``{'a.b': 1}`` (rcl's YAML parser does the same)."""
    flat = {}
    for key, value in tree.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict):
            flat.update(flatten(value, name + '.'))
        else:
            flat[name] = value
    return flat


def parse_parameter_text(text: str, source, *, max_bytes: int = MAX_BYTES) -> dict:
    """The flat parameters of the ``/**`` section of a ROS 2 parameter file's text.

    :param text: the file's text.
    :param source: where it came from (a path, ``'<bag>: scenario_yaml'``), for errors.
    :param max_bytes: largest text accepted (UTF-8 bytes).
    :raises ConfigError: too big, invalid YAML, an anchor or alias, or not a parameter file.
    """
    source = str(source)
    if not isinstance(text, str):
        raise ConfigError(f'expected the text of a parameter file, got '
                          f'{type(text).__name__}', source=source)
    # every character is at least one byte: a long text is refused without encoding it
    size = len(text) if len(text) > max_bytes else len(text.encode('utf-8', 'surrogatepass'))
    if size > max_bytes:
        raise _too_big(size, max_bytes, source)
    try:
        doc = yaml.load(text, Loader=_ParameterLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f' at line {mark.line + 1}' if mark else ''
        problem = ' '.join(str(getattr(exc, 'problem', None) or exc).split())
        raise ConfigError(f'invalid YAML{where}: {problem}', source=source) from None
    if not isinstance(doc, dict) or '/**' not in doc:
        raise ConfigError(f"expected a ROS 2 parameter file with a '/**:' section holding "
                          f"'ros__parameters:', got top-level keys "
                          f'{list(doc) if isinstance(doc, dict) else type(doc).__name__}',
                          source=source)
    extra = [k for k in doc if k != '/**']
    if extra:
        raise ConfigError(f"unknown top-level key(s) {extra}: a scenario keeps all its "
                          f"parameters under '/**'", source=source)
    section = doc['/**']
    if not isinstance(section, dict) or set(section) != {'ros__parameters'}:
        raise ConfigError(f"expected '/**:' to hold exactly 'ros__parameters:', got "
                          f'{list(section) if isinstance(section, dict) else section!r}',
                          source=source)
    params = section['ros__parameters']
    if not isinstance(params, dict):
        raise ConfigError(f'expected a map, got {params!r}', parameter='ros__parameters',
                          source=source)
    return flatten(params)


def parse_parameter_file(path, *, max_bytes: int = MAX_BYTES) -> dict:
    """Read a ROS 2 parameter file; return the flat parameters of its ``/**`` section.

    :raises ConfigError: missing, not a regular file, unreadable, too big, not UTF-8,
        invalid YAML, or not a parameter file (see :func:`parse_parameter_text`).
    """
    path = pathlib.Path(path)
    try:
        info = os.stat(path)
        if not stat.S_ISREG(info.st_mode):
            raise ConfigError('not a regular file', source=str(path))
        if info.st_size > max_bytes:
            raise _too_big(info.st_size, max_bytes, path)
        with open(path, 'rb') as stream:
            data = stream.read(max_bytes + 1)
    except OSError as exc:
        raise ConfigError(f'cannot read the scenario file ({exc.strerror})',
                          source=str(path)) from None
    if len(data) > max_bytes:                      # it grew after stat
        raise _too_big(len(data), max_bytes, path)
    try:
        text = data.decode('utf-8')
    except UnicodeDecodeError as exc:
        raise ConfigError(f'not a text (UTF-8) file: byte {exc.start} is '
                          f'{exc.object[exc.start:exc.start + 1]!r}', source=str(path)) from None
    return parse_parameter_text(text, path, max_bytes=max_bytes)


def scenario_from_text(text: str, source, *, max_bytes: int = MAX_BYTES) -> Scenario:
    """Parse and validate a scenario given as text (a bag's, a results file's).

    :param source: where the text came from; every error message begins with it.
    :raises ConfigError: see :func:`parse_parameter_text` and
        :func:`~ebf_identifier.core.scenario.from_parameters`.
    """
    flat = parse_parameter_text(text, source, max_bytes=max_bytes)
    try:
        return from_parameters(flat)
    except ConfigError as exc:
        raise exc.at(str(source)) from None


def _unflatten(flat: dict) -> dict:
    tree: dict = {}
    for name, value in flat.items():
        node = tree
        parts = name.split('.')
        for p in parts[:-1]:
            node = node.setdefault(p, {})
        node[parts[-1]] = value
    return tree


class _FlowListDumper(yaml.SafeDumper):
    pass


def _represent_list(dumper, data):
    return dumper.represent_sequence('tag:yaml.org,2002:seq', data, flow_style=True)


_FlowListDumper.add_representer(list, _represent_list)


def to_yaml(flat: dict) -> str:
    """Write flat parameters as a ``/**`` ROS 2 parameter file."""
    return yaml.dump({'/**': {'ros__parameters': _unflatten(flat)}}, Dumper=_FlowListDumper,
                     sort_keys=False, width=100)


def scenario_yaml(scenario) -> str:
    """A :class:`~ebf_identifier.core.scenario.Scenario` as a ROS 2 parameter file (what
    :func:`load_scenario` reads)."""
    return to_yaml(scenario.parameters)


# ---------------------------------------------------------------------------- shipped files
def config_dir() -> pathlib.Path:
    """The folder of the shipped scenario files.

    The installed ``share/ebf_identifier/config`` when the package is installed (found
    through :func:`ebf_identifier.io.ament.share_dir`), else the source tree's ``config/``.
    """
    share = ament.share_dir('ebf_identifier')
    if share is not None and (share / 'config').is_dir():
        return share / 'config'
    return pathlib.Path(__file__).resolve().parents[2] / 'config'


def list_scenarios() -> list[str]:
    """Names of the shipped scenarios."""
    return sorted(p.stem for p in config_dir().glob('*.yaml'))


def find_scenario(name_or_path) -> pathlib.Path:
    """A scenario file from a name (``ebf_sinusoid``) or a path.

    :raises ConfigError: if there is no such file; the message lists the shipped names.
    """
    p = pathlib.Path(name_or_path)
    if p.suffix in ('.yaml', '.yml') or p.exists():
        if not p.is_file():
            raise ConfigError(f'scenario {str(name_or_path)!r}: '
                              f'{"not a regular file" if p.exists() else "no such file"}')
        return p
    cand = config_dir() / f'{name_or_path}.yaml'
    if cand.is_file():
        return cand
    raise ConfigError(f'scenario {str(name_or_path)!r}: not a file and not one of the shipped '
                      f'scenarios {list_scenarios()}')


def load_scenario(name_or_path, *, max_bytes: int = MAX_BYTES) -> Scenario:
    """Load and validate a scenario file (a name of a shipped one, or a path)."""
    path = find_scenario(name_or_path)
    flat = parse_parameter_file(path, max_bytes=max_bytes)
    try:
        return from_parameters(flat)
    except ConfigError as exc:
        raise exc.at(str(path)) from None
