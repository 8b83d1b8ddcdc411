"""The node's own command-line arguments and its --help text."""

from ground_station_fsm.usage import own_arguments, usage_text


def test_help_before_ros_args_asks_for_the_usage_and_ros_arguments_are_left_to_ros():
    assert own_arguments(['--help']) == (True, None)
    assert own_arguments(['-h', '--ros-args', '-p', 'terminal:=false']) == (True, None)
    assert own_arguments(['--ros-args', '-p', 'x:=1']) == (False, None)
    assert own_arguments([]) == (False, None)


def test_an_unknown_argument_before_ros_args_is_an_error_naming_it():
    show, error = own_arguments(['--fast', '--ros-args'])
    assert not show and "unknown argument '--fast'" in error


def test_the_usage_lists_the_parameters_and_the_states():
    text = usage_text()
    assert text.startswith('The ``ground_station_fsm`` node')
    assert '  setpoint_rate (default 50.0, 5..200): [Hz]' in text
    assert 'States:' in text and 'hover_height' in text
