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


"""The console's web server without ROS: who may use it, what it serves, how it pushes frames."""

import asyncio
import json
import threading
import time

import aiohttp
import numpy as np
import pytest

from pointing_teach.console.backend import Answer
from pointing_teach.console.frames import FrameHub
from pointing_teach.console.library_view import LocalLibrary
from pointing_teach.console.server import (ConsoleServer, FRAME_HEADER, required_token,
                                           TOKEN_HEADER)
from pointing_teach.library import ObjectLibrary

TOKEN = 'right-token'
SHA = 'ab' * 32


class Cell:
    """A backend standing in for the console node: it records what the page asked."""

    def __init__(self, library: LocalLibrary) -> None:
        self.library = library
        self.calls = []
        self.release = threading.Event()

    def state(self) -> dict:
        entries, problems = self.library.listing()
        return {'arm': {'motion': 'idle'}, 'library': entries, 'library_problems': problems}

    def act(self, action: str, argument: str) -> Answer:
        self.calls.append((action, argument))
        if action == 'pick':  # a pick holds its worker until released, as a moving arm does
            self.release.wait(10.0)
        return Answer(True, '%s done with %r' % (action, argument))


@pytest.fixture
def library(tmp_path):
    objects = ObjectLibrary(tmp_path / 'objects')
    exemplar = np.zeros((8, 8, 3), np.uint8)
    exemplar[:, :, 0] = 255  # red, so a colour swap would show
    objects.save(np.ones(4, np.float32), SHA, exemplar, (4.0, 4.0), object_id='cup')
    return LocalLibrary(objects)


@pytest.fixture
def serve(library):
    servers = []

    def start(token: str = TOKEN, host: str = '127.0.0.1'):
        cell, hub = Cell(library), FrameHub()
        server = ConsoleServer(cell, hub, host, 0, token, state_period_s=0.05)
        server.start()
        servers.append((server, cell))
        return server, cell, hub

    yield start
    for server, cell in servers:
        cell.release.set()
        server.stop()


def run(coroutine):
    return asyncio.run(asyncio.wait_for(coroutine, 30.0))


async def fetch(method: str, url: str, **kwargs):
    async with aiohttp.ClientSession() as session:
        async with session.request(method, url, **kwargs) as response:
            return response.status, await response.read()


def base(server: ConsoleServer) -> str:
    return 'http://127.0.0.1:%d' % server.port


def test_every_request_needs_the_token_and_actions_need_it_in_a_header(serve):
    server, cell, _ = serve()
    url = base(server)
    assert server.url == url + '/?token=' + TOKEN
    assert run(fetch('GET', url + '/'))[0] == 403
    assert run(fetch('GET', url + '/?token=wrong'))[0] == 403
    assert run(fetch('GET', url + '/static/console.js'))[0] == 403
    status, page = run(fetch('GET', server.url))
    assert status == 200 and b'STOP' in page
    assert run(fetch('POST', url + '/api/action/home?token=' + TOKEN, json={}))[0] == 403
    assert run(fetch('POST', url + '/api/action/home', json={},
                     headers={TOKEN_HEADER: 'wrong'}))[0] == 403
    status, body = run(fetch('POST', url + '/api/action/home', json={'argument': 'x'},
                             headers={TOKEN_HEADER: TOKEN}))
    assert status == 200 and json.loads(body) == {'success': True,
                                                  'message': "home done with 'x'"}
    assert cell.calls == [('home', 'x')]


def test_the_page_cookie_opens_its_files_but_not_actions(serve):
    server, cell, _ = serve()

    async def scenario():
        # unsafe: the jar keeps cookies of IP-address hosts, as a browser does
        async with aiohttp.ClientSession(cookie_jar=aiohttp.CookieJar(unsafe=True)) as session:
            async with session.get(server.url) as response:
                assert response.status == 200
            async with session.get(base(server) + '/static/console.js') as response:
                assert response.status == 200
            async with session.post(base(server) + '/api/action/stop', json={}) as response:
                assert response.status == 403
    run(scenario())
    assert cell.calls == []


def test_a_websocket_with_a_wrong_token_is_refused(serve):
    server, _, _ = serve()

    async def connect(token: str):
        async with aiohttp.ClientSession() as session:
            async with session.ws_connect(base(server) + '/ws?token=' + token) as ws:
                return (await ws.receive_json())['type']
    with pytest.raises(aiohttp.WSServerHandshakeError) as refused:
        run(connect('wrong'))
    assert refused.value.status == 403
    assert run(connect(TOKEN)) == 'state'


def test_other_sites_and_other_host_names_are_refused(serve):
    server, _, _ = serve(token='')
    url = base(server)
    assert run(fetch('GET', url + '/'))[0] == 200
    assert run(fetch('GET', url + '/', headers={'Host': 'attacker.example:80'}))[0] == 403
    assert run(fetch('POST', url + '/api/action/stop', json={},
                     headers={'Origin': 'http://attacker.example'}))[0] == 403
    assert run(fetch('POST', url + '/api/action/stop', data='{}',
                     headers={'Content-Type': 'text/plain'}))[0] == 403


