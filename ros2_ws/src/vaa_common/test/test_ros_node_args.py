"""What every node does with the arguments before ``--ros-args``: --help, or an error."""

from vaa_common.ros_node import default_usage, own_arguments


def test_help_before_ros_args_asks_for_the_usage_and_ros_arguments_are_left_to_ros():
    assert own_arguments('n', ['--help']) == (True, None)
    assert own_arguments('n', ['-h', '--ros-args', '-p', 'terminal:=false']) == (True, None)
    assert own_arguments('n', ['--ros-args', '-p', 'x:=1']) == (False, None)
    assert own_arguments('n', ['--ros-args', '-p', 'help:=--help']) == (False, None)
    assert own_arguments('n', []) == (False, None)


def test_an_unknown_argument_before_ros_args_is_an_error_naming_it_only_when_strict():
    show, error = own_arguments('fsm', ['--fast', '--ros-args'], strict=True)
    assert not show and error.startswith("fsm: unknown argument '--fast'")
    assert own_arguments('fsm', ['--fast', '--ros-args']) == (False, None)


class DocumentedNode:
    """A node that says what it publishes."""


def test_the_default_usage_is_the_node_modules_docstring_and_how_to_list_parameters():
    text = default_usage(DocumentedNode, 'demo')
    assert text.startswith(__doc__.strip())
    assert 'ros2 param list /demo' in text and 'ros2 param describe /demo NAME' in text
