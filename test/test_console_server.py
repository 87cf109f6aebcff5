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
import os
import threading
import time

import aiohttp
import pytest

from pointing_teach.console.backend import Answer
from pointing_teach.console.frames import FrameHub
from pointing_teach.console.library_view import PNG_SIGNATURE, ServedLibrary
from pointing_teach.console.server import (ConsoleServer, FRAME_HEADER, required_token,
                                           TOKEN_HEADER)

TOKEN = 'right-token'
CUP_PNG = PNG_SIGNATURE + b'the crop of the cup'


class Localizer:
    """The localizer's library services as the console node calls them, over a folder.

    It answers ``library/list`` with the objects it was given (their exemplar paths as they are,
    good or bad), renames and forgets in memory, and records every call.
    """

    def __init__(self, directory, exemplars) -> None:
        self.directory = directory
        self.objects = {object_id: {'id': object_id, 'label': object_id, 'exemplar': str(path),
                                    'taught_at': '2026-01-0%dT10:00:00+00:00' % day}
                        for day, (object_id, path) in enumerate(exemplars.items(), 1)}
        self.calls = []
        self.list_answer = None  # when set, library/list answers this

    def __call__(self, service: str, parameters: dict) -> Answer:
        self.calls.append((service, parameters))
        if service == 'library/list' and self.list_answer is not None:
            return self.list_answer
        if service == 'library/list':
            return Answer(True, json.dumps({'library': str(self.directory), 'problems': [],
                                            'objects': list(self.objects.values())}))
        object_id = parameters['library_object']
        if object_id not in self.objects:
            return Answer(False, 'no taught object %r' % object_id)
        entry = self.objects.pop(object_id)
        if service == 'library/forget':
            return Answer(True, '%s: forgotten' % object_id)
        new_id = parameters['library_new_id']
        self.objects[new_id] = dict(entry, id=new_id, label=new_id)
        return Answer(True, '%s: renamed from %s' % (new_id, object_id))


class Cell:
    """A backend standing in for the console node: it records what the page asked."""

    def __init__(self, library: ServedLibrary) -> None:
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
def localizer(tmp_path):
    """A library folder with one good exemplar, and listed paths that must never be served."""
    directory = tmp_path / 'objects'
    directory.mkdir()
    (directory / 'cup.0123456789ab.png').write_bytes(CUP_PNG)
    secret = tmp_path / 'secret.png'  # a PNG, but outside the library
    secret.write_bytes(PNG_SIGNATURE + b'not for the page')
    os.symlink(secret, directory / 'link.png')
    (directory / 'notes.png').write_text('text, not a PNG')
    os.mkfifo(directory / 'pipe.png')  # a read of it would never end
    return Localizer(directory, {
        'cup': directory / 'cup.0123456789ab.png', 'outside': secret,
        'climbing': directory / '..' / 'secret.png', 'linked': directory / 'link.png',
        'relative': 'objects/cup.0123456789ab.png', 'missing': directory / 'gone.png',
        'text': directory / 'notes.png', 'directory': directory, 'pipe': directory / 'pipe.png'})


@pytest.fixture
def library(localizer):
    library = ServedLibrary(localizer)
    library.refresh()
    return library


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


def test_only_the_static_folder_and_listed_exemplars_in_the_library_are_served(serve):
    server, _, _ = serve(token='')
    url = base(server)
    for path in ('/static/../../library.py', '/static/%2e%2e/server.py', '/static/..%2fserver.py',
                 '/exemplar/..%2Fcup', '/exemplar/nothing', '/library.py', '/../setup.py'):
        status, _ = run(fetch('GET', url + path))
        assert status in (403, 404), path
    assert run(fetch('GET', url + '/exemplar/cup')) == (200, CUP_PNG)
    for object_id in ('outside', 'climbing', 'linked', 'relative', 'missing', 'text',
                      'directory', 'pipe'):
        status, body = run(fetch('GET', url + '/exemplar/' + object_id))
        assert status == 404 and b'not for the page' not in body, object_id


def test_rename_and_forget_go_to_the_localizer_and_the_page_sees_its_listing(
        serve, library, localizer):
    server, _, _ = serve(token='')
    url = base(server)
    localizer.calls.clear()
    status, body = run(fetch('POST', url + '/api/library/rename',
                             json={'id': 'cup', 'new_id': ' mug '}))
    assert json.loads(body) == {'success': True, 'message': 'mug: renamed from cup'}
    assert localizer.calls == [
        ('library/rename', {'library_object': 'cup', 'library_new_id': 'mug'}),
        ('library/list', {})]
    entries = {entry['id']: entry for entry in library.listing()[0]}
    assert 'cup' not in entries and entries['mug']['taught_at'] == '2026-01-01T10:00:00+00:00'
    assert run(fetch('GET', url + '/exemplar/mug')) == (200, CUP_PNG)
    assert run(fetch('GET', url + '/exemplar/cup'))[0] == 404

    localizer.calls.clear()
    body = json.loads(run(fetch('POST', url + '/api/library/rename',
                                json={'id': 'mug', 'new_id': '  '}))[1])
    assert body == {'success': False, 'message': 'type the new id of mug first'}
    assert localizer.calls == []
    body = json.loads(run(fetch('POST', url + '/api/library/forget', json={'id': 'cup'}))[1])
    assert body == {'success': False, 'message': "no taught object 'cup'"}
    body = json.loads(run(fetch('POST', url + '/api/library/forget', json={'id': 'mug'}))[1])
    assert body == {'success': True, 'message': 'mug: forgotten'}
    assert 'mug' not in [entry['id'] for entry in library.listing()[0]]


@pytest.mark.parametrize('answer, problem', [
    (Answer(False, '/library/list is not available: is the localizer node running?'),
     '/library/list is not available: is the localizer node running?'),
    (Answer(True, 'cup: taught at pixel (1.0, 2.0)'),
     'library/list did not answer with a library listing (JSONDecodeError: '),
    (Answer(True, '{"objects": [{"id": "cup"}]}'),
     "library/list did not answer with a library listing (KeyError: 'label'): are the "
     'localizer and the console of the same version?')])
def test_a_listing_that_cannot_be_had_is_one_line_and_no_objects(answer, problem, localizer):
    library = ServedLibrary(localizer)
    library.refresh()
    assert library.listing()[0]
    localizer.list_answer = answer
    library.refresh()
    entries, problems = library.listing()
    assert entries == [] and len(problems) == 1 and problems[0].startswith(problem)
    with pytest.raises(ValueError, match='no object'):
        library.exemplar_png('cup')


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
