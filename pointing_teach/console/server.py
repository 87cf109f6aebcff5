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


"""The console's web server (aiohttp): the page, its files, exemplar crops, actions, frames.

Routes: ``GET /`` the page; ``GET /static/...`` its script and style (aiohttp's static handler:
nothing outside the folder, no symlinks followed); ``GET /exemplar/{id}`` an object's crop;
``POST /api/action/{name}`` and ``POST /api/library/{operation}`` (JSON in, a one-line JSON
answer out); ``GET /ws`` a WebSocket that pushes the cell's state as JSON and frames as binary
messages (a 13-byte header: stream index, publication time in s since the epoch as float64,
sequence number as uint32; then the JPEG).

Every page gets a frame of a stream only after it acknowledged the previous one, so a slow or
vanished page is sent fewer frames, never a backlog. The server runs its own event loop in its
own thread; the node only ever hands it frames (see ``frames.py``) and answers its calls from
worker threads, so nothing a browser does can block a node. STOP has a worker thread of its own,
so long actions (a pick waiting for the arm) never delay it.
"""

import asyncio
import collections
import concurrent.futures
import hmac
import ipaddress
import json
import pathlib
import secrets
import struct
import threading
from typing import Callable, Dict, List, Optional
from urllib.parse import urlsplit

from aiohttp import web, WSMsgType

from pointing_teach.console.backend import ACTIONS, Answer, ConsoleBackend
from pointing_teach.console.frames import FrameHub

STATIC_DIR = pathlib.Path(__file__).resolve().parent / 'static'
LIBRARY_OPERATIONS = ('rename', 'forget')
TOKEN_HEADER = 'X-Console-Token'
TOKEN_COOKIE = 'console_token'
LOOPBACK_NAMES = ('127.0.0.1', 'localhost', '::1')
FRAME_HEADER = struct.Struct('<BdI')
SEND_TIMEOUT_S = 5.0
START_TIMEOUT_S = 10.0
RECENT_EVENTS = 20
MAX_ARGUMENT_LENGTH = 200


def is_loopback(host: str) -> bool:
    """Whether ``host`` (a name or an address) is this computer only."""
    if host == 'localhost':
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def required_token(host: str, token: str) -> str:
    """Return the token the console needs on ``host``: ``token``, or a fresh one off loopback.

    On localhost an empty token means none is asked for; on any other address the console never
    runs without one.
    """
    if token or is_loopback(host):
        return token
    return secrets.token_urlsafe(18)


class _Page:
    """One open page: its WebSocket and what it has been sent."""

    def __init__(self, ws: web.WebSocketResponse, streams: List[str]) -> None:
        self.ws = ws
        self.wake = asyncio.Event()
        self.ready = {stream: True for stream in streams}
        self.sent = {stream: 0 for stream in streams}
        self.state_sent: Optional[str] = None
        self.events: collections.deque = collections.deque(maxlen=RECENT_EVENTS)


