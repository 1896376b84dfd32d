"""What ``ebf_identifier ros`` prints, without a graph: message YAML, rates, parameter values.

The formats are ros2cli's (Jazzy): ``ros2 topic echo`` (rosidl_runtime_py's
``message_to_yaml``), ``ros2 topic hz``, ``ros2 param set`` (rclpy's
``get_parameter_value``, which is what it calls) and ``ros2 param get``.
"""

import array

import pytest
import yaml

from ebf_identifier.io.bag import BagWriter
from ebf_identifier.cli import main as cli_main
from ebf_identifier.core.errors import UserError
from ebf_identifier.ros.cli.text import format_rate
from ebf_identifier.ros.cli.text import message_to_yaml
from ebf_identifier.ros.cli.text import RateWindow
from ebf_identifier.ros.cli.text import select_field


def test_yaml_of_a_nested_message_is_block_style_in_field_order():
    from std_msgs.msg import Header
    from builtin_interfaces.msg import Time
    header = Header(stamp=Time(sec=12, nanosec=500), frame_id='spring')
    assert message_to_yaml(header) == 'stamp:\n  sec: 12\n  nanosec: 500\nframe_id: spring\n'


def test_yaml_of_sequences_of_messages_and_floats_round_trips():
    from diagnostic_msgs.msg import DiagnosticArray
    from diagnostic_msgs.msg import DiagnosticStatus
    from diagnostic_msgs.msg import KeyValue
    from ebf_identifier_msgs.msg import IdentifierEstimate
    status = DiagnosticStatus(level=DiagnosticStatus.WARN, name='identifier: identifier',
                              message='3 samples missed',
                              values=[KeyValue(key='gains_revision', value='2')])
    text = message_to_yaml(DiagnosticArray(status=[status]))
    doc = yaml.safe_load(text)
    assert list(doc) == ['header', 'status']
    assert doc['status'][0]['values'] == [{'key': 'gains_revision', 'value': '2'}]
    assert doc['status'][0]['name'] == 'identifier: identifier'
    est = IdentifierEstimate(index=7, n=2, m=1, g=[0.0, 1.0, -1.25, -5.0], h=[0.0, 1.0])
    doc = yaml.safe_load(message_to_yaml(est))
    assert list(doc) == list(est.get_fields_and_field_types())
    assert doc['g'] == [0.0, 1.0, -1.25, -5.0] and doc['index'] == 7
    assert '- -1.25\n' in message_to_yaml(est)            # block style, one element a line


def test_long_sequences_and_strings_are_cut_at_the_truncate_length():
    from std_msgs.msg import Float64MultiArray
    from std_msgs.msg import String
    msg = Float64MultiArray(data=[float(i) for i in range(200)])
    cut = yaml.safe_load(message_to_yaml(msg))['data']
    assert cut == [float(i) for i in range(128)] + ['...']
    assert yaml.safe_load(message_to_yaml(msg, truncate_length=None))['data'] == msg.data.tolist()
    assert message_to_yaml(String(data='x' * 130), truncate_length=4) == "data: xxxx...\n"


def test_field_selects_sub_messages_and_names_a_missing_one():
    from ebf_identifier_msgs.msg import IdentifierEstimate
    est = IdentifierEstimate(gains_revision=3)
    est.header.stamp.sec = 4
    assert select_field(est, ['header', 'stamp', 'sec']) == 4
    assert isinstance(select_field(est, ['g']), array.array)
    with pytest.raises(AttributeError, match="no field 'nope'"):
        select_field(est, ['header', 'nope'])


def test_rate_of_regular_intervals_and_its_two_lines():
    window = RateWindow(window=5)
    for k in range(20):
        window.add(1_000_000_000 + k * 100_000_000)     # every 0.1 s
    rate, low, high, std, n = window.stats()
    assert (round(rate, 9), low, high, std, n) == (10.0, 0.1, 0.1, 0.0, 5)
    assert format_rate(window.stats()) == ('average rate: 10.000\n\tmin: 0.100s max: 0.100s '
                                           'std dev: 0.00000s window: 5')


