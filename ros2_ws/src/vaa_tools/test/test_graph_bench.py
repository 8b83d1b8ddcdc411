"""The pure parts of ``vaa bench graph``: launcher lines, /proc, CPU arithmetic, stats, tables."""

import json
import math
import os
import time

import pytest

from vaa_tools import graph_bench as gb
from vaa_tools.graph_bench import Flight, ProcStat, Sample


def test_a_started_line_of_the_launcher_gives_the_name_and_the_pid():
    assert gb.parse_started('[launch]              sim: started, pid 4242') == ('sim', 4242)
    assert gb.parse_started('[launch] uav: started (restart 1), pid 17\n') == ('uav', 17)
    assert gb.parse_started('[launch] recorder: started, pid 9') == ('recorder', 9)


def test_other_lines_are_not_taken_for_started_lines():
    assert gb.parse_started('[sim]    started, pid 12') is None
    assert gb.parse_started('[launch] sim: ready after 1.0 s') is None
    assert gb.parse_started('[launch] stopping the graph: ground_station_fsm finished') is None


def test_the_stopping_line_is_recognised_but_not_a_node_line_quoting_it():
    assert gb.is_stopping('[launch]   stopping the graph: --duration 90 s elapsed')
    assert not gb.is_stopping('[sim]   stopping the graph')


def test_the_launchers_last_line_names_what_failed():
    line = ('[launch]     stopped after 17.2 s, exit code 1: mc_att_vel_controller died: '
            'exit code 1')
    assert gb.failure_reason(line) == 'mc_att_vel_controller died: exit code 1'
    assert gb.failure_reason('[launch] stopped after 3.0 s: all 7 processes ended cleanly '
                             '(exit code 0)') is None


def test_a_dry_run_is_counted_by_its_process_headers_and_the_kept_folder_is_found():
    text = ('# sim (group uav, namespace /uav)\n/usr/bin/sim --ros-args\n'
            '# ground_station_fsm (group gs, namespace /gs, console)\nfsm\n'
            '# recorder (bag recorder)\nrec\n'
            '# parameter files written to /tmp/vaa-launch-abc (kept)\n')
    assert gb.count_dry_run(text) == (3, '/tmp/vaa-launch-abc')


def test_the_real_proc_self_stat_parses_to_this_process():
    with open('/proc/self/stat', encoding='utf-8') as f:
        stat = gb.parse_proc_stat(f.read())
    assert stat.pid == os.getpid()
    assert stat.ppid == os.getppid()
    assert stat.state in 'RS'
    assert 0.0 < stat.cpu <= time.process_time() + 0.1


def test_a_command_name_with_spaces_and_parentheses_does_not_shift_the_fields():
    fields = ['S', '1'] + ['0'] * 9 + ['250', '50'] + ['0'] * 30
    stat = gb.parse_proc_stat('77 (a b) (c)) ' + ' '.join(fields), clock_ticks=100)
    assert stat == ProcStat(77, 'a b) (c)', 'S', 1, 3.0)


def test_text_that_is_not_a_stat_line_is_refused():
    with pytest.raises(ValueError):
        gb.parse_proc_stat('hello', clock_ticks=100)


def test_the_live_processes_include_this_one():
    procs = gb.read_proc_stats()
    assert os.getpid() in procs
    assert all(p.state != 'Z' for p in procs.values())


def _procs(*rows):
    return {pid: ProcStat(pid, 'x', 'S', ppid, cpu) for pid, ppid, cpu in rows}


def test_descendants_count_for_their_nearest_tracked_ancestor_and_strangers_for_nobody():
    procs = _procs((1, 0, 0.0), (10, 1, 1.0), (11, 10, 1.0), (12, 11, 1.0), (13, 12, 1.0),
                   (99, 1, 5.0))
    owner = gb.attribute(procs, {10: 'launcher', 12: 'sim'})
    assert owner == {10: 'launcher', 11: 'launcher', 12: 'sim', 13: 'sim'}


def test_cores_are_cpu_seconds_over_wall_seconds_between_the_first_and_last_sample():
    samples = [Sample(100.0, {1: 10.0, 2: 3.0}, {1: 'sim', 2: 'launcher'}),
               Sample(100.5, {1: 10.2, 2: 3.1}, {1: 'sim', 2: 'launcher'}),
               Sample(110.0, {1: 15.0, 2: 3.5}, {1: 'sim', 2: 'launcher'})]
    cores, window = gb.cores_per_name(samples)
    assert window == pytest.approx(10.0)
    assert cores == pytest.approx({'sim': 0.5, 'launcher': 0.05})


def test_a_child_born_in_the_window_counts_from_zero_and_one_gone_keeps_its_last_value():
    samples = [Sample(0.0, {1: 1.0}, {1: 'sim'}),
               Sample(1.0, {1: 1.5, 7: 0.4}, {1: 'sim', 7: 'sim'}),
               Sample(2.0, {1: 2.0}, {1: 'sim'})]
    cores, window = gb.cores_per_name(samples)
    assert window == pytest.approx(2.0)
    assert cores['sim'] == pytest.approx((1.0 + 0.4) / 2.0)


