"""``mtmb view``: a WebSocket client (``websockets``, Foxglove's protocol) gets a joint state and a marker frame.

A composed worker runs with the viewer on; ``mtmb view`` serves its topics on a free port of 127.0.0.1. The
client subscribes to two channels, an episode runs, and the binary messages it receives decode (rclpy's CDR)
as a ``sensor_msgs/JointState`` of the robot's 32 joints and a ``visualization_msgs/MarkerArray`` of the scene.

foxglove-sdk (0.30) sends a channel's advertisement before it records the channel for that client, so a client
that subscribes at once may be told "Unknown channel ID: N" (a status message) and get nothing on it: the
clients here subscribe again when told so, as a client must.
"""

import asyncio
import json
import re
import struct
import subprocess
import sys
import threading
import time

import pytest
from rclpy.serialization import deserialize_message
from ros_session import mtmb_inproc, popen, start_node_process, stop_process_group, wait_for_node
from ros_session import test_env as child_env
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from mtmb_interfaces.msg import ContactTargets
from mtmb_ros.cli.view import LOCKSTEP
from mtmb_ros.config import load_config
from mtmb_ros.experiment.situations import sample_situation
from mtmb_ros.nodes import convert
from mtmb_ros.nodes.episode_client import EpisodeClient
from mtmb_ros.scenario.episode import Evaluator

NS = '/wview'
WANTED = {f'{NS}/joint_states': JointState, f'{NS}/markers': MarkerArray}


async def _subscribe(ws, channel_id, sid):
    await ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [{'id': sid, 'channelId': channel_id}]}))


def _refused(m):
    """Return the channel of a status message that refused a subscription to it as unknown, else None."""
    found = re.search(r'Unknown channel ID: (\d+)', m.get('message', '')) if m['op'] == 'status' else None
    return int(found.group(1)) if found else None


async def _client(port, got, ready, done, advertised):
    import websockets
    async with websockets.connect(f'ws://127.0.0.1:{port}', subprotocols=['foxglove.sdk.v1']) as ws:
        subs, channels = {}, {}      # subscription id -> topic, channel id -> subscription id
        while True:
            msg = await asyncio.wait_for(ws.recv(), 300)
            if isinstance(msg, bytes):
                op, sub, _t = struct.unpack_from('<BIQ', msg)
                assert op == 1
                got.setdefault(subs[sub], []).append(msg[13:])
                if all(len(got.get(t, ())) >= 2 for t in WANTED):
                    done.set()
                    return
                continue
            m = json.loads(msg)
            refused = _refused(m)
            if refused in channels:
                await asyncio.sleep(0.1)
                await _subscribe(ws, refused, channels[refused])
            if m['op'] == 'advertise':
                advertised.update(ch['topic'] for ch in m['channels'])
                for ch in m['channels']:
                    if ch['topic'] in WANTED and ch['topic'] not in subs.values():
                        assert (ch['encoding'], ch['schemaEncoding']) == ('cdr', 'ros2msg')
                        sid = len(subs) + 1
                        subs[sid] = ch['topic']
                        channels[ch['id']] = sid
                        await _subscribe(ws, ch['id'], sid)
                if len(subs) == len(WANTED):
                    ready.set()


@pytest.mark.ros
def test_a_websocket_client_decodes_a_joint_state_and_a_marker_frame(ros_client):
    node, ex = ros_client
    worker = start_node_process('mtmb_ros.nodes.worker', NS, '-p', 'viewer_rate:=30')
    view = popen([sys.executable, '-m', 'mtmb_ros.cli.main', 'view', '--port', '0'], env=child_env(),
                 stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    got, ready, done, errors, advertised = {}, threading.Event(), threading.Event(), [], set()
    try:
        line = view.stdout.readline()
        assert line.startswith('Serving on ws://127.0.0.1:'), line + view.stderr.read()
        port = int(line.rsplit(':', 1)[1])
        log = []
        threading.Thread(target=lambda: log.extend(iter(view.stdout.readline, '')), daemon=True).start()
        stderr_lines = []        # read, or a full pipe would stop the server
        threading.Thread(target=lambda: stderr_lines.extend(iter(view.stderr.readline, '')), daemon=True).start()

        def run():
            try:
                asyncio.run(_client(port, got, ready, done, advertised))
            except Exception as e:       # reported by the assertions below
                errors.append(e)
                ready.set()
                done.set()
        client_thread = threading.Thread(target=run, daemon=True)
        client_thread.start()
        wait_for_node(f'{NS}/sim_node', timeout=60.0, proc=worker)
        assert ready.wait(300) and not errors, errors
        ev = Evaluator(load_config())
        s = sample_situation(0, 0, ev)
        client = EpisodeClient(node, NS)
        client.wait_ready(ex)
        end = time.monotonic() + 240
        while not done.is_set():        # an episode a round, until the server has forwarded both topics
            assert time.monotonic() < end, (f'not both topics received: {sorted(got)}; mtmb view said {log}; '
                                            f'on stderr {stderr_lines}')
            client.run(ex, convert.situation_to_msg(s), ContactTargets.HANDS_RIGHT, (-0.75, 0.25))
            done.wait(2)
        client_thread.join(10)
        assert not errors, (errors, sorted(got), log)
        # A client that comes after the latched robot_description was sent gets it, as a transient local
        # subscriber would.
        description = asyncio.run(_late_client(port, f'{NS}/robot_description'))
    finally:
        stop_process_group(view)
        stop_process_group(worker)
    assert '<robot name="talos"' in deserialize_message(description, String).data
    js = deserialize_message(got[f'{NS}/joint_states'][-1], JointState)
    assert len(js.name) == len(js.position) == 32 and 'leg_left_1_joint' in js.name
    frame = deserialize_message(got[f'{NS}/markers'][-1], MarkerArray)
    assert {(m.ns, m.id) for m in frame.markers} == {('wall', 0), ('targets', 0), ('targets', 1)}
    assert all(m.header.frame_id == 'world' for m in frame.markers)
    assert not {t for t in advertised if t.rsplit('/', 1)[-1] in LOCKSTEP}
    assert {f'{NS}/tf', f'{NS}/tf_static', f'{NS}/robot_meshes', f'{NS}/robot_description'} <= advertised


async def _late_client(port, topic):
    """Connect, subscribe to ``topic`` and return the first message's payload."""
    import websockets
    async with websockets.connect(f'ws://127.0.0.1:{port}', subprotocols=['foxglove.sdk.v1']) as ws:
        while True:
            msg = await asyncio.wait_for(ws.recv(), 30)
            if isinstance(msg, bytes):
                return msg[13:]
            m = json.loads(msg)
            refused = _refused(m)
            if refused is not None:
                await asyncio.sleep(0.1)
                await _subscribe(ws, refused, 1)
            for ch in m.get('channels', []) if m['op'] == 'advertise' else []:
                if ch['topic'] == topic:
                    await _subscribe(ws, ch['id'], 1)


def test_bad_ports_and_a_port_in_use_are_clear_errors(capsys):
    from mtmb_ros.bag.live import FoxgloveSink
    code, _ = mtmb_inproc('view', '--port', '70000')
    assert code == 1 and '--port must be in [0, 65535]' in capsys.readouterr().err
    taken = FoxgloveSink(port=0)
    try:
        code, _ = mtmb_inproc('view', '--port', str(taken.port), '--duration', '1')
        assert code == 1 and f'cannot serve on 127.0.0.1:{taken.port}' in capsys.readouterr().err
    finally:
        taken.close()
