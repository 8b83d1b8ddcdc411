"""`ros2 bag` grammar, errors, and the pure rules of the recorder and player."""

from __future__ import annotations

import pytest

from vaa_bag import BagWriter, QosProfile
from vaa_ros2cli.bag import build_parser, main
from vaa_ros2cli.bag.selection import (
    SequenceTracker,
    TopicCounts,
    TopicSelector,
    is_hidden,
    parse_custom_data,
    parse_remaps,
    playback_qos,
    resolve_topic,
    subscription_qos,
)
from vaa_tools import cli

BEST_EFFORT = QosProfile(reliability='best_effort', depth=5).to_dict()
RELIABLE = QosProfile().to_dict()
LATCHED = QosProfile(durability='transient_local', depth=1).to_dict()


@pytest.mark.parametrize('verb', ['record', 'play', 'info', 'reindex'])
def test_every_verb_has_a_help_that_exits_zero(verb, capsys):
    with pytest.raises(SystemExit) as exc:
        main([verb, '--help'])
    assert exc.value.code == 0
    assert f'usage: ros2 bag {verb}' in capsys.readouterr().out


def test_vaa_bag_repair_has_a_help(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(['bag', 'repair', '--help'])
    assert exc.value.code == 0
    assert 'usage: vaa bag repair' in capsys.readouterr().out


def test_record_grammar_matches_rosbag2():
    args = build_parser().parse_args([
        'record', '-o', 'out', '--topics', '/a', 'b', '-b', '1000', '-d', '2.5',
        '--compression-mode', 'file', '--compression-format', 'zstd', '-e', 'imu', '-x', 'mag',
        '--exclude-topics', '/c', '--storage-preset-profile', 'zstd_fast', '-s', 'mcap'])
    assert (args.output, args.topics, args.max_bag_size, args.max_bag_duration) == (
        'out', ['/a', 'b'], 1000, 2.5)
    assert (args.compression_mode, args.compression_format, args.regex) == ('file', 'zstd',
                                                                            'imu')
    assert build_parser().parse_args(['record', '-a']).all
    assert build_parser().parse_args(['record', '/x', '/y']).topics_positional == ['/x', '/y']


def test_play_grammar_matches_rosbag2():
    args = build_parser().parse_args([
        'play', 'bag', '-r', '2', '-l', '--topics', '/a', '/b', '--start-offset', '1.5', '-d',
        '0.5', '--remap', '/a:=/c', '--clock'])
    assert (args.bag_path, args.rate, args.loop, args.topics) == ('bag', 2.0, True, ['/a', '/b'])
    assert (args.start_offset, args.delay, args.remap, args.clock) == (1.5, 0.5, ['/a:=/c'], 40)
    assert build_parser().parse_args(['play', 'bag', '--clock', '100']).clock == 100
    assert build_parser().parse_args(['play', 'bag']).clock == 0


@pytest.mark.parametrize('argv', [['play', 'bag', '-r', '0'], ['play', 'bag', '-d', '-1'],
                                  ['record', '-b', '-5', '-a'], ['info'], []])
def test_malformed_arguments_exit_with_a_usage_error(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert 'error:' in capsys.readouterr().err


@pytest.mark.parametrize('argv, named', [
    (['record'], 'no topics to record'),
    (['record', '-a', '--compression-mode', 'message', '--compression-format', 'zstd'],
     'message'),
    (['record', '-a', '--compression-mode', 'file'], '--compression-format zstd'),
    (['record', '-a', '-e', '('], '--regex'),
    (['play', '/nonexistent/bag'], '/nonexistent/bag'),
    (['info', '/nonexistent/bag'], '/nonexistent/bag'),
    (['reindex', '/nonexistent/bag'], '/nonexistent/bag'),
])
def test_errors_are_one_line_on_stderr_with_exit_code_1(argv, named, capsys, tmp_path,
                                                        monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and named in err and err.startswith('ros2 bag ')
    assert list(tmp_path.iterdir()) == []     # no bag directory was created


def test_record_refuses_an_existing_output_directory(tmp_path, capsys):
    (tmp_path / 'old').mkdir()
    assert main(['record', '-a', '-o', str(tmp_path / 'old')]) == 1
    assert 'already exists' in capsys.readouterr().err


def test_reindex_regenerates_the_metadata_of_a_bag(tmp_path, capsys):
    with BagWriter(tmp_path / 'b') as bag:
        bag.add_topic('/x', 'std_msgs/msg/String')
        bag.write('/x', b'\x00\x01\x00\x00\x02\x00\x00\x00a\x00', 5)
    (tmp_path / 'b' / 'metadata.yaml').unlink()
    assert main(['reindex', str(tmp_path / 'b')]) == 0
    assert 'Recovered 1 messages on 1 topics' in capsys.readouterr().out
    assert (tmp_path / 'b' / 'metadata.yaml').is_file()


# --- pure rules -------------------------------------------------------------------------------

def test_topic_selection_follows_rosbag2():
    explicit = TopicSelector(topics=frozenset({'/a', '/_hidden'}))
    assert explicit.wants('/a') and explicit.wants('/_hidden') and not explicit.wants('/b')
    assert explicit.explicit_only
    everything = TopicSelector(all_topics=True, exclude_regex='^/gs',
                               exclude_topics=frozenset({'/rosout'}))
    assert everything.wants('/uav/imu') and not everything.wants('/gs/setpoint')
    assert not everything.wants('/rosout') and not everything.wants('/a/_service_event')
    assert TopicSelector(all_topics=True, include_hidden=True).wants('/a/_x')
    pattern = TopicSelector(regex='imu')
    assert pattern.wants('/uav/imu/raw') and not pattern.wants('/uav/mag')
    assert not pattern.explicit_only
    assert is_hidden('/a/_b') and not is_hidden('/a/b_')
    with pytest.raises(ValueError, match='--exclude-regex'):
        TopicSelector(exclude_regex='[')


def test_the_recorder_subscribes_so_that_every_publisher_matches():
    assert subscription_qos([RELIABLE]) == {'reliability': 'reliable', 'durability': 'volatile',
                                            'history': 'keep_last', 'depth': 5000}
    assert subscription_qos([RELIABLE, BEST_EFFORT])['reliability'] == 'best_effort'
    assert subscription_qos([LATCHED])['durability'] == 'transient_local'
    assert subscription_qos([LATCHED, RELIABLE])['durability'] == 'volatile'


def test_the_player_offers_what_all_recorded_publishers_offered():
    assert playback_qos([BEST_EFFORT]) == {'reliability': 'best_effort',
                                           'durability': 'volatile', 'history': 'keep_last',
                                           'depth': 5}
    assert playback_qos([LATCHED])['durability'] == 'transient_local'
    assert playback_qos([LATCHED, BEST_EFFORT]) == {
        'reliability': 'best_effort', 'durability': 'volatile', 'history': 'keep_last',
        'depth': 5}
    unknown_depth = dict(RELIABLE, history='unknown', depth=0)
    assert playback_qos([unknown_depth])['depth'] == 10
    assert playback_qos([])['reliability'] == 'reliable'


def test_remaps_and_custom_data_parse_and_refuse_malformed_rules():
    assert parse_remaps(['/a:=/b', 'c:=d']) == {'/a': '/b', '/c': '/d'}
    with pytest.raises(ValueError, match='from:=to'):
        parse_remaps(['/a=/b'])
    assert parse_custom_data(['k=v=w']) == {'k': 'v=w'}
    with pytest.raises(ValueError, match='KEY=VALUE'):
        parse_custom_data(['novalue'])
    assert resolve_topic('chatter') == '/chatter'


def test_sequence_gaps_count_missing_numbers_and_ignore_restarts():
    tracker = SequenceTracker()
    assert [tracker.observe(s) for s in (5, 6, 9, 10, 2, 3)] == [0, 0, 2, 0, 0, 0]
    tracker.start(2)                     # two publishers: numbers are not compared
    assert tracker.observe(1) == 0 and tracker.observe(100) == 0
    counts = TopicCounts(queue_dropped=2, rmw_lost=3, sequence_gaps=5, write_failed=1)
    assert counts.lost == 2 + 1 + 5   # the two transport counts may report the same samples


def test_sequence_numbers_are_compared_again_only_after_the_publisher_count_settles_at_one():
    from vaa_ros2cli.bag.selection import SETTLE_S
    tracker = SequenceTracker()
    tracker.start(1)                                  # one publisher when subscribed: at once
    tracker.publishers_now(1, 0.0)
    assert [tracker.observe(s) for s in (1, 2, 4)] == [0, 0, 1]
    tracker.publishers_now(2, 1.0)                    # a second joins: numbers interleave
    assert [tracker.observe(s) for s in (5, 1, 6, 2)] == [0, 0, 0, 0]
    tracker.publishers_now(1, 2.0)                    # it left, its last messages still queued
    assert [tracker.observe(s) for s in (3, 7)] == [0, 0]
    tracker.publishers_now(1, 2.0 + SETTLE_S / 2)
    assert tracker.observe(20) == 0                   # still settling
    tracker.publishers_now(1, 2.0 + SETTLE_S)         # settled: a new baseline, then gaps count
    assert [tracker.observe(s) for s in (21, 22, 25)] == [0, 0, 2]
    tracker.start(0)
    tracker.publishers_now(0, 5.0)
    assert tracker.observe(30) == 0 and tracker.observe(40) == 0


def test_the_stop_flag_is_set_by_a_signal_and_ends_a_wait_early():
    import signal
    import threading
    import time

    from vaa_ros2cli.bag.stopping import StopFlag

    flag = StopFlag()
    assert flag.wait(0.01) is False
    previous = signal.signal(signal.SIGUSR1, flag.set)
    try:
        threading.Timer(0.05, signal.raise_signal, args=(signal.SIGUSR1,)).start()
        start = time.monotonic()
        assert flag.wait(10.0) is True
        assert time.monotonic() - start < 2.0
    finally:
        signal.signal(signal.SIGUSR1, previous)
    assert flag.is_set()
