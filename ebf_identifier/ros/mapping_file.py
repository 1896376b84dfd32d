"""Mapping files and the ROS side of a mapping: reading the file, the installed types' fields,
and the ``PlantDescription`` of a mapped system.

The core (:mod:`ebf_identifier.core.mapping`) validates the parameters; this module reads them
from a ROS 2 parameter file (the same reader as scenarios), asks rosidl for the fields of an
installed message type (:func:`installed_fields`: ``get_fields_and_field_types()`` of the
generated class), and says what the ``topic_adapter`` publishes about the system
(:func:`mapping_description_msg`). Importing it needs the message packages, not rclpy.
"""

import importlib

from ebf_identifier_msgs.msg import PlantDescription

from ebf_identifier.ros.conversions import stamp_from_ns
from ebf_identifier.core.mapping import Mapping
from ebf_identifier.core.mapping import mapping_from_parameters
from ebf_identifier.core.mapping import normalise_type
from ebf_identifier.core.errors import ConfigError
from ebf_identifier.io.scenario_file import parse_parameter_file
from ebf_identifier.io.scenario_file import to_yaml

__all__ = ['PLANT', 'has_header', 'installed_class', 'installed_fields', 'load_mapping',
           'mapping_description_msg', 'time_sources']

#: ``PlantDescription.plant`` of a mapped system.
PLANT = 'topics'


def load_mapping(path) -> Mapping:
    """Read and validate a mapping file (a ROS 2 parameter file, see core.mapping).

    :raises ConfigError: naming the file and the parameter.
    """
    flat = parse_parameter_file(path)
    try:
        return mapping_from_parameters(flat)
    except ConfigError as exc:
        raise exc.at(str(path)) from None


def installed_class(type_name: str):
    """The generated Python class of ``pkg/msg/Type``.

    :raises LookupError: its package is not importable here (not installed or sourced).
    """
    pkg, kind, name = normalise_type(type_name).split('/')
    try:
        return getattr(importlib.import_module(f'{pkg}.{kind}'), name)
    except (ImportError, AttributeError):
        raise LookupError(type_name) from None


def installed_fields(type_name: str) -> dict:
    """``{field: rosidl field type}`` of an installed message type (for core check_path).

    :raises LookupError: the type is not installed here.
    """
    return dict(installed_class(type_name).get_fields_and_field_types())


def has_header(fields: dict) -> bool:
    """Whether a type with these fields has a ``std_msgs/Header header``."""
    return fields.get('header') in ('std_msgs/Header', 'std_msgs/msg/Header')


def time_sources(mapping: Mapping, fields_of) -> list[str]:
    """Per signal (states then inputs), where its time comes from, as the description says it.

    ``'header.stamp of /topic'`` where ``mapping.time`` is ``auto`` and the type has a
    header, else ``'receive time of /topic'``.
    """
    out = []
    for s in mapping.signals:
        header = mapping.time == 'auto' and has_header(fields_of(s.type))
        out.append(f'{"header.stamp" if header else "receive time"} of {s.topic}')
    return out


def mapping_description_msg(mapping: Mapping, x_ref, u_ref, sources,
                            run_id: int = 0) -> PlantDescription:
    """The latched description of a mapped system: names, units, reference, dt, time sources.

    ``run_id``: the adapter's run (drawn at its start, set in every sample too; 0: unspecified).

    ``a``, ``b`` are empty (no linear model is known), ``duration`` is 0 (open-ended).
    """
    msg = PlantDescription()
    msg.header.stamp = stamp_from_ns(0)
    msg.header.frame_id = mapping.name
    msg.scenario = mapping.name
    msg.plant = PLANT
    msg.n, msg.m = mapping.n, mapping.m
    msg.state_names = [s.name for s in mapping.states]
    msg.state_units = [s.unit for s in mapping.states]
    msg.input_names = [s.name for s in mapping.inputs]
    msg.input_units = [s.unit for s in mapping.inputs]
    msg.x_ref = [float(v) for v in x_ref]
    msg.u_ref = [float(v) for v in u_ref]
    msg.dt_ns = int(mapping.dt_ns)
    msg.dt = mapping.dt                  # s, for readers of the field before dt_ns
    msg.duration = 0.0
    msg.parameter_names = ['staleness', 'reference_seconds']
    msg.parameter_values = [float(mapping.staleness), float(mapping.reference_seconds)]
    msg.scenario_yaml = to_yaml(mapping.parameters)
    msg.time_sources = list(sources)
    msg.run_id = int(run_id)
    return msg
