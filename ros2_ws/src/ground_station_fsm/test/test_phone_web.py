"""The phone bridge's web-side rules and its configuration files."""

import pytest

from ground_station_fsm import phone_web as web
from ground_station_fsm.phone_server import (
    BridgeConfigError,
    load_pages,
    read_token,
    ssl_context,
)


def test_the_websocket_origin_must_be_the_pages_own_or_an_allowed_one():
    assert web.origin_allowed('http://127.0.0.1:8765', '127.0.0.1:8765', False, [])
    assert web.origin_allowed('http://127.0.0.1:8765/', '127.0.0.1:8765', False, [])
    assert not web.origin_allowed('http://127.0.0.1:8765', '127.0.0.1:8765', True, [])
    assert web.origin_allowed('https://127.0.0.1:8765', '127.0.0.1:8765', True, [])
    assert not web.origin_allowed('http://evil.example', '127.0.0.1:8765', False, [])
    assert web.origin_allowed('https://192.168.1.5:8765', None, False,
                              web.clean_origins(['https://192.168.1.5:8765/', '']))


def test_a_token_is_8_to_128_printable_characters():
    assert web.token_problem('abcdefgh') is None
    assert web.token_problem('short') is not None
    assert web.token_problem('x' * 129) is not None
    assert web.token_problem('abcdefg\x07h') is not None


def test_the_ticker_runs_at_the_command_rate_with_a_pilot_else_at_the_state_rate_or_idles():
    assert web.tick_period(True, True, 20.0, 0.1) == 0.05
    assert web.tick_period(False, True, 20.0, 0.1) == 0.1
    assert web.tick_period(False, False, 20.0, 0.1) == web.IDLE_TICK_S


def test_the_counters_are_logged_only_when_they_moved_and_are_not_all_zero():
    assert web.counters_text((0, 0, 0), (1, 0, 0)) is None
    assert web.counters_text((2, 1, 0), (2, 1, 0)) is None
    assert web.counters_text((3, 1, 4), (2, 1, 0)).startswith(
        'phone clients: 3 message(s) over the rate limit dropped, 1 invalid refused, 4 state(s)')


def test_telemetry_stays_subscribed_for_10_s_after_the_last_client_left():
    assert web.telemetry_wanted(1, False, 5.0, 6.0) == (True, None)
    assert web.telemetry_wanted(0, True, None, 100.0) == (True, 100.0)
    assert web.telemetry_wanted(0, True, 100.0, 109.9) == (True, 100.0)
    assert web.telemetry_wanted(0, True, 100.0, 110.0) == (False, 100.0)
    assert web.telemetry_wanted(0, False, 100.0, 101.0) == (False, 100.0)


def test_a_token_file_is_read_stripped_and_checked(tmp_path):
    path = tmp_path / 'token'
    path.write_text('  s3cret-token\n', encoding='utf-8')
    assert read_token(str(path)) == 's3cret-token'
    path.write_text('short', encoding='utf-8')
    with pytest.raises(BridgeConfigError, match='printable characters'):
        read_token(str(path))
    with pytest.raises(BridgeConfigError, match='token_file'):
        read_token(str(tmp_path / 'missing'))


def test_tls_needs_both_the_certificate_and_the_key():
    assert ssl_context('', '') is None
    with pytest.raises(BridgeConfigError, match='go together'):
        ssl_context('cert.pem', '')


def test_the_page_is_its_three_files_and_the_root_is_index_html(tmp_path):
    for name in web.WEB_FILES:
        (tmp_path / name).write_text(name, encoding='utf-8')
    pages = load_pages(tmp_path)
    assert pages['/'] == pages['/index.html'] == (b'index.html', 'text/html; charset=utf-8')
    assert set(pages) == {'/', '/index.html', '/app.js', '/style.css'}
    (tmp_path / 'app.js').unlink()
    with pytest.raises(BridgeConfigError, match='app.js is missing'):
        load_pages(tmp_path)


def parameter_values(**changes):
    from ground_station_fsm import phone_core as core
    from ground_station_fsm.phone_server import SERVER_PARAMETERS

    return {**{row[0]: row[1] for row in SERVER_PARAMETERS + core.PARAMETERS}, **changes}


def web_root(tmp_path):
    for name in web.WEB_FILES:
        (tmp_path / name).write_text(name, encoding='utf-8')
    return tmp_path


def never_installed():
    raise AssertionError('the installed web root must not be asked for')


def test_every_rule_parameter_has_a_row_with_its_text_default_and_range():
    from dataclasses import fields

    from ground_station_fsm import phone_core as core
    from ground_station_fsm import phone_protocol as proto

    rows = {row[0]: row for row in core.PARAMETERS}
    for kind in (proto.PhoneMapping, core.BridgeParams):
        for f in fields(kind):
            name, default, text, low, high = rows[f.name]
            assert default == f.default and text and (low, high) == kind.RANGES[name]


def test_the_parameters_make_the_core_the_token_and_the_server_config(tmp_path):
    from ground_station_fsm.phone_server import configure

    token_file = tmp_path / 'token'
    token_file.write_text('paired-token-1\n', encoding='utf-8')
    bridge = configure(parameter_values(token_file=str(token_file), port=0, max_speed=2.5,
                                        max_clients=3, web_root=str(web_root(tmp_path))),
                       ['https://phone.local:8765/', ''], never_installed)
    assert bridge.token == 'paired-token-1' and bridge.token_file == str(token_file)
    assert bridge.core.mapping.max_speed == 2.5 and bridge.core.params.max_clients == 3
    assert bridge.config.allowed_origins == ['https://phone.local:8765']
    assert bridge.config.port == 0 and bridge.config.ssl is None
    assert set(bridge.config.pages) == {'/', '/index.html', '/app.js', '/style.css'}


def test_without_a_token_file_a_token_is_drawn_and_the_installed_page_is_served(tmp_path):
    from ground_station_fsm.phone_server import configure

    bridge = configure(parameter_values(), [], lambda: web_root(tmp_path))
    assert bridge.token_file == '' and web.token_problem(bridge.token) is None
    assert configure(parameter_values(), [], lambda: tmp_path).token != bridge.token


def test_a_parameter_that_cannot_work_is_a_config_error_naming_it(tmp_path):
    from ground_station_fsm.phone_server import configure

    root = str(web_root(tmp_path))
    with pytest.raises(BridgeConfigError, match='full_tilt'):
        configure(parameter_values(web_root=root, deadzone=0.4, full_tilt=0.3), [],
                  never_installed)
    with pytest.raises(BridgeConfigError, match='tls_cert and tls_key go together'):
        configure(parameter_values(web_root=root, tls_cert='cert.pem'), [], never_installed)