def test_the_fsm_lines_that_open_and_close_the_figure_eight_are_recognised():
    assert gb.figure8_marker('accepted 7 figure8 (terminal): one figure-eight (default') \
        == 'start'
    assert gb.figure8_marker('figure8 done: hovering (2)') == 'end'
    assert gb.figure8_marker('accepted 1 takeoff (terminal): arm, climb') is None
    assert gb.figure8_marker('[status_line]  [status] fsm 7 figure8 | armed') is None


def test_the_figure_eight_window_is_the_samples_between_its_two_lines():
    samples = [Sample(float(t), {1: t * 0.5}, {1: 'sim'}) for t in range(10)]
    inside = gb.phase_samples(samples, 3, 7)       # start seen before sample 3, end before 7
    assert [s.t for s in inside] == [3.0, 4.0, 5.0, 6.0]
    cores, window = gb.cores_per_name(inside)
    assert window == pytest.approx(3.0) and cores['sim'] == pytest.approx(0.5)
    assert gb.phase_samples(samples, 3, None) == []        # never ended
    assert gb.phase_samples(samples, None, 7) == []        # never began
    assert gb.phase_samples(samples, 5, 6) == []           # one sample: no window


def test_fewer_than_two_samples_give_no_measurement():
    assert gb.cores_per_name([]) == ({}, 0.0)
    assert gb.cores_per_name([Sample(0.0, {1: 1.0}, {1: 'sim'})]) == ({}, 0.0)


def test_the_total_without_the_recorder_leaves_out_only_the_recorder():
    assert gb.totals({'sim': 0.5, 'recorder': 0.25, 'launcher': 0.125}) == (0.875, 0.625)
    assert gb.totals({'sim': 0.5}) == (0.5, 0.5)


SAMPLE_STATS = {
    'mode': 'lockstep', 'sim_time': 35.0, 'wall_time': 36.2, 'real_time_factor': 0.967,
    'control_periods': 7000, 'periods_missed': 3, 'lockstep_timeouts': 0,
    'latency_ms': {'p50': 1.8, 'p99': 6.5, 'max': 14.0}, 'actuator_gap_ms_p99': 7.1,
    'worst_tilt_deg': 12.5, 'tracking_rms_m': 0.081, 'ground_contacts_outside_landing': 0,
    'unsafe': False, 'verdict': 'safe',
}


def test_a_complete_stats_file_is_read_without_notes(tmp_path):
    path = tmp_path / 'stats.json'
    path.write_text(json.dumps(SAMPLE_STATS))
    values, notes = gb.read_stats(path)
    assert notes == []
    assert values['latency_ms.p99'] == 6.5
    assert values['real_time_factor'] == 0.967
    assert values['mode'] == 'lockstep' and values['verdict'] == 'safe'
    assert values['unsafe'] is False


def test_missing_and_wrong_fields_are_nan_with_a_note_naming_them(tmp_path):
    data = dict(SAMPLE_STATS, latency_ms={'p50': 1.0}, periods_missed='many')
    del data['tracking_rms_m']
    path = tmp_path / 'stats.json'
    path.write_text(json.dumps(data))
    values, notes = gb.read_stats(path)
    assert math.isnan(values['latency_ms.p99']) and math.isnan(values['tracking_rms_m'])
    assert math.isnan(values['periods_missed'])
    assert values['latency_ms.p50'] == 1.0
    assert any('latency_ms.p99' in n and 'tracking_rms_m' in n for n in notes)
    assert any('periods_missed' in n for n in notes)


def test_nan_written_by_the_simulator_is_kept_as_nan_with_a_note(tmp_path):
    path = tmp_path / 'stats.json'
    path.write_text(json.dumps(dict(SAMPLE_STATS, latency_ms={'p50': math.nan, 'p99': math.nan,
                                                              'max': math.nan, 'count': 0})))
    values, notes = gb.read_stats(path)
    assert math.isnan(values['latency_ms.max'])
    assert notes == ['stats: NaN latency_ms.p50, latency_ms.p99, latency_ms.max']


def test_no_stats_file_or_a_broken_one_gives_nan_everywhere_and_says_so(tmp_path):
    values, notes = gb.read_stats(tmp_path / 'absent.json')
    assert math.isnan(values['real_time_factor']) and values['verdict'] is None
    assert notes and 'no file' in notes[0]
    broken = tmp_path / 'broken.json'
    broken.write_text('{"mode": ')
    assert 'unreadable' in gb.read_stats(broken)[1][0]


