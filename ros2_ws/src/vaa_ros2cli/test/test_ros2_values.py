"""Pure helpers of the ``ros2`` command: YAML -> message, message -> text, rates, interfaces.

Real generated message classes are used (no ROS graph is needed for these).
"""

import importlib
import sys
import types

import numpy as np
import pytest
import yaml
from geometry_msgs.msg import PoseStamped, Twist
from rcl_interfaces.msg import ParameterDescriptor, ParameterType, ParameterValue
from sensor_msgs.msg import Imu
from shape_msgs.msg import SolidPrimitive
from std_msgs.msg import Byte, Float32, String, UInt8MultiArray
from type_description_interfaces.msg import FieldType
from visualization_msgs.msg import Marker

from vaa_msgs.msg import FsmCommand, TrajectorySetpoint
from vaa_ros2cli import formatting, interfaces, parsers, rates, values
from vaa_ros2cli.common import CliError, full_type_name, is_hidden, split_type

dispatcher = importlib.import_module('vaa_ros2cli.__main__')


def resolve(type_name):
    package, _, name = type_name.split('/')
    return getattr(importlib.import_module(f'{package}.msg'), name)


def fill(msg, text):
    return values.fill_message(msg, values.parse_values(text), resolve)


def field_error(msg, text):
    with pytest.raises(values.FieldError) as exc:
        fill(msg, text)
    assert '\n' not in str(exc.value)
    return exc.value


# --- YAML values -> message -------------------------------------------------------------

def test_nested_fields_are_set_and_omitted_fields_keep_their_defaults():
    msg = TrajectorySetpoint()
    assert fill(msg, '{mode: 1, position: {x: 1.0, y: 0.5, z: -1}, yaw_mode: 1}') == []
    assert (msg.mode, msg.yaw_mode) == (1, 1)
    assert (msg.position.x, msg.position.y, msg.position.z) == (1.0, 0.5, -1.0)
    assert isinstance(msg.position.z, float)
    assert msg.velocity.x == 0.0 and msg.yaw == 0.0


def test_an_unknown_field_is_an_error_naming_its_path_and_the_known_fields():
    error = field_error(TrajectorySetpoint(), '{position: {q: 1.0}}')
    assert error.path == 'position.q'
    assert str(error) == ("Failed to populate field 'position.q': geometry_msgs/msg/Vector3 "
                          "has no field 'q' (its fields: x, y, z)")


def test_a_misspelt_top_level_field_is_named():
    assert field_error(FsmCommand(), '{stat: 2}').path == 'stat'


def test_a_string_for_a_number_is_a_wrong_type_error():
    error = field_error(TrajectorySetpoint(), "{mode: 'one'}")
    assert error.path == 'mode'
    assert 'expects an integer (uint8)' in error.reason


def test_a_fractional_float_for_an_integer_field_is_refused():
    assert 'expects an integer' in field_error(FsmCommand(), '{state: 2.5}').reason


def test_a_boolean_is_not_accepted_as_a_number():
    assert field_error(FsmCommand(), '{state: true}').path == 'state'
    assert field_error(Twist(), '{linear: {x: false}}').path == 'linear.x'


def test_integers_outside_their_type_range_are_refused_with_the_range():
    error = field_error(FsmCommand(), '{state: 300}')
    assert error.reason == 'value 300 is out of range for uint8 [0, 255]'
    assert field_error(FsmCommand(), '{state: -1}').path == 'state'
    assert 'int32 [-2147483648, 2147483647]' in field_error(
        PoseStamped(), '{header: {stamp: {sec: 2147483648}}}').reason


def test_float32_range_is_checked_but_infinity_is_allowed():
    assert 'out of range for float' in field_error(Float32(), '{data: 1.0e39}').reason
    msg = Float32()
    fill(msg, '{data: .inf}')
    assert msg.data == float('inf')


