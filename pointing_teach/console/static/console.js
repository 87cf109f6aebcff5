// Copyright 2026 The pointing_teach authors. Licensed under the Apache License, Version 2.0.
// The console page: frames and state over one WebSocket, actions as POSTs of JSON.
'use strict';

const STREAMS = ['camera', 'teach', 'find'];
const token = new URLSearchParams(location.search).get('token') || '';
const $ = (id) => document.getElementById(id);
// What the page saw, for the tests and the benchmark: frames shown and their latency.
const stats = { started: Date.now(), streams: {}, stop: [] };
for (const stream of STREAMS) stats.streams[stream] = { shown: 0, latencies_ms: [] };
window.consoleStats = stats;
let socket = null;

function withToken(path) {
  return token ? path + (path.includes('?') ? '&' : '?') + 'token=' + encodeURIComponent(token) : path;
}

function logLine(text, good) {
  const item = document.createElement('li');
  item.textContent = new Date().toLocaleTimeString() + ' ' + text;
  if (good !== undefined) item.className = good ? 'good' : 'bad';
  $('log').prepend(item);
  while ($('log').children.length > 50) $('log').lastChild.remove();
}

async function post(path, body) {
  try {
    const response = await fetch(path, {
      method: 'POST', body: JSON.stringify(body),
      headers: { 'Content-Type': 'application/json', 'X-Console-Token': token },
    });
    return await response.json();
  } catch (error) {
    return { success: false, message: 'the console does not answer: ' + error };
  }
}

async function act(action) {
  const argument = action === 'teach' ? $('label').value.trim()
    : action === 'find' ? $('object').value : '';
  $('answer').textContent = action + ': …';
  $('answer').className = 'answer';
  const clicked = performance.now();
  const clickedAt = Date.now();
  const answer = await post('api/action/' + action, { argument });
  if (action === 'stop') {
    stats.stop.push({ clicked_at_ms: clickedAt, round_trip_ms: performance.now() - clicked, ...answer });
  }
  $('answer').textContent = action + ': ' + answer.message;
  $('answer').className = 'answer ' + (answer.success ? 'good' : 'bad');
  logLine(action + ': ' + answer.message, answer.success);
  if (action === 'find') showVerdict(answer);
  if (action === 'teach' && answer.success) $('label').value = '';
  return answer;
}

function showVerdict(answer) {
  const absent = / not in the latest image/.test(answer.message);
  $('verdict').textContent = answer.success ? 'found' : absent ? 'NOT HERE' : '';
  $('verdict').className = answer.success ? 'found' : absent ? 'absent' : '';
}

function showFrame(data) {
  const view = new DataView(data);
  const stream = STREAMS[view.getUint8(0)];
  const stamp = view.getFloat64(1, true);
  const image = $(stream);
  const url = URL.createObjectURL(new Blob([data.slice(13)], { type: 'image/jpeg' }));
  image.onload = image.onerror = () => {
    const old = image.dataset.url;
    image.dataset.url = url;
    if (old) URL.revokeObjectURL(old);
    const record = stats.streams[stream];
    record.shown += 1;
    record.latencies_ms.push(Date.now() - stamp * 1000);
    if (record.latencies_ms.length > 5000) record.latencies_ms.shift();
    if (socket && socket.readyState === WebSocket.OPEN) socket.send(JSON.stringify({ ack: stream }));
  };
  image.src = url;
}

function showArm(arm) {
  $('arm-link').textContent = arm.message;
  $('arm-link').className = arm.connected ? 'good' : 'bad';
  $('arm-motion').textContent = arm.motion;
  $('arm-pose').textContent = arm.pose_mm
    ? 'tool at (' + arm.pose_mm.map((v) => v.toFixed(1)).join(', ') + ') mm' : '';
  $('arm-alarms').textContent = 'alarms: ' + arm.alarms;
  $('arm-alarms').className = arm.alarms === 'none' ? '' : 'bad';
}

let shownLibrary = '';
function showLibrary(entries, problems) {
  const text = JSON.stringify([entries, problems]);
  if (text === shownLibrary) return;
  shownLibrary = text;
  $('library-problems').textContent = problems.join('; ');
  const grid = $('library');
  grid.replaceChildren();
  const select = $('object');
  const chosen = select.value;
  select.replaceChildren(new Option('most recently taught', ''));
  for (const entry of entries) {
    select.append(new Option(entry.id, entry.id, false, entry.id === chosen));
    const card = document.createElement('div');
    card.className = 'card';
    card.dataset.id = entry.id;
    const image = document.createElement('img');
    image.alt = entry.id;
    image.src = withToken('exemplar/' + encodeURIComponent(entry.id) + '?v=' + encodeURIComponent(entry.taught_at));
    const name = document.createElement('strong');
    name.textContent = entry.id;
    const date = document.createElement('div');
    date.textContent = new Date(entry.taught_at).toLocaleString();
    const rename = document.createElement('input');
    rename.placeholder = 'new id';
    const renameButton = document.createElement('button');
    renameButton.textContent = 'Rename';
    renameButton.onclick = () => library('rename', { id: entry.id, new_id: rename.value.trim() });
    const forget = document.createElement('button');
    forget.textContent = 'Forget';
    forget.onclick = () => library('forget', { id: entry.id });
    card.append(image, name, date, rename, renameButton, forget);
    grid.append(card);
  }
}

async function library(operation, body) {
  const answer = await post('api/library/' + operation, body);
  $('answer').textContent = operation + ': ' + answer.message;
  $('answer').className = 'answer ' + (answer.success ? 'good' : 'bad');
  logLine(operation + ': ' + answer.message, answer.success);
}

function showState(state) {
  if (state.error) { $('answer').textContent = state.error; return; }
  showArm(state.arm);
  $('calibration').textContent = state.calibration.message;
  $('calibration').className = state.calibration.calibrated ? 'good' : 'bad';
  showLibrary(state.library, state.library_problems);
  const rate = stats.streams.camera;
  $('camera-rate').textContent = rate.shown ? '(' + rate.shown + ' frames)' : '(no frame yet)';
}

function connect() {
  const scheme = location.protocol === 'https:' ? 'wss://' : 'ws://';
  socket = new WebSocket(scheme + location.host + withToken('/ws'));
  socket.binaryType = 'arraybuffer';
  socket.onopen = () => { $('link').textContent = 'connected'; $('link').className = 'good'; };
  socket.onclose = () => {
    $('link').textContent = 'disconnected: reconnecting…';
    $('link').className = 'bad';
    setTimeout(connect, 1000);
  };
  socket.onmessage = (message) => {
    if (typeof message.data !== 'string') return showFrame(message.data);
    const data = JSON.parse(message.data);
    if (data.type === 'state') showState(data);
    if (data.type === 'event') logLine(data.text);
  };
}

for (const button of document.querySelectorAll('button[data-action]')) {
  button.onclick = () => act(button.dataset.action);
}
$('stop').onclick = () => act('stop');
connect();