def test_another_address_never_runs_without_a_token():
    assert required_token('127.0.0.1', '') == '' and required_token('localhost', '') == ''
    assert required_token('0.0.0.0', 'mine') == 'mine'
    generated = required_token('0.0.0.0', '')
    assert len(generated) >= 20 and generated != required_token('0.0.0.0', '')
    with pytest.raises(ValueError, match='needs a token'):
        ConsoleServer(None, FrameHub(), '0.0.0.0', 0, '')


def test_only_the_static_folder_and_exemplars_are_served(serve):
    server, _, _ = serve(token='')
    url = base(server)
    for path in ('/static/../../library.py', '/static/%2e%2e/server.py', '/static/..%2fserver.py',
                 '/exemplar/..%2Fcup', '/exemplar/nothing', '/library.py', '/../setup.py'):
        status, _ = run(fetch('GET', url + path))
        assert status in (403, 404), path
    status, png = run(fetch('GET', url + '/exemplar/cup'))
    assert status == 200 and png.startswith(b'\x89PNG')
    import cv2
    decoded = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)
    assert decoded[0, 0].tolist() == [0, 0, 255]  # BGR of red: the crop's colours kept


def test_rename_and_forget_change_the_library(serve, library):
    server, _, _ = serve(token='')
    url = base(server)
    status, body = run(fetch('POST', url + '/api/library/rename',
                             json={'id': 'cup', 'new_id': 'mug'}))
    assert json.loads(body) == {'success': True, 'message': 'cup: renamed to mug'}
    assert [entry['id'] for entry in library.listing()[0]] == ['mug']
    body = json.loads(run(fetch('POST', url + '/api/library/rename',
                                json={'id': 'mug', 'new_id': '../x'}))[1])
    assert not body['success'] and 'not allowed' in body['message']
    body = json.loads(run(fetch('POST', url + '/api/library/forget', json={'id': 'cup'}))[1])
    assert not body['success'] and 'no taught object' in body['message']
    body = json.loads(run(fetch('POST', url + '/api/library/forget', json={'id': 'mug'}))[1])
    assert body == {'success': True, 'message': 'mug: forgotten'}
    assert library.listing() == ([], [])


def test_stop_is_answered_while_a_pick_holds_every_other_worker(serve):
    server, cell, _ = serve(token='')
    url = base(server)

    async def scenario():
        picks = [asyncio.ensure_future(fetch('POST', url + '/api/action/pick', json={}))
                 for _ in range(6)]
        await asyncio.sleep(0.5)
        started = time.monotonic()
        status, body = await fetch('POST', url + '/api/action/stop', json={})
        waited = time.monotonic() - started
        cell.release.set()
        await asyncio.gather(*picks)
        return status, json.loads(body), waited
    status, body, waited = run(scenario())
    assert status == 200 and body['success'] and waited < 5.0


def test_a_page_that_does_not_keep_up_gets_the_newest_frame_not_a_backlog(serve):
    server, _, hub = serve(token='')
    encoded = []

    def frame(index: int):
        def encode() -> bytes:
            encoded.append(index)
            return b'jpeg%d' % index
        return encode

    async def scenario():
        async with aiohttp.ClientSession() as session:
            async with session.ws_connect(base(server) + '/ws') as ws:
                started = time.monotonic()
                for index in range(1, 201):
                    hub.put('camera', 1000.0 + index, frame(index))
                put_s = time.monotonic() - started
                frames = []
                while len(frames) < 1:
                    message = await ws.receive()
                    if message.type == aiohttp.WSMsgType.BINARY:
                        frames.append(message.data)
                for index in range(201, 251):  # the camera goes on; the page has not acked
                    hub.put('camera', 1000.0 + index, frame(index))
                    await asyncio.sleep(0.005)
                late = []
                while True:
                    try:
                        message = await ws.receive(timeout=0.2)
                    except asyncio.TimeoutError:
                        break
                    if message.type == aiohttp.WSMsgType.BINARY:
                        late.append(message.data)
                hub.put('camera', 2000.0, frame(999))
                await ws.send_json({'ack': 'camera'})
                while True:
                    message = await ws.receive()
                    if message.type == aiohttp.WSMsgType.BINARY:
                        return put_s, frames, late, message.data
    put_s, frames, late, after_ack = run(scenario())
    assert put_s < 0.5  # the node side never waits for the page
    stream, stamp, seq = FRAME_HEADER.unpack_from(frames[0])
    assert stream == 0 and frames[0][FRAME_HEADER.size:] == b'jpeg%d' % (stamp - 1000.0)
    assert late == []
    assert after_ack[FRAME_HEADER.size:] == b'jpeg999'
    assert len(encoded) <= 3  # only frames a page was sent were encoded