def test_integers_and_yaml_exponent_strings_fill_float_fields():
    msg = Twist()
    fill(msg, "{linear: {x: 2, y: 1e-3, z: '-2.5'}}")
    assert (msg.linear.x, msg.linear.y, msg.linear.z) == (2.0, 0.001, -2.5)
    assert field_error(Twist(), "{linear: {x: fast}}").reason.startswith('expects a number')


def test_a_boolean_field_takes_only_true_or_false():
    assert 'expects true or false' in field_error(Marker(), '{frame_locked: 1}').reason
    msg = Marker()
    fill(msg, '{frame_locked: true}')
    assert msg.frame_locked is True


def test_a_string_field_refuses_a_number_and_suggests_quoting():
    error = field_error(String(), '{data: 123}')
    assert 'quote it' in error.reason
    msg = String()
    fill(msg, "{data: '123'}")
    assert msg.data == '123'


def test_bounded_strings_are_checked():
    error = field_error(FieldType(), '{nested_type_name: ' + 'a' * 256 + '}')
    assert error.reason.endswith('takes at most 255 characters, got 256')


def test_a_fixed_array_needs_exactly_its_size():
    error = field_error(Imu(), '{orientation_covariance: [1, 2, 3]}')
    assert error.reason == 'double[9] needs exactly 9 values, got 3'
    msg = Imu()
    fill(msg, '{orientation_covariance: [-1, 0, 0, 0, 0, 0, 0, 0, 0.5]}')
    assert isinstance(msg.orientation_covariance, np.ndarray)
    assert msg.orientation_covariance[0] == -1.0 and msg.orientation_covariance[8] == 0.5


def test_an_array_element_of_the_wrong_type_is_named_with_its_index():
    error = field_error(Imu(), '{orientation_covariance: [0, 0, x, 0, 0, 0, 0, 0, 0]}')
    assert error.path == 'orientation_covariance[2]'


def test_a_bounded_sequence_refuses_too_many_values():
    assert 'at most 3' in field_error(SolidPrimitive(), '{dimensions: [1, 2, 3, 4]}').reason
    msg = SolidPrimitive()
    fill(msg, '{dimensions: [1.0, 2.0]}')
    assert list(msg.dimensions) == [1.0, 2.0]


def test_sequences_of_messages_are_built_from_lists_of_mappings():
    msg = Marker()
    fill(msg, '{points: [{x: 1.0}, {y: 2.0}], colors: [{r: 0.5, a: 1.0}]}')
    assert [(p.x, p.y) for p in msg.points] == [(1.0, 0.0), (0.0, 2.0)]
    assert msg.colors[0].r == pytest.approx(0.5)
    assert field_error(Marker(), '{points: [{x: 1.0}, {q: 2.0}]}').path == 'points[1].q'
    assert 'expects a mapping' in field_error(Marker(), '{points: [3]}').reason


def test_a_bounded_sequence_of_messages_is_checked():
    msg = ParameterDescriptor()
    fill(msg, '{floating_point_range: [{from_value: 0.0, to_value: 1.0}]}')
    assert msg.floating_point_range[0].to_value == 1.0
    assert 'at most 1' in field_error(ParameterDescriptor(),
                                      '{floating_point_range: [{}, {}]}').reason


def test_a_list_for_a_scalar_and_a_scalar_for_a_list_are_refused():
    assert field_error(Twist(), '{linear: [1, 2, 3]}').reason.startswith('expects a mapping')
    assert field_error(Imu(), '{orientation_covariance: 3}').reason.startswith('expects a list')


def test_byte_fields_take_integers_0_to_255():
    msg = Byte()
    fill(msg, '{data: 7}')
    assert msg.data == b'\x07'
    assert 'out of range' in field_error(Byte(), '{data: 256}').reason
    array_msg = UInt8MultiArray()
    fill(array_msg, '{data: [1, 2, 255]}')
    assert list(array_msg.data) == [1, 2, 255]
    assert field_error(UInt8MultiArray(), '{data: [1, 256]}').path == 'data[1]'


