"""The phone page in a real browser (Debian's Chromium, Playwright), on a phone-sized touch screen.

Against the FSM with a stand-in vehicle (tests/phone_graph.py): pairing from
the URL's token, tilting (emulated orientation sensors) in state 17, the
joystick when there are no motion sensors, a wrong token, both orientations.
tests/test_phone_fly.py flies the full graph from the page.
"""

from __future__ import annotations

import re

import pytest
from browser import phone_browser, screenshot, tilt
from phone_graph import TOKEN, PhoneGraph, running_graph

expect = pytest.importorskip('playwright.sync_api').expect
NEUTRAL_BETA = 40.0        # [deg] how the pilot holds the phone: top edge up 40 deg
TIP = 23.0                 # [deg] = 0.40 rad: 0.78 m/s with the default mapping


@pytest.fixture(scope='module')
def graph(tmp_path_factory):
    with running_graph(tmp_path_factory.mktemp('page')) as graph:
        yield graph


@pytest.fixture
def phone(graph):
    graph.mark()
    yield graph
    graph.alive()


def open_page(context, phone: PhoneGraph, token: str = TOKEN):
    page = context.new_page()
    errors: list[str] = []
    page.on('pageerror', lambda error: errors.append(str(error)))
    page.goto(f'{phone.url}#token={token}')
    return page, errors


def last_velocity(phone: PhoneGraph) -> list[float] | None:
    heard = phone.heard()
    return heard[-1]['velocity'] if heard else None


def wait_velocity(phone: PhoneGraph, test, what: str, timeout: float = 5.0) -> None:
    phone.wait(what, lambda: (v := last_velocity(phone)) is not None and test(v), timeout)


def test_pairing_from_the_url_tilting_in_phone_state_and_the_buttons(phone):
    with phone_browser() as (_, context):
        page, errors = open_page(context, phone)
        cdp = context.new_cdp_session(page)
        tilt(cdp, NEUTRAL_BETA)
        expect(page.get_by_test_id('role')).to_have_text('you fly', timeout=15000)
        if not phone.states() or phone.states()[-1]['state'] != 0:
            page.get_by_test_id('btn-land').click()
            expect(page.get_by_test_id('fsm-state')).to_have_text(re.compile('^0 '), timeout=40000)
        phone.mark()
        page.get_by_test_id('btn-takeoff').click()
        expect(page.get_by_test_id('fsm-state')).to_have_text('2 hover', timeout=40000)
        page.get_by_test_id('btn-phone').click()
        expect(page.get_by_test_id('fsm-state')).to_have_text('17 phone', timeout=10000)
        page.get_by_test_id('enable-tilt').click()
        expect(page.get_by_test_id('tilt-text')).to_have_text(re.compile('^fwd 0°'))

        tilt(cdp, NEUTRAL_BETA - TIP)                       # top edge away from the pilot
        wait_velocity(phone, lambda v: v[0] > 0.7 and abs(v[1]) < 1e-9, 'forward')
        page.wait_for_function("() => parseFloat(document.getElementById('want')"
                               ".textContent) > 0.5", timeout=10000)
        screenshot(page, 'phone-page-flying')
        assert_on_screen(page)
        tilt(cdp, NEUTRAL_BETA, gamma=TIP)                   # right edge down
        wait_velocity(phone, lambda v: v[1] > 0.7 and abs(v[0]) < 1e-9, 'right')
        tilt(cdp, NEUTRAL_BETA)                              # level: stop
        wait_velocity(phone, lambda v: v == [0.0, 0.0, 0.0], 'level')
        page.get_by_test_id('btn-land').click()
        expect(page.get_by_test_id('fsm-state')).to_have_text(re.compile('^0 '), timeout=40000)
        assert errors == []
    assert [r['state'] for r in phone.heard('fsm_command')] == [1, 17, 3]


