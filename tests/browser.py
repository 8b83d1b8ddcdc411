"""A real browser for the phone page tests: Debian's Chromium driven by Playwright.

``scripts/test.sh`` installs Debian's ``chromium`` when it is missing;
Playwright (pip) drives that binary (``executable_path``), it never downloads
one. The phone is a 390 x 844 CSS-pixel touch screen (``is_mobile``,
``has_touch``); its tilt is set with the Chrome DevTools command
``DeviceOrientation.setDeviceOrientationOverride``, which the page receives as
``deviceorientation`` events, as from a phone's sensors.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PORTRAIT = {'width': 390, 'height': 844}
#: where test artefacts (screenshots) go: scripts/test.sh keeps test-results/
ARTIFACTS = REPO / 'test-results' / 'tests'


def chromium() -> str:
    """The Chromium binary (VAA_CHROMIUM, else chromium on PATH); fails with what to do."""
    path = os.environ.get('VAA_CHROMIUM') or shutil.which('chromium') or \
        shutil.which('chromium-browser')
    if not path:
        raise AssertionError("no Chromium: install Debian's package (apt-get install chromium; "
                             'scripts/test.sh does it as root) or set VAA_CHROMIUM')
    return path


@contextmanager
def phone_browser(portrait: bool = True) -> Iterator[tuple[object, object]]:
    """A browser context that looks like a phone, and its CDP session factory; closed after."""
    from playwright.sync_api import sync_playwright

    viewport = PORTRAIT if portrait else {'width': PORTRAIT['height'],
                                          'height': PORTRAIT['width']}
    with sync_playwright() as p:
        # --no-sandbox: CI runs as root, where Chromium's sandbox cannot start
        browser = p.chromium.launch(executable_path=chromium(), headless=True,
                                    args=['--no-sandbox', '--disable-gpu'])
        try:
            context = browser.new_context(viewport=viewport, is_mobile=True, has_touch=True,
                                          device_scale_factor=2)
            yield browser, context
        finally:
            browser.close()


def tilt(cdp, beta: float, gamma: float = 0.0, alpha: float = 0.0) -> None:
    """Hold the emulated phone at these DeviceOrientation angles [deg]."""
    cdp.send('DeviceOrientation.setDeviceOrientationOverride',
             {'alpha': alpha, 'beta': beta, 'gamma': gamma})


def screenshot(page, name: str) -> Path:
    """Save a screenshot as a test artefact (test-results/tests/NAME.png)."""
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    path = ARTIFACTS / f'{name}.png'
    page.screenshot(path=str(path))
    return path


def check_report(path: Path, name: str) -> dict:
    """Open a ``vaa report`` page in headless Chromium; what loaded, and the requests made.

    Returns ``images`` (``[complete, naturalWidth, alt]`` per image), ``requests``
    (URLs other than the page's own file and data: URLs), ``headings`` (h2 texts);
    saves a screenshot as a test artefact.
    """
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium(), headless=True,
                                    args=['--no-sandbox', '--disable-gpu'])
        try:
            page = browser.new_page(viewport={'width': 1200, 'height': 1400})
            requests: list[str] = []
            page.on('request', lambda r: requests.append(r.url))
            page.goto(path.resolve().as_uri())
            page.wait_for_load_state('load')
            images = page.evaluate(
                'Array.from(document.images).map(i => [i.complete, i.naturalWidth, i.alt])')
            headings = page.evaluate(
                'Array.from(document.querySelectorAll("h2")).map(h => h.textContent)')
            screenshot(page, name)
        finally:
            browser.close()
    own = path.resolve().as_uri()
    return {'images': images, 'headings': headings,
            'requests': [u for u in requests if u != own and not u.startswith('data:')]}