def test_header_auto_and_stamp_now_are_returned_as_stamp_paths_and_set_later():
    msg = TrajectorySetpoint()
    assert fill(msg, '{header: auto, mode: 2}') == [('header', 'stamp')]
    assert msg.mode == 2
    values.set_stamps(msg, [('header', 'stamp')], 12, 345)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 345)
    pose = PoseStamped()
    assert fill(pose, '{header: {stamp: now, frame_id: map}}') == [('header', 'stamp')]
    assert pose.header.frame_id == 'map'


def test_header_given_something_else_hints_at_auto():
    error = field_error(PoseStamped(), '{header: now}')
    assert "or 'auto'" in error.reason


def test_the_values_text_must_be_a_yaml_mapping():
    with pytest.raises(values.ValuesError, match='dictionary in YAML format'):
        values.parse_values('[1, 2]')
    with pytest.raises(values.ValuesError, match='not valid YAML') as exc:
        values.parse_values('{state: [}')
    assert '\n' not in str(exc.value)
    assert values.parse_values('state: 2') == {'state': 2}


def test_the_generated_setter_check_also_becomes_a_field_error():
    # Imu.header is std_msgs/Header: a mapping of the wrong nested field type reaches the
    # nested fill, and every path stays named.
    assert field_error(Imu(), '{header: {frame_id: [1]}}').path == 'header.frame_id'


# --- message -> text -------------------------------------------------------------------

def test_yaml_output_is_block_style_in_field_order_like_ros2_topic_echo():
    msg = Twist()
    msg.linear.x = 2.0
    assert formatting.message_to_yaml(msg) == (
        'linear:\n  x: 2.0\n  y: 0.0\n  z: 0.0\nangular:\n  x: 0.0\n  y: 0.0\n  z: 0.0\n')


def test_arrays_print_as_yaml_lists_and_strings_quoted_when_empty():
    text = formatting.message_to_yaml(Imu(), truncate_length=128)
    data = yaml.safe_load(text)
    assert data['orientation_covariance'] == [0.0] * 9
    assert "frame_id: ''" in text
    assert text.index('header:') < text.index('orientation:') < text.index('linear_acc')


def test_no_arr_and_no_str_abbreviate_like_ros2cli():
    text = formatting.message_to_yaml(Imu(), no_arr=True, no_str=True)
    assert "orientation_covariance: '<array type: double[9]>'" in text
    assert "frame_id: '<string length: <0>>'" in text
    marker = Marker()
    marker.points = [marker.pose.position] * 2
    assert formatting.to_plain(marker, no_arr=True)['points'] == (
        '<sequence type: geometry_msgs/msg/Point, length: 2>')


def test_long_arrays_and_strings_are_truncated_with_an_ellipsis():
    msg = UInt8MultiArray(data=list(range(10)))
    assert formatting.to_plain(msg, truncate_length=3)['data'] == [0, 1, 2, '...']
    assert formatting.to_plain(String(data='abcdef'), truncate_length=2) == {'data': 'ab...'}


def test_flow_style_puts_the_message_on_one_line():
    text = formatting.message_to_yaml(FsmCommand(state=2), flow_style=True)
    assert text == ("{header: {stamp: {sec: 0, nanosec: 0}, frame_id: ''}, state: 2, "
                    "source: ''}\n")


def test_csv_lists_every_leaf_in_order():
    msg = Twist()
    msg.linear.x = 1.5
    msg.angular.z = -1.0
    assert formatting.message_to_csv(msg) == '1.5,0.0,0.0,0.0,0.0,-1.0'
    assert formatting.message_to_csv(FsmCommand(state=2, source='me')) == '0,0,,2,me'


