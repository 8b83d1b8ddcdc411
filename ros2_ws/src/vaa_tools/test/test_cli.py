"""The vaa command parses its subcommands and its doctor reports real findings."""

import io

import pytest

from vaa_tools import cli, ros_doctor


def test_help_lists_the_doctor_subcommand(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(['--help'])
    assert exc.value.code == 0
    assert 'doctor' in capsys.readouterr().out


def test_a_missing_subcommand_is_a_usage_error():
    with pytest.raises(SystemExit) as exc:
        cli.main([])
    assert exc.value.code == 2


def test_importing_a_missing_module_is_reported_as_a_failed_check():
    result = ros_doctor.check_import('vaa_no_such_module')
    assert not result.ok
    assert 'ModuleNotFoundError' in result.detail


def test_doctor_passes_in_the_built_workspace():
    out = io.StringIO()
    assert ros_doctor.run(out) == 0, out.getvalue()
    assert 'ok   vaa_msgs.msg' in out.getvalue()