def test_rate_statistics_are_those_of_the_intervals():
    window = RateWindow()
    for t in (0, 100, 300, 600):                         # intervals 100, 200, 300 ns
        window.add(t)
    rate, low, high, std, n = window.stats()
    assert n == 3 and low == pytest.approx(100e-9) and high == pytest.approx(300e-9)
    assert rate == pytest.approx(1e9 / 200) and std == pytest.approx((20000 / 3) ** 0.5 * 1e-9)


def test_rate_is_reported_once_a_second_of_receive_time_and_starts_over_on_a_reset():
    window = RateWindow()
    reports = []
    for k in range(1, 36):                               # 3.5 s at 10 Hz
        window.add(k * 100_000_000)
        if window.report() is not None:
            reports.append(k)
    assert reports == [12, 22, 32]                       # the first second only starts the count
    window.add(5)                                        # the clock went back
    assert window.stats() is None and window.report() is None


@pytest.mark.parametrize('text, kind, value', [
    ('0.5', 'PARAMETER_DOUBLE', 0.5),
    ('2', 'PARAMETER_INTEGER', 2),
    ('true', 'PARAMETER_BOOL', True),
    ('[0.0, 0.0, 50.0, 100.0]', 'PARAMETER_DOUBLE_ARRAY', [0.0, 0.0, 50.0, 100.0]),
    ('[0, 0, 50, 100]', 'PARAMETER_INTEGER_ARRAY', [0, 0, 50, 100]),
    ('[g21, g22]', 'PARAMETER_STRING_ARRAY', ['g21', 'g22']),
    ('[1, 2.0]', 'PARAMETER_STRING', '[1, 2.0]'),      # mixed: the text itself, as ros2cli
    ('hello', 'PARAMETER_STRING', 'hello'),
    ("'0.5'", 'PARAMETER_STRING', '0.5'),
    ('', 'PARAMETER_STRING', ''),
], ids=['double', 'integer', 'bool', 'double-array', 'integer-array', 'string-array', 'mixed',
        'string', 'quoted', 'empty'])
def test_values_are_typed_as_ros2_param_set_types_them(text, kind, value):
    from rcl_interfaces.msg import ParameterType
    from rclpy.parameter import parameter_value_to_python
    from ebf_identifier.ros.cli.params import parameter_value
    parsed = parameter_value(text)
    assert parsed.type == getattr(ParameterType, kind)
    assert parameter_value_to_python(parsed) == value


def test_a_value_that_is_not_yaml_is_one_line_naming_it():
    from ebf_identifier.ros.cli.params import parameter_value
    with pytest.raises(UserError, match=r"value \"'unclosed\": not valid YAML"):
        parameter_value("'unclosed")


@pytest.mark.parametrize('text, line', [
    ('0.5', 'Double value is: 0.5'),
    ('hello', 'String value is: hello'),
    ('false', 'Boolean value is: False'),
    ('7', 'Integer value is: 7'),
    ('[1.0, 2.5]', 'Double values are: [1.0, 2.5]'),
    ('[1, 2]', 'Integer values are: [1, 2]'),
    ('[a, b]', "String values are: ['a', 'b']"),
], ids=['double', 'string', 'bool', 'integer', 'doubles', 'integers', 'strings'])
def test_get_prints_what_ros2_param_get_prints(text, line):
    from ebf_identifier.ros.cli.params import format_value
    from ebf_identifier.ros.cli.params import parameter_value
    assert format_value(parameter_value(text)) == line
    assert format_value(parameter_value(text), hide_type=True) == line.split(': ', 1)[1]


def test_bag_info_is_info(tmp_path, capsys):
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String
    bag = tmp_path / 'bag'
    with BagWriter(bag) as writer:
        writer.add_topic('/chatter', 'std_msgs/msg/String', [])
        for i in range(3):
            writer.write('/chatter', serialize_message(String(data=f'{i}')), 10 + i, 10 + i)
    assert cli_main(['info', str(bag)]) == 0
    info = capsys.readouterr().out
    assert cli_main(['ros', 'bag', 'info', str(bag)]) == 0
    assert capsys.readouterr().out == info and '/chatter' in info