def test_field_selection_follows_dotted_names():
    msg = TrajectorySetpoint()
    msg.position.y = 4.0
    assert formatting.field_value(msg, ['position', 'y']) == 4.0
    with pytest.raises(AttributeError, match="no field 'w'"):
        formatting.field_value(msg, ['position', 'w'])


def test_hz_text_has_the_ros2cli_layout():
    assert formatting.hz_text(199.9961, 0.0049, 0.0051, 0.000123, 201) == (
        'average rate: 199.996\n\tmin: 0.005s max: 0.005s std dev: 0.00012s window: 201')


def test_parameter_values_print_with_the_ros2_param_get_labels():
    double = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=1.5)
    assert formatting.parameter_text(double) == 'Double value is: 1.5'
    assert formatting.parameter_text(double, hide_type=True) == '1.5'
    integer = ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=3)
    assert formatting.parameter_text(integer) == 'Integer value is: 3'
    flag = ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=True)
    assert formatting.parameter_text(flag) == 'Boolean value is: True'
    text = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value='x')
    assert formatting.parameter_text(text) == 'String value is: x'
    assert formatting.parameter_text(ParameterValue()) == 'Parameter not set.'


# --- rates -------------------------------------------------------------------------------

def test_rate_window_reports_once_a_second_of_receptions():
    window = rates.RateWindow()
    reports = []
    for i in range(1001):
        window.add(i * 5_000_000)  # 200 Hz for 5 s
        report = window.report()
        if report:
            reports.append(report)
    assert len(reports) == 4  # at 1.005, 2.005, 3.005, 4.005 s: the first message starts it
    assert reports[-1].rate == pytest.approx(200.0)
    assert reports[-1].min_delta == pytest.approx(0.005)
    assert reports[-1].std_dev == pytest.approx(0.0, abs=1e-12)
    assert reports[-1].window == 801  # intervals received by the last report


def test_rate_window_keeps_only_the_last_intervals_and_resets_when_time_goes_back():
    window = rates.RateWindow(window_size=10)
    for i in range(50):
        window.add(i * 10_000_000)
    assert len(window.intervals) == 10
    window.add(5)  # clock restarted
    assert window.report() is None and len(window.intervals) == 0
    with pytest.raises(ValueError):
        rates.RateWindow(0)


# --- names, interfaces, grammar ------------------------------------------------------------

def test_type_strings_accept_both_ros2_forms():
    assert split_type('geometry_msgs/msg/Twist') == ('geometry_msgs', 'msg', 'Twist')
    assert full_type_name('geometry_msgs/Twist') == 'geometry_msgs/msg/Twist'
    with pytest.raises(CliError, match="Invalid type 'Twist'"):
        split_type('Twist')
    assert is_hidden('/_ros2cli_12') and is_hidden('/a/_b') and not is_hidden('/uav/imu')


def test_interface_show_expands_nested_types_with_tabs_like_jazzy():
    assert interfaces.show_lines('geometry_msgs/msg/PoseStamped') == [
        '# A Pose with reference coordinate frame and timestamp',
        '',
        'std_msgs/Header header',
        '\tbuiltin_interfaces/Time stamp',
        '\t\tint32 sec',
        '\t\tuint32 nanosec',
        '\tstring frame_id',
        'Pose pose',
        '\tPoint position',
        '\t\tfloat64 x',
        '\t\tfloat64 y',
        '\t\tfloat64 z',
        '\tQuaternion orientation',
        '\t\tfloat64 x 0',
        '\t\tfloat64 y 0',
        '\t\tfloat64 z 0',
        '\t\tfloat64 w 1',
    ]


def test_interface_show_keeps_top_level_comments_and_constants_unless_asked_not_to():
    lines = interfaces.show_lines('vaa_msgs/msg/TrajectorySetpoint')
    assert 'uint8 MODE_POSITION=1            # track `position`' in lines
    assert lines[0].startswith('# A setpoint')
    bare = interfaces.show_lines('vaa_msgs/msg/TrajectorySetpoint', no_comments=True)
    assert 'uint8 MODE_POSITION=1' in bare and not any(line.startswith('#') for line in bare)
    assert '' not in bare


