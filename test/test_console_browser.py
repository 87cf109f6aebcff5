# Copyright 2026 The pointing_teach authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.


"""The console page in a real browser (Debian's chromium, driven by Playwright) on the
simulated cell: live image, calibrate, teach, find, pick, STOP, the library (through the
localizer's services), the token.

One cell and one browser serve every test here, to keep the suite's time modest.
"""

import json

import pytest
from rclpy.parameter import Parameter

from pointing_teach.benchmarks.console_cell import ConsoleCell, launch_chromium

TOKEN = 'browser-test-token'
ANSWER_TIMEOUT_MS = 60000


@pytest.fixture(scope='module')
def cell(tmp_path_factory):
    # Seed 2: the demo test's world. 0.2: a pick takes a few seconds, long enough to stop it.
    cell = ConsoleCell(str(tmp_path_factory.mktemp('console_cell')), seed=2, time_scale=0.2,
                       token=TOKEN)
    yield cell
    cell.close()


@pytest.fixture(scope='module')
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        browser = launch_chromium(playwright)
        yield browser
        browser.close()


@pytest.fixture(scope='module')
def page(browser, cell):
    page = browser.new_page(viewport={'width': 1280, 'height': 900})
    page.goto(cell.url)
    yield page
    page.close()


def answer_of(page, action: str) -> str:
    """Click ``action``'s button and return the page's one-line answer to it."""
    page.click('button[data-action=%s]' % action)
    page.wait_for_function(
        "(action) => { const text = document.querySelector('#answer').textContent;"
        "  return text.startsWith(action + ': ') && !text.endsWith('…'); }",
        arg=action, timeout=ANSWER_TIMEOUT_MS)
    return page.inner_text('#answer')[len(action) + 2:]


def shown(page, stream: str = 'camera') -> int:
    return page.evaluate('consoleStats.streams[%s].shown' % json.dumps(stream))


def test_the_live_image_updates(page):
    page.wait_for_function('consoleStats.streams.camera.shown > 0', timeout=30000)
    before = shown(page)
    page.wait_for_function('consoleStats.streams.camera.shown >= %d' % (before + 5),
                           timeout=10000)
    assert page.evaluate("document.querySelector('#camera').naturalWidth") == 640
    assert page.inner_text('#link') == 'connected'


def test_a_wrong_token_is_refused(browser, cell):
    stranger = browser.new_page()
    try:
        response = stranger.goto(cell.url.replace(TOKEN, 'wrong'))
        assert response.status == 403 and 'wrong or missing token' in stranger.content()
        base = cell.url.split('/?')[0]
        outcome = stranger.evaluate('''async (base) => {
            const post = await fetch(base + '/api/action/stop', {method: 'POST', body: '{}',
                headers: {'Content-Type': 'application/json', 'X-Console-Token': 'wrong'}});
            const opened = await new Promise((resolve) => {
                const socket = new WebSocket(base.replace('http', 'ws') + '/ws?token=wrong');
                socket.onopen = () => resolve(true);
                socket.onerror = socket.onclose = () => resolve(false);
            });
            return [post.status, opened];
        }''', base)
        assert outcome == [403, False]
    finally:
        stranger.close()


def test_calibrate_teach_find_pick_stop_rename_forget(page, cell):
    cell.call('sim/show_board', True)
    cell.fresh_frame()
    assert answer_of(page, 'calibrate').startswith('calibrated from chessboard')
    cell.call('sim/show_board', False)
    page.wait_for_function("document.querySelector('#calibration').className === 'good'",
                           timeout=10000)

    cell.call('sim/point_at')
    cell.fresh_frame()
    page.fill('#label', 'target')
    assert answer_of(page, 'teach').startswith('target: taught at pixel')
    card = page.wait_for_selector('.card[data-id=target] img', timeout=10000)
    page.wait_for_function('(image) => image.complete && image.naturalWidth === 48', arg=card)
    assert page.wait_for_function('consoleStats.streams.teach.shown > 0', timeout=10000)

    cell.call('sim/shuffle')
    cell.fresh_frame()
    page.wait_for_selector('#object option[value=target]', state='attached')
    page.select_option('#object', 'target')
    assert answer_of(page, 'find').startswith('target: found at pixel')
    assert page.inner_text('#verdict') == 'found'

    page.click('button[data-action=pick]')
    page.wait_for_function("document.querySelector('#arm-motion').textContent === 'moving'",
                           timeout=10000)
    page.wait_for_function("document.querySelector('#answer').textContent"
                           ".startsWith('pick: picked at')", timeout=ANSWER_TIMEOUT_MS)

    # STOP during a pick: the arm stops and the pick says it was stopped.
    cell.call('sim/shuffle')
    cell.fresh_frame()
    assert answer_of(page, 'find').startswith('target: found at pixel')
    page.click('button[data-action=pick]')
    page.wait_for_function("document.querySelector('#arm-motion').textContent === 'moving'",
                           timeout=10000)
    page.click('#stop')
    page.wait_for_function('[...document.querySelectorAll("#log li")].some((item) => '
                           '/pick: .*stop/.test(item.textContent))', timeout=ANSWER_TIMEOUT_MS)
    # The stop's own answer may come a few ms after the pick's, which it cut short.
    page.wait_for_function('consoleStats.stop.length > 0', timeout=ANSWER_TIMEOUT_MS)
    assert page.evaluate('consoleStats.stop[0].success')
    assert not cell.emulator.busy
    log = page.inner_text('#log')
    assert 'stop: stopped; the queue is cleared' in log

    # "Not here": a threshold no score reaches makes the finder refuse what it sees.
    finder = cell.nodes['finder']
    finder.set_parameters([Parameter('confidence_threshold', value=1.0)])
    try:
        assert 'target: not in the latest image' in answer_of(page, 'find')
        assert page.inner_text('#verdict') == 'NOT HERE'
    finally:
        finder.set_parameters([Parameter('confidence_threshold', value=float(
            finder.model.threshold))])

    taught_on = page.inner_text('.card[data-id=target] div')
    page.fill('.card[data-id=target] input', 'renamed')
    page.click('.card[data-id=target] button:text("Rename")')
    page.wait_for_selector('.card[data-id=renamed]', timeout=10000)
    assert page.query_selector('.card[data-id=target]') is None
    assert page.inner_text('.card[data-id=renamed] div') == taught_on  # the localizer's rename
    assert 'rename: renamed: renamed from target' in page.inner_text('#log')
    page.click('.card[data-id=renamed] button:text("Forget")')
    page.wait_for_selector('.card[data-id=renamed]', state='detached', timeout=10000)
    assert 'forget: renamed: forgotten' in page.inner_text('#log')
