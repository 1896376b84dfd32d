"""Scenario parameters on a node: declared once from the core's schema, read back as a dict.

Every node of the graph takes the same scenario file (``--ros-args --params-file``).
:func:`declare_scenario` declares each parameter of :data:`~ebf_identifier.core.schema.PARAMETERS`
-- plus the plant-, program- and schedule-specific ones the file's values call for -- with a
``ParameterDescriptor`` (description; read-only unless the schema marks it live), then hands
the values to the core's validator. A bad value makes the node refuse to start, naming the
parameter. :func:`declare_identifier` is the identifier node's: a scenario, or the
``identifier.*`` file of a system without one.
"""

import math

from rcl_interfaces.msg import ParameterDescriptor
from rcl_interfaces.msg import ParameterType
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.exceptions import InvalidParameterValueException
from rclpy.exceptions import ParameterUninitializedException
from rclpy.parameter import Parameter

from ebf_identifier.core.scenario import from_parameters
from ebf_identifier.core.schema import PARAMETERS
from ebf_identifier.core.schema import parameters_for
from ebf_identifier.core.schema import schedule_parameters
from ebf_identifier.core.errors import ConfigError
from ebf_identifier.core.identifier_file import identifier_file

_TYPES = {
    'string': (ParameterType.PARAMETER_STRING, Parameter.Type.STRING),
    'double': (ParameterType.PARAMETER_DOUBLE, Parameter.Type.DOUBLE),
    'integer': (ParameterType.PARAMETER_INTEGER, Parameter.Type.INTEGER),
    'bool': (ParameterType.PARAMETER_BOOL, Parameter.Type.BOOL),
    'double_array': (ParameterType.PARAMETER_DOUBLE_ARRAY, Parameter.Type.DOUBLE_ARRAY),
    'string_array': (ParameterType.PARAMETER_STRING_ARRAY, Parameter.Type.STRING_ARRAY),
}


def _declare(node, param) -> object:
    ptype, rtype = _TYPES[param.type]
    descriptor = ParameterDescriptor(
        name=param.name, type=ptype, description=param.description,
        read_only=param.read_only, dynamic_typing=False)
    default = rtype if param.default is None else param.default
    if param.type.endswith('_array') and param.default is not None and not param.default:
        # an empty list has no type of its own: declare by type, fall back to the default
        default = rtype
    try:
        value = node.declare_parameter(param.name, default, descriptor).value
    except InvalidParameterTypeException as exc:
        raise ConfigError(f'expected {param.type.replace("_", " ")}, {exc}',
                          parameter=param.name) from None
    return value


def _read(node, params, values: dict) -> None:
    """Declare each of ``params`` not in ``values`` yet and put its value (or default) there.

    :raises ConfigError: a required parameter without a value, naming it.
    """
    for p in params:
        if p.name in values:
            continue
        try:
            v = _declare(node, p)
        except ParameterUninitializedException:
            v = None
        if v is None:
            if p.default is None:
                raise ConfigError(f'missing (expected {p.type}: {p.description})',
                                  parameter=p.name)
            v = p.default
        values[p.name] = list(v) if isinstance(v, (list, tuple)) or hasattr(
            v, 'tolist') else v


def _plain(values: dict) -> dict:
    """``values`` with arrays as lists of Python floats (what the core's validators take)."""
    for name, v in list(values.items()):
        if hasattr(v, 'tolist'):
            values[name] = v.tolist()
        elif isinstance(v, list):
            values[name] = [float(x) if isinstance(x, float) else x for x in v]
    return values


def declare_scenario(node):
    """Declare the scenario parameters on ``node`` and return the validated Scenario.

    :raises ConfigError: naming the parameter that is missing, mistyped or invalid.
    """
    values = {}
    _read(node, PARAMETERS, values)
    # the rest depends on model, kind and the list of schedules
    _read(node, parameters_for(values), values)
    unknown = _undeclared_scenario_overrides(node, values)
    if unknown:
        raise ConfigError(f'unknown parameter(s) {unknown} for plant.model '
                          f'{values.get("plant.model")!r}, program.kind '
                          f'{values.get("program.kind")!r}')
    return from_parameters(_plain(values))


def declare_identifier(node):
    """The identifier node's setup: the Scenario of a scenario file, or -- for a file of
    ``identifier.*`` parameters and no other scenario section (a mapped system,
    docs/own_system.md) -- the :class:`~ebf_identifier.core.identifier_file.IdentifierFile`, built by
    the loader of ``ebf_identifier identify --config``.

    :raises ConfigError: naming the parameter; one line when the file has neither.
    """
    names = _override_names(node)
    own = 'identifier.'
    if any(name.startswith(_SECTIONS) and not name.startswith(own) for name in names):
        return declare_scenario(node)
    if not any(name.startswith(own) for name in names):
        raise ConfigError('no scenario (plant.model, ...) and no identifier.* parameters: '
                          'give a scenario file, or the identifier file of a mapped system '
                          '(docs/own_system.md)')
    values = {}
    _read(node, [p for p in PARAMETERS if p.name.startswith(own)], values)
    for name in values['identifier.schedules']:
        _read(node, schedule_parameters(name), values)
    unknown = sorted(n for n in names if n.startswith(own) and n not in values)
    if unknown:
        raise ConfigError(f'unknown parameter(s) {unknown} (an identifier file without a '
                          f'scenario)')
    return identifier_file(_plain(values))


#: The sections of a scenario (``plant.``, ``sensors.``, ...), from the schema: a parameter in
#: one of them that the schema does not declare is a mistake, refused as offline.
_SECTIONS = tuple(sorted({p.name.split('.', 1)[0] + '.' for p in PARAMETERS}))


def _override_names(node) -> list[str]:
    """The names of the parameters the node was given (files, ``-p``, overrides)."""
    return list(getattr(node, '_parameter_overrides', {}) or {})


def _undeclared_scenario_overrides(node, declared) -> list[str]:
    """Scenario-looking overrides from the parameter file that no schema entry declared."""
    return sorted(name for name in _override_names(node)
                  if name.startswith(_SECTIONS) and name not in declared)


def declare_node_parameter(node, name: str, default, descriptor, *, low=None, high=None,
                           choices=None):
    """Declare one node setting (not a scenario parameter) and check its type and range.

    :raises ConfigError: naming the parameter, the expected and the actual value.
    """
    try:
        value = node.declare_parameter(name, default, descriptor).value
    except (InvalidParameterTypeException, InvalidParameterValueException) as exc:
        raise ConfigError(f'expected {type(default).__name__} like {default!r}, {_short(exc)}',
                          parameter=name) from None
    if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if type(value) is not type(default):
        raise ConfigError(f'expected {type(default).__name__} like {default!r}, got '
                          f'{value!r}', parameter=name)
    if isinstance(value, float) and not math.isfinite(value):
        raise ConfigError(f'expected a finite number, got {value!r}', parameter=name)
    if (low is not None and value < low) or (high is not None and value > high):
        raise ConfigError(f'expected {"" if low is None else f"{low} <= "}{name}'
                          f'{"" if high is None else f" <= {high}"}, got {value!r}',
                          parameter=name)
    if choices is not None and value not in choices:
        raise ConfigError(f'expected one of {list(choices)}, got {value!r}', parameter=name)
    return value


def _short(exc: BaseException) -> str:
    text = ' '.join(str(exc).split())
    return text if len(text) <= 200 else text[:197] + '...'