def test_without_motion_sensors_the_joystick_flies_and_springs_back(phone):
    with phone_browser() as (_, context):
        page, errors = open_page(context, phone)
        expect(page.get_by_test_id('role')).to_have_text('you fly', timeout=15000)
        pad = page.get_by_test_id('joystick').bounding_box()
        x, y, r = pad['x'] + pad['width'] / 2, pad['y'] + pad['height'] / 2, pad['width'] / 2
        page.mouse.move(x, y)
        page.mouse.down()
        page.mouse.move(x + 0.5 * r, y - 0.5 * r, steps=5)     # up and right
        wait_velocity(phone, lambda v: v[0] > 0.4 and v[1] > 0.4, 'joystick up-right')
        page.mouse.up()
        wait_velocity(phone, lambda v: v == [0.0, 0.0, 0.0], 'joystick released')
        assert errors == []


def test_the_climb_slider_and_the_yaw_bar_with_yaw_lock_off_reach_the_command(phone):
    with phone_browser() as (_, context):
        page, errors = open_page(context, phone)
        expect(page.get_by_test_id('role')).to_have_text('you fly', timeout=15000)
        page.get_by_test_id('climb').fill('0.5')             # half of max_climb 0.5 m/s up
        phone.wait('climb', lambda: any(r['velocity'][2] == pytest.approx(-0.25)
                                        for r in phone.heard()), 5)
        expect(page.get_by_test_id('yaw-bar')).to_be_disabled()      # yaw lock is on
        page.get_by_test_id('yaw-lock').uncheck()
        page.get_by_test_id('yaw-bar').fill('-0.5')           # half of max_yaw_rate, left
        phone.wait('yaw rate', lambda: any(r['yaw_rate'] == pytest.approx(-0.5)
                                           and not r['yaw_lock'] for r in phone.heard()), 5)
        page.get_by_test_id('yaw-lock').check()
        phone.mark()
        phone.wait('yaw locked', lambda: any(r['yaw_lock'] and r['yaw_rate'] == 0.0
                                             for r in phone.heard()), 5)
        assert errors == []


def test_a_wrong_token_shows_the_pairing_form_and_publishes_nothing(phone):
    with phone_browser() as (_, context):
        page, errors = open_page(context, phone, token='not-' + TOKEN)
        expect(page.get_by_test_id('pair-panel')).to_be_visible()
        expect(page.locator('#pair-error')).to_contain_text('wrong pairing token',
                                                            timeout=10000)
        expect(page.get_by_test_id('connection')).to_contain_text('offline')
        page.wait_for_timeout(1000)
        assert phone.heard() == [] and errors == []


def assert_on_screen(page) -> None:
    """Every control and the vehicle state inside the viewport (no scrolling), buttons big."""
    width, height = page.viewport_size['width'], page.viewport_size['height']
    scroll = page.evaluate('[document.documentElement.scrollWidth, '
                           'document.documentElement.scrollHeight]')
    assert scroll[0] <= width + 1 and scroll[1] <= height + 1, \
        f'the page is {scroll[0]}x{scroll[1]} on a {width}x{height} screen: it scrolls'
    for test_id in ('btn-takeoff', 'btn-phone', 'btn-hover', 'btn-land', 'enable-tilt',
                    'joystick', 'climb', 'yaw-bar', 'fsm-state', 'vehicle-state', 'fsm-message'):
        box = page.get_by_test_id(test_id).bounding_box()
        assert box is not None, test_id
        assert 0 <= box['x'] and box['x'] + box['width'] <= width + 1, test_id
        assert 0 <= box['y'] and box['y'] + box['height'] <= height + 1, \
            f'{test_id} is off the {width}x{height} screen: {box}'
    for test_id in ('btn-takeoff', 'btn-land'):
        box = page.get_by_test_id(test_id).bounding_box()
        assert box['height'] >= 44 and box['width'] >= 60, f'{test_id} too small: {box}'


@pytest.mark.parametrize('portrait', [True, False], ids=['portrait', 'landscape'])
def test_every_control_is_on_screen_in_portrait_and_landscape(phone, portrait):
    with phone_browser(portrait) as (_, context):
        page, errors = open_page(context, phone)
        expect(page.get_by_test_id('role')).to_have_text('you fly', timeout=15000)
        page.get_by_test_id('btn-phone').click()         # refused on the ground: a long message
        expect(page.get_by_test_id('fsm-message')).to_contain_text('refused', timeout=10000)
        assert_on_screen(page)
        screenshot(page, f'phone-page-{"portrait" if portrait else "landscape"}')
        assert errors == []
