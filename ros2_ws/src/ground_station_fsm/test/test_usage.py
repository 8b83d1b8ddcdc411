"""The node's --help text."""

from ground_station_fsm.usage import NODE_PARAMETERS, usage_text


def test_the_usage_lists_the_parameters_and_the_states():
    text = usage_text()
    assert text.startswith('The ``ground_station_fsm`` node')
    assert '  setpoint_rate (default 50.0, 5..200): [Hz] /gs/setpoint rate' in text
    assert '  waypoint_file (default ""): YAML waypoints' in text
    assert '  terminal (default true): read commands from stdin' in text
    assert 'States:' in text and 'hover_height' in text


def test_every_row_of_the_nodes_own_parameter_table_is_in_the_usage():
    text = usage_text()
    for name, *_ in NODE_PARAMETERS:
        assert f'\n  {name} (default ' in text
