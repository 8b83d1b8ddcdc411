"""The phone page's address: the token in the fragment, a free port, the banner's lines."""

from __future__ import annotations

import socket

from ground_station_fsm import banner
from ground_station_fsm.phone_page import main, page_url, port_free, qr_text


def test_the_token_travels_in_the_fragment_and_is_quoted():
    assert page_url('127.0.0.1', 8765, token='a b/c') == 'http://127.0.0.1:8765/#token=a%20b%2Fc'
    assert page_url('127.0.0.1', 8765, tls=True) == 'https://127.0.0.1:8765/'
    assert page_url('::1', 9000) == 'http://[::1]:9000/'


def test_listening_everywhere_shows_an_address_a_phone_can_reach():
    url = page_url('0.0.0.0', 8765)
    assert url.startswith('http://') and '0.0.0.0' not in url


def test_free_port_skips_a_taken_port_and_an_exact_taken_port_is_exit_2(capsys):
    with socket.socket() as taken:
        taken.bind(('127.0.0.1', 0))
        taken.listen()
        port = taken.getsockname()[1]
        assert not port_free('127.0.0.1', port)
        assert main(['free-port', '127.0.0.1', '--exact', str(port)]) == 2
        assert '--phone-port' in capsys.readouterr().err
    assert main(['free-port', '127.0.0.1']) == 0
    chosen = int(capsys.readouterr().out)
    assert 8765 <= chosen <= 8785


def test_the_banner_shows_the_url_with_the_token_and_a_qr_code_when_asked():
    url = page_url('127.0.0.1', 8765, token='tok12345')
    lines = banner.phone_lines(url, '127.0.0.1', qr=True)
    assert f'Phone: open {url}' in lines
    assert any('--phone-host 0.0.0.0' in line for line in lines)
    code = qr_text(url)
    assert code and all(line in lines for line in code.rstrip('\n').split('\n')[:3])
    assert banner.phone_lines(url, '0.0.0.0', qr=False)[-1].startswith('  Listening on 0.0.0.0')
    text = banner.text('hover', phone=lines)
    assert 'phone_bridge' in text and url in text
