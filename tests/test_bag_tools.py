"""`ros2 bag record|play|info` and `vaa bag repair` with real processes over DDS.

A real publisher process (nodes/bag_talker.py: numbered IMU, mocap, estimator
and latched FSM messages) is recorded by the recorder process; independent
readers (rosbags with the vaa_msgs types registered from the schemas stored in
the bag, and mcap + mcap_ros2) decode every message; the bag is played back
into a second recorder; a SIGKILLed recorder's bag is repaired.

The main recording is shared by several tests (module scope), so it gets its
own private ROS_DOMAIN_ID like the ``ros_env`` fixture gives each function.
"""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
from processes import stop
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from vaa_bag import type_hash

NODES = Path(__file__).parent / 'nodes'
TOPICS = {'/uav/imu': 'sensor_msgs/msg/Imu', '/gs/mocap/pose': 'geometry_msgs/msg/PoseStamped',
          '/uav/estimator/state': 'vaa_msgs/msg/EstimatorState',
          '/gs/fsm/state': 'vaa_msgs/msg/FsmState'}
COUNT = 600                                           # IMU messages (200 Hz, 3 s)
EXPECTED = {'/uav/imu': COUNT, '/gs/mocap/pose': COUNT // 2,
            '/uav/estimator/state': COUNT // 4, '/gs/fsm/state': 1}
SEPARATOR = '=' * 80


class Output:
    """Collects a process's output lines in a thread, so waiting never blocks on a pipe."""

    def __init__(self, stream) -> None:
        self.lines: list[str] = []
        self._cv = threading.Condition()
        self._thread = threading.Thread(target=self._pump, args=(stream,), daemon=True)
        self._thread.start()

    def _pump(self, stream) -> None:
        for line in stream:
            with self._cv:
                self.lines.append(line.rstrip('\n'))
                self._cv.notify_all()

    def wait_for(self, prefix: str, timeout: float) -> str | None:
        deadline = time.monotonic() + timeout
        with self._cv:
            while True:
                for line in self.lines:
                    if line.startswith(prefix):
                        return line
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return None
                self._cv.wait(remaining)

    def wait_for_text(self, text: str, timeout: float) -> bool:
        """Whether a line containing ``text`` came within ``timeout`` s."""
        deadline = time.monotonic() + timeout
        with self._cv:
            while not any(text in line for line in self.lines):
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return False
                self._cv.wait(remaining)
            return True

    def text(self) -> str:
        self._thread.join(timeout=5)
        return '\n'.join(self.lines)


class Proc:
    """A subprocess with both outputs collected."""

    def __init__(self, args: list[str], env: dict[str, str]) -> None:
        self.popen = subprocess.Popen(args, env=env, stdout=subprocess.PIPE,
                                      stderr=subprocess.PIPE, text=True)
        self.out = Output(self.popen.stdout)
        self.err = Output(self.popen.stderr)

    def finish(self, sig: int = signal.SIGINT, timeout: float = 30.0) -> int:
        if self.popen.poll() is None:
            self.popen.send_signal(sig)
        try:
            return self.popen.wait(timeout=timeout)
        finally:
            stop(self.popen)

    def describe(self) -> str:
        return f'stdout:\n{self.out.text()}\nstderr:\n{self.err.text()}'


def bag_cli(*args: str) -> list[str]:
    return [sys.executable, '-m', 'vaa_ros2cli.bag', *args]


def talker(env: dict[str, str], count: int) -> Proc:
    return Proc([sys.executable, str(NODES / 'bag_talker.py'), '--ros-args', '-p',
                 f'count:={count}'], env)


def metadata_of(bag: Path) -> dict:
    return yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']


@pytest.fixture(scope='module')
def bag_env(module_ros_env) -> dict[str, str]:
    return module_ros_env


@pytest.fixture(scope='module')
def recording(tmp_path_factory, bag_env):
    """The talker's stream recorded with a size limit (so the bag is split in several files)."""
    bag = tmp_path_factory.mktemp('rec') / 'flight'
    recorder = Proc(bag_cli('record', '-o', str(bag), '--topics', *TOPICS, '-b', '60000'),
                    bag_env)
    source = talker(bag_env, COUNT)
    try:
        done = source.out.wait_for('done', timeout=90)
        assert done, f'talker did not finish: {source.describe()}\n{recorder.describe()}'
        time.sleep(1.0)   # the last best-effort samples are in flight
        assert recorder.finish() == 0, recorder.describe()
    finally:
        recorder.finish()
        source.finish()
    return bag, recorder.out.text()


def rosbags_store(reader: Reader):
    """A Jazzy typestore plus every type whose definition the bag's schemas carry."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for connection in reader.connections:
        blocks = connection.msgdef.data.split('\n' + SEPARATOR + '\n')
        names = [connection.msgtype]
        for block in blocks[1:]:
            header, _, text = block.partition('\n')
            package, name = header.removeprefix('MSG: ').split('/')
            names.append(f'{package}/msg/{name}')
            blocks[blocks.index(block)] = text
        for name, text in zip(names, blocks, strict=True):
            if name not in store.fielddefs:
                types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


def sequence_of(topic: str, msg) -> int:
    if topic == '/uav/imu':
        return int(msg.angular_velocity.x)
    if topic == '/gs/mocap/pose':
        return int(msg.pose.position.x)
    if topic == '/uav/estimator/state':
        return int(msg.aiding_resets)
    return int(msg.state)


# --- the recorded bag, read by independent readers ---------------------------------------------

def test_rosbags_decodes_every_published_message_in_order_with_vaa_msgs_from_the_bag(recording):
    bag, _ = recording
    with Reader(bag) as reader:
        assert 'vaa_msgs/msg/EstimatorState' not in get_typestore(Stores.ROS2_JAZZY).fielddefs
        store = rosbags_store(reader)
        seen: dict[str, list[int]] = {}
        for connection, _, raw in reader.messages():
            msg = store.deserialize_cdr(raw, connection.msgtype)
            seen.setdefault(connection.topic, []).append(sequence_of(connection.topic, msg))
        assert {c.topic: c.msgtype for c in reader.connections} == TOPICS
    expected = {t: list(range(n)) for t, n in EXPECTED.items()}
    expected['/gs/fsm/state'] = [7]
    assert seen == expected


def test_mcap_ros2_decodes_every_message_of_every_split_file(recording):
    bag, _ = recording
    counts: dict[str, int] = {}
    offsets = []
    for name in metadata_of(bag)['relative_file_paths']:
        with open(bag / name, 'rb') as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            assert reader.get_header().profile == 'ros2'
            for schema, channel, message, msg in reader.iter_decoded_messages():
                assert schema.name == TOPICS[channel.topic] and schema.encoding == 'ros2msg'
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
                if channel.topic != '/gs/fsm/state':   # the only one without a stamp
                    stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
                    offsets.append(abs(message.publish_time - stamp))
    assert counts == EXPECTED
    assert len(offsets) == sum(EXPECTED.values()) - 1
    assert max(offsets) < 1e9 and sorted(offsets)[len(offsets) // 2] < 5e6


def test_log_and_publish_times_are_the_middlewares_receive_and_source_times(recording):
    bag, _ = recording
    delays = []
    for name in metadata_of(bag)['relative_file_paths']:
        with open(bag / name, 'rb') as stream:
            for _, _, message in make_reader(stream).iter_messages():
                delays.append(message.log_time - message.publish_time)
    assert min(delays) >= 0 and sorted(delays)[len(delays) // 2] < 20_000_000


def test_the_bag_records_the_offered_qos_and_type_hash_of_each_topic(recording):
    bag, _ = recording
    topics = {t['topic_metadata']['name']: t['topic_metadata']
              for t in metadata_of(bag)['topics_with_message_count']}
    assert {n: t['type'] for n, t in topics.items()} == TOPICS
    for name, meta in topics.items():
        assert meta['type_description_hash'] == type_hash(TOPICS[name])
        assert len(meta['offered_qos_profiles']) == 1
    qos = {n: (t['offered_qos_profiles'][0]['reliability'],
               t['offered_qos_profiles'][0]['durability']) for n, t in topics.items()}
    assert qos == {'/uav/imu': ('best_effort', 'volatile'),
                   '/gs/mocap/pose': ('best_effort', 'volatile'),
                   '/uav/estimator/state': ('reliable', 'volatile'),
                   '/gs/fsm/state': ('reliable', 'transient_local')}
    first = metadata_of(bag)['relative_file_paths'][0]
    with open(bag / first, 'rb') as stream:
        channels = make_reader(stream).get_summary().channels.values()
    for channel in channels:
        assert channel.message_encoding == 'cdr'
        assert channel.metadata['topic_type_hash'] == type_hash(TOPICS[channel.topic])
        assert yaml.safe_load(channel.metadata['offered_qos_profiles']) == topics[
            channel.topic]['offered_qos_profiles']


def test_a_size_limit_splits_the_recording_into_numbered_files_all_in_metadata(recording):
    bag, _ = recording
    info = metadata_of(bag)
    names = info['relative_file_paths']
    assert len(names) >= 3 and names == [f'flight_{k}.mcap' for k in range(len(names))]
    assert sorted(p.name for p in bag.iterdir()) == sorted([*names, 'metadata.yaml'])
    assert sum(f['message_count'] for f in info['files']) == info['message_count'] == sum(
        EXPECTED.values())


def test_the_recorder_reports_what_it_received_wrote_and_lost(recording):
    _, out = recording
    total = sum(EXPECTED.values())
    assert f'Total: received {total}, written {total}, lost 0 ' in out
    assert f'  /uav/imu: received {COUNT}, written {COUNT}, lost 0' in out


def test_bag_info_prints_the_rosbag2_summary_layout(recording, bag_env):
    bag, _ = recording
    env = dict(bag_env, TZ='UTC')
    result = subprocess.run(bag_cli('info', str(bag)), env=env, capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    files = metadata_of(bag)['relative_file_paths']
    assert lines[0] == '' and lines[1] == f'Files:             {files[0]}'
    assert lines[2:1 + len(files)] == [' ' * 19 + name for name in files[1:]]
    rest = lines[1 + len(files):]
    labels = [line[:19] for line in rest]
    assert labels[:7] == ['Bag size:          ', 'Storage id:        ', 'ROS Distro:        ',
                          'Duration:          ', 'Start:             ', 'End:               ',
                          'Messages:          ']
    assert re.fullmatch(r'Bag size:          \d+\.\d (KiB|MiB)', rest[0])
    assert rest[1:3] == ['Storage id:        mcap', 'ROS Distro:        jazzy']
    assert re.fullmatch(r'Duration:          \d+\.\d{9}s', rest[3])
    stamp = r'[A-Z][a-z]{2} [ \d]\d \d{4} \d\d:\d\d:\d\d\.\d{9} \(\d+\.\d{9}\)'
    assert re.fullmatch(r'Start:             ' + stamp, rest[4])
    assert re.fullmatch(r'End:               ' + stamp, rest[5])
    assert rest[6] == f'Messages:          {sum(EXPECTED.values())}'
    topic_lines = rest[7:7 + len(TOPICS)]
    assert topic_lines[0].startswith('Topic information: ')
    assert [line[19:] for line in topic_lines] == [
        f'Topic: {name} | Type: {TOPICS[name]} | Count: {EXPECTED[name]} | '
        'Serialization Format: cdr' for name in sorted(TOPICS)]
    assert rest[7 + len(TOPICS):] == ['Service:           0', 'Service information: ']


# --- playback ---------------------------------------------------------------------------------

def messages_by_topic(bag: Path) -> dict[str, list[bytes]]:
    with Reader(bag) as reader:
        out: dict[str, list[bytes]] = {}
        for connection, _, raw in reader.messages():
            out.setdefault(connection.topic, []).append(raw)
    return out


def test_record_play_record_preserves_bytes_counts_and_order(recording, bag_env, tmp_path):
    bag, _ = recording
    again = tmp_path / 'again'
    recorder = Proc(bag_cli('record', '-o', str(again), '--topics', *TOPICS), bag_env)
    player = Proc(bag_cli('play', str(bag), '-d', '3'), bag_env)
    try:
        assert player.popen.wait(timeout=90) == 0, player.describe()
        assert recorder.finish() == 0, recorder.describe()
    finally:
        player.finish()
        recorder.finish()
    assert player.out.wait_for('Played 1051 messages on 4 topic(s)', timeout=1), player.describe()
    original, replayed = messages_by_topic(bag), messages_by_topic(again)
    assert {t: len(m) for t, m in replayed.items()} == EXPECTED
    for topic in TOPICS:
        assert replayed[topic] == original[topic], f'{topic} differs after play -> record'
    played = {t['topic_metadata']['name']: t['topic_metadata']['offered_qos_profiles'][0]
              for t in metadata_of(again)['topics_with_message_count']}
    assert played['/uav/imu']['reliability'] == 'best_effort'
    assert played['/gs/fsm/state']['durability'] == 'transient_local'


def test_play_selects_remaps_speeds_up_and_publishes_the_clock(recording, ros_env, tmp_path):
    bag, _ = recording
    out = tmp_path / 'fast'
    recorder = Proc(bag_cli('record', '-o', str(out), '-a'), ros_env)
    player = Proc(bag_cli('play', str(bag), '--topics', '/uav/imu', '--remap',
                          '/uav/imu:=/replay/imu', '-r', '2', '--clock', '50', '-d', '3'),
                  ros_env)
    try:
        assert player.popen.wait(timeout=90) == 0, player.describe()
        time.sleep(0.5)
        assert recorder.finish() == 0, recorder.describe()
    finally:
        player.finish()
        recorder.finish()
    original = messages_by_topic(bag)
    with Reader(out) as reader:
        topics = {c.topic for c in reader.connections}
        times = {'/replay/imu': [], '/clock': []}
        clock_values = []
        store = get_typestore(Stores.ROS2_JAZZY)
        for connection, t, raw in reader.messages():
            if connection.topic in times:
                times[connection.topic].append(t)
            if connection.topic == '/clock':
                clock = store.deserialize_cdr(raw, connection.msgtype).clock
                clock_values.append(clock.sec * 10**9 + clock.nanosec)
    assert '/replay/imu' in topics and '/clock' in topics
    assert not topics & {'/uav/imu', '/gs/mocap/pose', '/uav/estimator/state', '/gs/fsm/state'}
    assert messages_by_topic(out)['/replay/imu'] == original['/uav/imu']
    span = (times['/replay/imu'][-1] - times['/replay/imu'][0]) / 1e9
    assert span == pytest.approx((COUNT - 1) * 0.005 / 2, rel=0.25)
    assert len(clock_values) >= 0.5 * 50 * span
    assert clock_values == sorted(clock_values)
    info = metadata_of(bag)
    start = info['starting_time']['nanoseconds_since_epoch']
    assert start <= clock_values[0] and clock_values[-1] <= start + info['duration'][
        'nanoseconds'] + 1_000_000_000


# --- a killed recorder ------------------------------------------------------------------------

def stream_messages(path: Path) -> tuple[int, bool]:
    """Messages the mcap non-seeking reader gets from a file, and whether it reached the end."""
    from mcap.records import Message

    count = 0
    with open(path, 'rb') as stream:
        try:
            for record in StreamReader(stream, validate_crcs=True).records:
                count += isinstance(record, Message)
        except Exception:  # the truncated end
            return count, False
    return count, True


def test_a_second_publisher_joining_a_recorded_topic_is_not_taken_for_lost_messages(
        bag_env, tmp_path):
    # Two publishers interleave their own sequence numbers: the recorder must stop comparing
    # them the moment the second one is matched, not at its next once-a-second check (the
    # recorded /rosout of a graph showed 41 "publisher sequence gaps" that were no loss).
    bag = tmp_path / 'two'
    recorder = Proc(bag_cli('record', '-o', str(bag), '--topics', '/two_talkers'), bag_env)
    pub = [sys.executable, '-m', 'vaa_ros2cli', 'topic', 'pub', '-r', '100',
           '/two_talkers', 'std_msgs/msg/String']
    first = second = None
    try:
        first = Proc([*pub, 'data: first'], bag_env)
        subscribed = recorder.err.wait_for_text("Subscribed to topic '/two_talkers'", 60)
        assert subscribed, recorder.describe()
        time.sleep(1.0)
        second = Proc([*pub, 'data: second'], bag_env)
        time.sleep(3.0)
        second.finish()
        first.finish()
        time.sleep(0.5)
        assert recorder.finish() == 0, recorder.describe()
    finally:
        recorder.finish()
        for proc in (first, second):
            if proc is not None:
                proc.finish()
    out = recorder.out.text()
    match = re.search(r'/two_talkers: received (\d+), written (\d+), lost (\d+)', out)
    assert match, recorder.describe()
    received, written, lost = map(int, match.groups())
    assert received > 300 and written == received, out
    assert lost == 0 and 'publisher sequence gaps 0' in out, out


def test_a_sigkilled_recorder_leaves_readable_chunks_and_repair_regenerates_metadata(
        ros_env, tmp_path):
    bag = tmp_path / 'killed'
    recorder = Proc(bag_cli('record', '-o', str(bag), '--topics', *TOPICS,
                            '--flush-interval', '0.5'), ros_env)
    source = talker(ros_env, 0)
    try:
        assert source.out.wait_for('started', timeout=60), source.describe()
        time.sleep(3.0)
        recorder.popen.send_signal(signal.SIGKILL)
        recorder.popen.wait(timeout=10)
    finally:
        recorder.finish()
        source.finish()
    assert not (bag / 'metadata.yaml').exists()
    mcap = bag / 'killed_0.mcap'
    readable, reached_end = stream_messages(mcap)
    assert not reached_end
    assert readable > 300, f'only {readable} messages in complete chunks after ~3 s at 350/s'
    with pytest.raises(Exception):  # noqa: B017 - any error: the seeking readers refuse it
        with open(mcap, 'rb') as stream:
            make_reader(stream).get_summary()
    result = subprocess.run([sys.executable, '-m', 'vaa_tools.cli', 'bag', 'repair', str(bag)],
                            env=ros_env, capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert f'Recovered {readable} messages on 4 topics' in result.stdout
    assert 'killed_0.mcap: rewritten' in result.stdout
    info = metadata_of(bag)
    assert info['message_count'] == readable
    with Reader(bag) as reader:
        assert reader.message_count == readable
        store = rosbags_store(reader)
        imu = [sequence_of('/uav/imu', store.deserialize_cdr(raw, c.msgtype))
               for c, _, raw in reader.messages() if c.topic == '/uav/imu']
    assert imu == list(range(len(imu)))   # the complete chunks, from the first message on


# --- command line -----------------------------------------------------------------------------

# Every verb's help is checked in process (vaa_tools/test/test_bag_cli.py); one process per
# entry point keeps the `python -m` wiring tested.
@pytest.mark.parametrize('command', [
    bag_cli('--help'), [sys.executable, '-m', 'vaa_tools.cli', 'bag', 'repair', '--help'],
])
def test_every_entry_point_prints_its_help(command, bag_env):
    result = subprocess.run(command, env=bag_env, capture_output=True, text=True, timeout=60)
    assert result.returncode == 0 and result.stdout.startswith('usage: '), result.stderr


def test_info_of_a_directory_without_metadata_is_one_line_naming_repair(tmp_path, bag_env):
    (tmp_path / 'nometa').mkdir()
    result = subprocess.run(bag_cli('info', str(tmp_path / 'nometa')), env=bag_env,
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 1
    assert result.stderr.count('\n') == 1 and 'vaa bag repair' in result.stderr