def _flight(label='default-idle', record=False, **stats):
    f = Flight(label, 'default', 'idle', record=record, ran=True, launcher_rc=0, window_s=30.0,
               cores={'launcher': 0.05, 'sim': 0.4, **({'recorder': 0.2} if record else {})})
    f.cores_total, f.cores_without_recorder = gb.totals(f.cores)
    f.stats = {**{k: gb.NAN for k in gb.STATS_FIELDS}, **stats}
    return f


def test_the_markdown_report_has_the_machine_a_row_per_flight_and_nan_as_n_a():
    flights = [_flight(real_time_factor=0.99, verdict='safe'),
               _flight('default-idle-record', record=True)]
    flights[1].notes.append('stats: no file | really')
    machine = {'cpu_model': 'AMD EPYC', 'cores': 2, 'usable_cores': 2, 'python': '3.11.7',
               'rclpy': '7.1.5', 'rmw': 'rmw_fastrtps_cpp', 'kernel': 'Linux 6',
               'date': '2025-01-01T00:00:00+00:00', 'commit': 'abc1234', 'load_average': [0.1]}
    text = gb.markdown_report(flights, machine, 'vaa bench graph --no-hog')
    assert 'AMD EPYC, 2 cores' in text and 'rclpy 7.1.5' in text and '2025-01-01' in text
    rows = [line for line in text.splitlines() if line.startswith('| default-idle')]
    assert len(rows) == 6        # flights table, cores per process: whole flight, figure-eight
    assert '| 0.990 |' in rows[0] and 'n/a' in rows[0]
    assert 'stats: no file \\| really' in rows[1]
    assert '| 0.45 |' in rows[0] and '| 0.65 | 0.45 | 0.20 |' in rows[1]


def test_each_flight_row_shows_the_machine_speed_probe_taken_before_it():
    flight = _flight()
    flight.speed_probe_s = 0.1234
    heading, row = gb.table_rows([flight])
    assert row[heading.index('probe s')] == '0.123'
    assert json.loads(gb.json_report([flight], {}))['flights'][0]['speed_probe_s'] == 0.1234


def test_the_speed_probe_times_a_fixed_loop_in_seconds():
    probe = gb.speed_probe()
    assert 0.0 < probe < 10.0 and math.isfinite(probe)


def test_the_json_report_writes_nan_as_null():
    report = json.loads(gb.json_report([_flight()], {'cpu_model': 'x'}))
    assert report['flights'][0]['stats']['real_time_factor'] is None
    assert report['flights'][0]['cores']['sim'] == 0.4


def test_repeats_are_summarised_by_their_median():
    flights = [_flight('a', real_time_factor=r) for r in (0.9, 1.0, 0.5)]
    rows = gb.summary_rows(flights)
    assert rows[0][7] == 'RTF'
    assert rows[1][:3] == ['default', 'idle', '3'] and rows[1][7] == '0.900'


def test_each_recorded_flight_is_flown_right_after_its_unrecorded_default_twin():
    plan = gb._plan(['default', 'realtime'], ['idle', 'hog'], 2, True)
    assert [f.label for f in plan] == [
        'default-idle-1', 'default-idle-record-1', 'default-idle-2', 'default-idle-record-2',
        'default-hog-1', 'default-hog-2', 'realtime-idle-1', 'realtime-idle-2',
        'realtime-hog-1', 'realtime-hog-2']
    assert [f.record for f in plan].count(True) == 2
    assert all(f.config == 'default' and f.load == 'idle' for f in plan if f.record)
    assert [f.label for f in gb._plan(['today'], ['hog'], 1, True)] == ['today-hog',
                                                                        'default-hog-record']
    assert not any(f.record for f in gb._plan(['default'], ['idle'], 3, False))


def test_configurations_are_checked_and_the_free_running_ones_change_the_parameters(tmp_path):
    assert gb.parse_configs('today, default,today') == ['today', 'default']
    with pytest.raises(ValueError, match='fast'):
        gb.parse_configs('default,fast')
    default = gb.flight_params('default', tmp_path / 's.json')
    assert default == {'sim': {'ros__parameters': {'scenario': 'figure8',
                                                   'stats_file': str(tmp_path / 's.json')}}}
    today = gb.flight_params('today', tmp_path / 's.json')
    assert today['sim']['ros__parameters']['lockstep'] is False
    assert today['sim']['ros__parameters']['scenario'] == 'figure8'
    assert today['/**']['ros__parameters'] == {'use_sim_time': False}
    assert gb.CONFIG_ENV['today'] == {'VAA_EXECUTOR': 'classic'}
    assert '--no-process-groups' in gb.CONFIG_OPTIONS['today']


def test_the_hog_is_gone_after_its_block_even_when_the_block_raises():
    with pytest.raises(RuntimeError), gb.cpu_hog(True) as hog:
        pid = hog.pid
        raise RuntimeError('boom')
    assert hog.poll() is not None                # killed and reaped
    assert not os.path.exists(f'/proc/{pid}')
