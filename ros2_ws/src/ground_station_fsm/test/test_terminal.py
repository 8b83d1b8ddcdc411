"""The terminal's line syntax, the state table text and docs/GROUND_STATION.md agree."""

from __future__ import annotations

import random
import re
import string
from pathlib import Path

import pytest

from ground_station_fsm import states as st
from ground_station_fsm import terminal as term
from ground_station_fsm.machine import PARAMETERS
from ground_station_fsm.terminal import (
    Error,
    Help,
    Nothing,
    Quit,
    Request,
    Sleep,
    confirmed,
    parse_line,
    prompt,
)

DOC = Path(__file__).resolve().parents[4] / 'docs' / 'GROUND_STATION.md'


@pytest.mark.parametrize('line, command', [
    ('7', Request(7)), ('  2 \n', Request(2)), ('0', Request(0)), ('99', Request(99)),
    ('07', Request(7)), ('42', Request(42)), ('7  # figure-eight', Request(7)),
    ('help', Help()), ('HELP', Help()), ('?', Help()), ('h', Help()),
    ('q', Quit()), ('quit', Quit()), ('Exit', Quit()),
    ('sleep 5', Sleep(5.0)), ('sleep 0.5', Sleep(0.5)), ('SLEEP 0', Sleep(0.0)),
    ('', Nothing()), ('   ', Nothing()), ('# a comment', Nothing()), ('\n', Nothing()),
])
def test_a_line_becomes_its_command(line, command):
    assert parse_line(line) == command


@pytest.mark.parametrize('line, words', [
    ('100', '0-99'), ('255', '0-99'), ('-1', 'plain integer'), ('+7', 'plain integer'),
    ('7 2', 'plain integer'), ('seven', 'not a command'), ('7.0', 'not a command'),
    ('sleep', 'one number'), ('sleep x', 'not a number'), ('sleep -1', '0 to 3600'),
    ('sleep nan', '0 to 3600'), ('sleep inf', '0 to 3600'), ('sleep 1 2', 'one number'),
    ('q now', 'not a command'), ('٣', 'plain integer'),
])
def test_a_bad_line_is_an_error_saying_what_is_expected(line, words):
    command = parse_line(line)
    assert isinstance(command, Error)
    assert words in command.message
    assert '\n' not in command.message


def test_the_parser_never_raises_on_arbitrary_input():
    rng = random.Random(6)
    alphabet = string.printable + 'é٣\x00\x7f'
    for _ in range(3000):
        line = ''.join(rng.choice(alphabet) for _ in range(rng.randint(0, 12)))
        assert isinstance(parse_line(line), Request | Help | Quit | Sleep | Nothing | Error)
    assert isinstance(parse_line(None), Error)      # type: ignore[arg-type]
    assert isinstance(parse_line(b'7'), Error)      # type: ignore[arg-type]


def test_the_prompt_shows_the_state():
    assert prompt(2, 'hover') == '[2 hover]> '


def test_only_yes_confirms():
    assert confirmed('y') and confirmed(' YES\n')
    assert not confirmed('') and not confirmed('n') and not confirmed('yep')
    assert not confirmed(None)


def test_the_help_text_lists_every_state():
    text = st.table_text()
    for row in st.TABLE:
        assert re.search(rf'^\s*{row.code}\s+{row.name}\s', text, re.M), row.code
    assert 'sleep' in text and 'q' in text


def test_the_contract_states_exist_with_their_meaning():
    assert {0, 1, 2, 3, 7, 17, 20, 99} <= set(st.STATES)
    assert st.STATES[0].kind == 'idle' and st.STATES[99].kind == 'emergency'
    assert not st.STATES[3].needs_airborne and not st.STATES[99].needs_airborne
    assert all(0 <= s.code <= 99 for s in st.TABLE)
    assert len({s.name for s in st.TABLE}) == len(st.TABLE)
    assert all(s.kind in st.KINDS for s in st.TABLE)


def test_the_docs_state_table_is_the_one_in_the_code():
    doc = DOC.read_text(encoding='utf-8')
    assert st.markdown_table() in doc


def test_the_docs_list_every_parameter():
    doc = DOC.read_text(encoding='utf-8')
    for spec in PARAMETERS:
        assert f'`{spec.name}`' in doc, spec.name
    for name in ('waypoint_file', 'setpoint_rate', 'state_rate', 'phone_disconnect_timeout',
                 'terminal'):
        assert f'`{name}`' in doc, name


def test_the_config_file_lists_every_parameter_with_its_default():
    import yaml

    from ground_station_fsm.machine import default_value

    config = Path(__file__).resolve().parents[1] / 'config' / 'ground_station_fsm.yaml'
    values = yaml.safe_load(config.read_text())['ground_station_fsm']['ros__parameters']
    for spec in PARAMETERS:
        assert values[spec.name] == default_value(spec), spec.name
        assert type(values[spec.name]) is type(default_value(spec)), spec.name


@pytest.mark.parametrize('line, command', [
    ('wait ready', term.Wait(None, 60.0)),
    ('wait 2', term.Wait(2, 60.0)),
    ('WAIT 7 30  # the figure-eight', term.Wait(7, 30.0)),
    ('wait ready 0.5', term.Wait(None, 0.5)),
])
def test_wait_lines_name_the_state_or_readiness_and_a_timeout(line, command):
    assert term.parse_line(line) == command


@pytest.mark.parametrize('line, words', [
    ('wait', 'wait takes'), ('wait 100', 'state 0-99'), ('wait 2 soon', 'not a number'),
    ('wait 2 0', '0 to'), ('wait 2 3 4', 'wait takes'),
])
def test_a_bad_wait_is_an_error_saying_why(line, words):
    command = term.parse_line(line)
    assert isinstance(command, term.Error) and words in command.message
