"""``ros2 param`` without ros2cli: the ``rcl_interfaces`` parameter services of any node.

Values are written as ros2cli writes them (:func:`parameter_value`: YAML, ``0.5`` a double,
``[1.0, 2.0]`` a double array, ``[1, 2]`` an integer array, ``true`` a bool, anything else a
string) and printed as ``ros2 param get`` prints them (:func:`format_value`).
"""

from rcl_interfaces.msg import Parameter
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.msg import ParameterValue
from rclpy.parameter import get_parameter_value
from rclpy.parameter_client import AsyncParameterClient
import yaml

from ebf_identifier.core.errors import UserError

__all__ = ['TYPE_NAMES', 'describe_parameters', 'format_value', 'get_parameter',
           'list_parameters', 'parameter_value', 'set_parameter']

#: ``ros2 param list --param-type`` names of the parameter types
TYPE_NAMES = {
    ParameterType.PARAMETER_BOOL: 'boolean',
    ParameterType.PARAMETER_INTEGER: 'integer',
    ParameterType.PARAMETER_DOUBLE: 'double',
    ParameterType.PARAMETER_STRING: 'string',
    ParameterType.PARAMETER_BYTE_ARRAY: 'byte array',
    ParameterType.PARAMETER_BOOL_ARRAY: 'boolean array',
    ParameterType.PARAMETER_INTEGER_ARRAY: 'integer array',
    ParameterType.PARAMETER_DOUBLE_ARRAY: 'double array',
    ParameterType.PARAMETER_STRING_ARRAY: 'string array',
    ParameterType.PARAMETER_NOT_SET: 'not set',
}

#: ``ros2 param get``'s label and the field of ParameterValue holding the value, per type
_GET = {
    ParameterType.PARAMETER_BOOL: ('Boolean value is:', 'bool_value'),
    ParameterType.PARAMETER_INTEGER: ('Integer value is:', 'integer_value'),
    ParameterType.PARAMETER_DOUBLE: ('Double value is:', 'double_value'),
    ParameterType.PARAMETER_STRING: ('String value is:', 'string_value'),
    ParameterType.PARAMETER_BYTE_ARRAY: ('Byte values are:', 'byte_array_value'),
    ParameterType.PARAMETER_BOOL_ARRAY: ('Boolean values are:', 'bool_array_value'),
    ParameterType.PARAMETER_INTEGER_ARRAY: ('Integer values are:', 'integer_array_value'),
    ParameterType.PARAMETER_DOUBLE_ARRAY: ('Double values are:', 'double_array_value'),
    ParameterType.PARAMETER_STRING_ARRAY: ('String values are:', 'string_array_value'),
}


def parameter_value(text: str) -> ParameterValue:
    """``text`` as the ParameterValue ``ros2 param set`` sends (rclpy's YAML type guess).

    A list mixing types (``[1, 2.0]``) is sent as the string itself, as ros2cli does.

    :raises UserError: If ``text`` is not YAML that rclpy can guess a type for
        (e.g. an unclosed quote); ros2cli ends with a traceback there.
    """
    try:
        return get_parameter_value(text)
    except yaml.YAMLError as exc:
        detail = ' '.join(str(getattr(exc, 'problem', None) or exc).split())
        raise UserError(f'value {text!r}: not valid YAML ({detail})') from None


def format_value(value: ParameterValue, hide_type: bool = False) -> str:
    """The line ``ros2 param get`` prints, e.g. ``'Double value is: 0.5'``.

    Arrays of integers and doubles print as Python lists, as Jazzy's ros2cli prints them.
    """
    if value.type == ParameterType.PARAMETER_NOT_SET:
        return 'None' if hide_type else 'Parameter not set.'
    if value.type not in _GET:
        raise UserError(f"Unknown parameter type '{value.type}'")
    label, field = _GET[value.type]
    shown = getattr(value, field)
    if value.type in (ParameterType.PARAMETER_INTEGER_ARRAY,
                      ParameterType.PARAMETER_DOUBLE_ARRAY):
        shown = shown.tolist()
    return str(shown) if hide_type else f'{label} {shown}'


def _client(graph, node_name: str, timeout: float) -> AsyncParameterClient:
    client = AsyncParameterClient(graph.node, node_name)
    if not graph.spin_until(client.services_are_ready, timeout):
        raise UserError(f'node {node_name} offers no parameter services (waited {timeout:g} s)')
    return client


def _call(graph, future, node_name: str, timeout: float):
    if not graph.spin_until(future.done, timeout):
        raise UserError(f'node {node_name} did not answer a parameter call in {timeout:g} s')
    if future.result() is None:
        raise UserError(f'parameter call to {node_name} failed: {future.exception()}')
    return future.result()


def list_parameters(graph, node_name: str, prefixes=(), timeout: float = 5.0) -> list[str]:
    """Sorted names of the parameters of ``node_name`` (ListParameters)."""
    client = _client(graph, node_name, timeout)
    response = _call(graph, client.list_parameters(prefixes=list(prefixes)), node_name, timeout)
    return sorted(response.result.names)


def describe_parameters(graph, node_name: str, names, timeout: float = 5.0) -> list:
    """The ParameterDescriptors of ``names`` (DescribeParameters)."""
    client = _client(graph, node_name, timeout)
    return _call(graph, client.describe_parameters(list(names)), node_name,
                 timeout).descriptors


def get_parameter(graph, node_name: str, name: str,
                  timeout: float = 5.0) -> ParameterValue | None:
    """The value of one parameter (GetParameters); None if the node has no such parameter."""
    client = _client(graph, node_name, timeout)
    values = _call(graph, client.get_parameters([name]), node_name, timeout).values
    return values[0] if values else None


def set_parameter(graph, node_name: str, name: str, value: ParameterValue,
                  timeout: float = 5.0):
    """Set one parameter (SetParameters); the node's SetParametersResult (successful, reason)."""
    client = _client(graph, node_name, timeout)
    request = [Parameter(name=name, value=value)]
    return _call(graph, client.set_parameters(request), node_name, timeout).results[0]