def test_interface_definition_lines_are_classified():
    assert interfaces.nested_type('Vector3  linear', 'geometry_msgs') == \
        'geometry_msgs/msg/Vector3'
    assert interfaces.nested_type('geometry_msgs/Point[] points  # p', 'x') == \
        'geometry_msgs/msg/Point'
    assert interfaces.nested_type('float64[9] covariance', 'x') is None
    assert interfaces.nested_type('string<=10 name', 'x') is None
    assert interfaces.nested_type('uint8 MODE=1', 'x') is None
    assert interfaces.nested_type('# Header header', 'x') is None
    assert interfaces.strip_comment('string S="a#b"  # c') == 'string S="a#b"'


def test_unknown_interfaces_are_one_line_errors():
    with pytest.raises(CliError, match="Unknown package 'no_such_pkg'"):
        interfaces.show_lines('no_such_pkg/msg/X')
    with pytest.raises(CliError, match="Could not find the interface 'vaa_msgs/msg/Nope'"):
        interfaces.show_lines('vaa_msgs/msg/Nope')


def test_the_installed_interfaces_are_listed_from_the_ament_index():
    found = interfaces.interfaces_by_package()
    assert 'msg/TrajectorySetpoint' in found['vaa_msgs']
    assert 'srv/SetBool' in found['std_srvs']


def test_pub_grammar_and_defaults_match_ros2cli():
    args = parsers.build_parser().parse_args(
        ['topic', 'pub', '-1', '/gs/fsm/command', 'vaa_msgs/msg/FsmCommand', '{state: 2}'])
    assert (args.once, args.times, args.rate, args.print) == (True, 0, 1.0, 1)
    assert args.wait_matching_subscriptions is None and args.keep_alive == 0.1
    assert args.qos_profile == 'default' and args.handler == 'ros_topic:pub'
    default = parsers.build_parser().parse_args(['topic', 'pub', '/t', 'std_msgs/msg/Empty'])
    assert default.values == '{}'
    with pytest.raises(SystemExit):
        parsers.build_parser().parse_args(['topic', 'pub', '-1', '-t', '3', '/t', 'a/msg/B'])


def test_echo_defaults_match_ros2cli():
    args = parsers.build_parser().parse_args(['topic', 'echo', '/x'])
    assert args.qos_profile == 'sensor_data' and args.truncate_length == 128
    assert args.message_type is None and not args.once and args.timeout is None


# --- dispatcher ----------------------------------------------------------------------------

def test_bag_is_handed_every_argument_after_bag(monkeypatch):
    received = []
    fake = types.ModuleType('vaa_test_fake_bag')
    fake.main = lambda argv: received.append(argv) or 7
    monkeypatch.setitem(sys.modules, 'vaa_test_fake_bag', fake)
    monkeypatch.setattr(dispatcher, 'BAG_MODULE', 'vaa_test_fake_bag')
    assert dispatcher.main(['bag', 'info', '/tmp/b', '--help']) == 7
    assert received == [['info', '/tmp/b', '--help']]


def test_bag_without_its_module_is_a_one_line_error(monkeypatch, capsys):
    monkeypatch.setattr(dispatcher, 'BAG_MODULE', 'vaa_tools.no_such_bag_module')
    assert dispatcher.main(['bag', 'info', '/tmp/b']) == 1
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'ros2 bag: not available' in err


def test_a_cli_error_is_one_line_on_stderr_with_exit_code_1(capsys):
    assert dispatcher.main(['interface', 'show', 'no_such_pkg/msg/X']) == 1
    captured = capsys.readouterr()
    assert captured.err == "Unknown package 'no_such_pkg'\n" and captured.out == ''
