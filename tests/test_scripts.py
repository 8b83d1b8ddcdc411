"""The setup/test helper scripts count honestly and repair the wheels idempotently."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SUMMARIZE = REPO / 'scripts' / 'lib' / 'summarize_results.py'
FIX = REPO / 'scripts' / 'lib' / 'fix_wheel_cmake_paths.py'


def junit(path: Path, cases: list[str]) -> None:
    """Write a JUnit file; each case is 'pass', 'fail', 'error' or 'skip'."""
    body = {'pass': '', 'fail': '<failure message="x"/>', 'error': '<error message="x"/>',
            'skip': '<skipped message="x"/>'}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text('<testsuites><testsuite>' + ''.join(
        f'<testcase classname="c" name="t{i}">{body[c]}</testcase>' for i, c in enumerate(cases))
        + '</testsuite></testsuites>')


def summarize(results: Path, *stages: str) -> subprocess.CompletedProcess:
    args = [sys.executable, str(SUMMARIZE), str(results)]
    for stage in stages:
        args += ['--stage', stage]
    return subprocess.run(args, capture_output=True, text=True, check=False)


def test_summary_counts_every_stage_and_ends_with_the_closing_line(tmp_path):
    junit(tmp_path / 'colcon' / 'a' / 'pytest.xml', ['pass', 'pass', 'skip'])
    junit(tmp_path / 'tests' / 'pytest.xml', ['pass'])
    result = summarize(tmp_path, 'colcon=0', 'tests=0')
    assert result.returncode == 0
    assert result.stdout.splitlines()[-1] == '3 passed, 0 failed, 1 skipped'


def test_a_failure_or_error_makes_the_summary_fail(tmp_path):
    junit(tmp_path / 'tests' / 'pytest.xml', ['pass', 'fail', 'error'])
    result = summarize(tmp_path, 'tests=1')
    assert result.returncode == 1
    assert result.stdout.splitlines()[-1] == '1 passed, 2 failed'


def test_a_stage_that_crashed_without_results_counts_as_a_failure(tmp_path):
    junit(tmp_path / 'tests' / 'pytest.xml', ['pass'])
    result = summarize(tmp_path, 'tests=0', 'colcon=2')
    assert result.returncode == 1
    assert result.stdout.splitlines()[-1] == '1 passed, 1 failed'
    assert 'colcon: exited with code 2' in result.stdout


def test_zero_tests_is_a_failure(tmp_path):
    result = summarize(tmp_path, 'tests=0')
    assert result.returncode == 1
    assert result.stdout.splitlines()[-1] == '0 passed, 0 failed'


def test_cmake_fix_rewrites_container_paths_once_and_then_changes_nothing(tmp_path):
    cmake = tmp_path / 'share' / 'pkg' / 'cmake' / 'pkgExport.cmake'
    cmake.parent.mkdir(parents=True)
    cmake.write_text('INTERFACE_INCLUDE_DIRECTORIES "/opt/python/cp311-cp311/include/python3.11;'
                     '/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include"')
    first = subprocess.run([sys.executable, str(FIX), str(tmp_path)], capture_output=True,
                           text=True, check=True)
    assert 'in 1 CMake files' in first.stdout
    text = cmake.read_text()
    assert '/opt/python' not in text
    for directory in text.split('"')[1].split(';'):
        assert Path(directory).is_dir(), directory
    second = subprocess.run([sys.executable, str(FIX), str(tmp_path)], capture_output=True,
                            text=True, check=True)
    assert second.stdout == ''
    assert cmake.read_text() == text


def test_the_installed_venv_has_no_container_paths_left():
    share = Path(sys.prefix) / 'share'
    leftovers = [p for p in share.rglob('*.cmake') if '/opt/python/cp311' in p.read_text()]
    assert leftovers == []


def test_scripts_print_help_and_exit_zero():
    for script in ('setup.sh', 'test.sh', 'fly_repeat.sh'):
        result = subprocess.run(['bash', str(REPO / 'scripts' / script), '--help'],
                                capture_output=True, text=True, check=False)
        assert result.returncode == 0 and 'Usage' not in result.stderr
        assert 'scripts/' in result.stdout


def test_phone_page_cpu_prints_help_and_refuses_a_bad_window_before_flying():
    script = [sys.executable, str(REPO / 'scripts' / 'phone_page_cpu.py')]
    result = subprocess.run([*script, '--help'], capture_output=True, text=True, check=False)
    assert result.returncode == 0 and 'scripts/phone_page_cpu.py' in result.stdout
    result = subprocess.run([*script, '--window', '30'], capture_output=True, text=True,
                            check=False, timeout=30)
    assert result.returncode == 2 and '--window' in result.stderr


def test_fly_repeat_refuses_a_bad_count_before_flying(tmp_path):
    result = subprocess.run(['bash', str(REPO / 'scripts' / 'fly_repeat.sh'), '--flights', 'x',
                             '--out', str(tmp_path / 'soak')],
                            capture_output=True, text=True, check=False, timeout=30)
    assert result.returncode == 2 and "'x' is not a count" in result.stderr
    assert not (tmp_path / 'soak').exists()