class ConsoleServer:
    """Serve the console for ``backend`` and ``hub`` on ``host``:``port`` in its own thread."""

    def __init__(self, backend: ConsoleBackend, hub: FrameHub, host: str, port: int,
                 token: str = '', state_period_s: float = 0.5,
                 log: Callable[[str], None] = print,
                 on_pages_changed: Callable[[], None] = lambda: None) -> None:
        """Prepare the server; ``on_pages_changed()`` is called when a page opens or closes."""
        if not token and not is_loopback(host):
            raise ValueError('the console on %s needs a token: set one or leave it empty to '
                             'get a generated one' % host)
        self.backend, self.hub, self.host, self.port = backend, hub, host, port
        self.token, self.state_period_s, self._log = token, state_period_s, log
        self._on_pages_changed = on_pages_changed
        self._loop: Optional[asyncio.AbstractEventLoop] = None
        self._thread: Optional[threading.Thread] = None
        self._runner: Optional[web.AppRunner] = None
        self._pages: set = set()
        self._state_text: Optional[str] = None
        self._recent: collections.deque = collections.deque(maxlen=RECENT_EVENTS)
        self._actions = concurrent.futures.ThreadPoolExecutor(4, 'console-action')
        self._stopper = concurrent.futures.ThreadPoolExecutor(1, 'console-stop')
        self._stopped: Optional[asyncio.Event] = None  # made in the server's loop

    # -- lifecycle -------------------------------------------------------------------------

    def start(self) -> None:
        """Bind and start serving; raise OSError saying why when the address cannot be used."""
        started: 'concurrent.futures.Future[None]' = concurrent.futures.Future()
        self._thread = threading.Thread(target=self._serve, args=(started,), daemon=True,
                                        name='console-server')
        self._thread.start()
        try:
            started.result(START_TIMEOUT_S)
        except concurrent.futures.TimeoutError:
            raise OSError('the console did not start within %.0f s' % START_TIMEOUT_S) from None
        self.hub.listener = self._on_frame

    @property
    def page_count(self) -> int:
        """How many pages are open now."""
        return len(self._pages)

    @property
    def url(self) -> str:
        """The page's address, with the token when one is needed."""
        host = '[%s]' % self.host if ':' in self.host else self.host
        query = '/?token=' + self.token if self.token else '/'
        return 'http://%s:%d%s' % (host, self.port, query)

    def stop(self, timeout_s: float = 5.0) -> None:
        """Close every page and the server; wait up to ``timeout_s``."""
        self.hub.listener = None
        loop = self._loop
        if loop is not None and loop.is_running() and self._stopped is not None:
            loop.call_soon_threadsafe(self._stopped.set)
        if self._thread is not None:
            self._thread.join(timeout_s)
        self._actions.shutdown(wait=False, cancel_futures=True)
        self._stopper.shutdown(wait=False, cancel_futures=True)

    def _serve(self, started: concurrent.futures.Future) -> None:
        loop = asyncio.new_event_loop()
        self._loop = loop
        try:
            loop.run_until_complete(self._main(started))
        except BaseException as error:  # a failed bind reaches start(); anything else the log
            if not started.done():
                started.set_exception(error)
            else:
                self._log('console server stopped: %s' % error)
        finally:
            loop.close()

    async def _main(self, started: concurrent.futures.Future) -> None:
        self._stopped = asyncio.Event()
        app = web.Application(middlewares=[self._guard], client_max_size=64 * 1024)
        app.router.add_get('/', self._index)
        app.router.add_get('/exemplar/{object_id}', self._exemplar)
        app.router.add_get('/ws', self._websocket)
        app.router.add_post('/api/action/{action}', self._action)
        app.router.add_post('/api/library/{operation}', self._library)
        app.router.add_static('/static/', STATIC_DIR, follow_symlinks=False)
        self._runner = web.AppRunner(app, access_log=None, handle_signals=False)
        await self._runner.setup()
        try:
            await web.TCPSite(self._runner, self.host, self.port).start()
            self.port = int(self._runner.addresses[0][1])
            started.set_result(None)
            ticker = asyncio.create_task(self._tick_state())
            await self._stopped.wait()
            ticker.cancel()
            for page in list(self._pages):
                await page.ws.close()
        finally:
            await self._runner.cleanup()

    # -- what the node calls ----------------------------------------------------------------

    def announce(self, text: str) -> None:
        """Show ``text`` on every open page (and on pages opened soon after)."""
        loop = self._loop
        if loop is not None and loop.is_running():
            loop.call_soon_threadsafe(self._push_event, text)

    def _push_event(self, text: str) -> None:
        event = json.dumps({'type': 'event', 'text': text})
        self._recent.append(event)
        for page in self._pages:
            page.events.append(event)
            page.wake.set()

    def _on_frame(self, stream: str) -> None:
        loop = self._loop
        if self._pages and loop is not None and loop.is_running():
            loop.call_soon_threadsafe(self._wake_pages)

    def _wake_pages(self) -> None:
        for page in self._pages:
            page.wake.set()

    # -- security ------------------------------------------------------------------------

    def _refusal(self, request: web.Request) -> Optional[str]:
        """Return why ``request`` is refused, or None."""
        host = urlsplit('//' + request.host).hostname or ''
        if is_loopback(self.host) and host not in LOOPBACK_NAMES:
            return 'refused: this console answers only as %s, not %s' % (self.url, request.host)
        origin = request.headers.get('Origin')
        if origin and urlsplit(origin).netloc != request.host:
            return 'refused: a page from %s may not use this console' % origin
        if self.token:
            given = request.headers.get(TOKEN_HEADER, '')
            if request.method == 'GET':  # a POST must carry the header: no cookie-borne action
                given = given or request.query.get('token', '') or request.cookies.get(
                    TOKEN_COOKIE, '')
            if not hmac.compare_digest(given.encode(), self.token.encode()):
                return ('wrong or missing token: open the address the console printed when it '
                        'started (it ends in ?token=...)')
        if request.method == 'POST' and request.content_type != 'application/json':
            return 'actions are POSTs of JSON (Content-Type: application/json)'
        return None

    @web.middleware
    async def _guard(self, request: web.Request, handler) -> web.StreamResponse:
        problem = self._refusal(request)
        if problem:
            return web.json_response({'success': False, 'message': problem}, status=403)
        return await handler(request)

    # -- routes --------------------------------------------------------------------------

    async def _index(self, request: web.Request) -> web.StreamResponse:
        response = web.FileResponse(STATIC_DIR / 'index.html',
                                    headers={'Cache-Control': 'no-store'})
        if self.token:  # lets the page's own script and style load without the query
            response.set_cookie(TOKEN_COOKIE, self.token, httponly=True, samesite='Strict')
        return response

    async def _exemplar(self, request: web.Request) -> web.Response:
        object_id = request.match_info['object_id']
        try:
            png = await asyncio.get_running_loop().run_in_executor(
                None, self.backend.library.exemplar_png, object_id)
        except ValueError as error:
            raise web.HTTPNotFound(text=str(error))
        return web.Response(body=png, content_type='image/png',
                            headers={'Cache-Control': 'private, max-age=3600'})

    async def _arguments(self, request: web.Request) -> Dict[str, str]:
        try:
            body = await request.json()
        except ValueError:
            body = None
        if not isinstance(body, dict) or not all(
                isinstance(value, str) and len(value) <= MAX_ARGUMENT_LENGTH
                for value in body.values()):
            raise web.HTTPBadRequest(text=json.dumps({
                'success': False, 'message': 'send a JSON object of short strings'}),
                content_type='application/json')
        return body

    async def _action(self, request: web.Request) -> web.Response:
        action = request.match_info['action']
        if action not in ACTIONS:
            return web.json_response({'success': False, 'message': 'no action %r: one of %s'
                                      % (action, ', '.join(ACTIONS))}, status=404)
        argument = (await self._arguments(request)).get('argument', '')
        pool = self._stopper if action == 'stop' else self._actions
        answer = await asyncio.get_running_loop().run_in_executor(
            pool, self.backend.act, action, argument)
        return web.json_response(answer._asdict())

    async def _library(self, request: web.Request) -> web.Response:
        operation = request.match_info['operation']
        if operation not in LIBRARY_OPERATIONS:
            return web.json_response({'success': False, 'message': 'no library operation %r'
                                      % operation}, status=404)
        arguments = await self._arguments(request)
        library = self.backend.library
        object_id = arguments.get('id', '')
        call = {'rename': lambda: library.rename(object_id, arguments.get('new_id', '')),
                'forget': lambda: library.forget(object_id)}[operation]
        try:
            answer = Answer(True, await asyncio.get_running_loop().run_in_executor(None, call))
        except ValueError as error:
            answer = Answer(False, str(error))
        await self._refresh_state()
        return web.json_response(answer._asdict())

    # -- pushing to pages ------------------------------------------------------------------

    async def _websocket(self, request: web.Request) -> web.WebSocketResponse:
        ws = web.WebSocketResponse(heartbeat=10.0, max_msg_size=4096)
        await ws.prepare(request)
        page = _Page(ws, self.hub.streams)
        page.events.extend(self._recent)
        self._pages.add(page)
        self._on_pages_changed()
        page.wake.set()
        feeder = asyncio.create_task(self._feed(page))
        if self._state_text is None:
            await self._refresh_state()
        try:
            async for message in ws:
                if message.type != WSMsgType.TEXT:
                    continue
                try:
                    stream = json.loads(message.data).get('ack')
                except (ValueError, AttributeError):
                    continue
                if stream in page.ready:
                    page.ready[stream] = True
                    page.wake.set()
        finally:
            self._pages.discard(page)
            self._on_pages_changed()
            feeder.cancel()
        return ws

    async def _tick_state(self) -> None:
        while True:
            if self._pages:
                await self._refresh_state()
            await asyncio.sleep(self.state_period_s)

    async def _refresh_state(self) -> None:
        try:
            state = await asyncio.get_running_loop().run_in_executor(None, self.backend.state)
        except Exception as error:  # a state the node cannot build is shown, not fatal
            state = {'error': 'the console cannot read the cell state: %s' % error}
        self._state_text = json.dumps({'type': 'state', **state})
        self._wake_pages()

    async def _feed(self, page: _Page) -> None:
        loop = asyncio.get_running_loop()
        try:
            while not page.ws.closed:
                await page.wake.wait()
                page.wake.clear()
                if self._state_text is not None and self._state_text != page.state_sent:
                    page.state_sent = self._state_text
                    await self._send(page, page.state_sent)
                while page.events:
                    await self._send(page, page.events.popleft())
                for index, stream in enumerate(self.hub.streams):
                    if not page.ready[stream] or self.hub.newest_seq(stream) <= page.sent[stream]:
                        continue
                    frame = await loop.run_in_executor(None, self.hub.newest, stream)
                    if frame is None:
                        continue
                    page.ready[stream], page.sent[stream] = False, frame.seq
                    await self._send(page, FRAME_HEADER.pack(index, frame.stamp_s, frame.seq
                                                             & 0xFFFFFFFF) + frame.jpeg)
        except (ConnectionError, asyncio.TimeoutError, RuntimeError):
            await page.ws.close()

    @staticmethod
    async def _send(page: _Page, data) -> None:
        send = page.ws.send_bytes if isinstance(data, bytes) else page.ws.send_str
        await asyncio.wait_for(send(data), SEND_TIMEOUT_S)
