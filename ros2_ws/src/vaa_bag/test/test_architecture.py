"""Architecture rules hold for the vaa_bag package."""

from pathlib import Path

from vaa_common.architecture import impure_cores, package_metadata_problems

PACKAGE_ROOT = Path(__file__).resolve().parents[1]


def test_core_modules_import_no_ros():
    assert impure_cores(PACKAGE_ROOT / 'vaa_bag') == {}


def test_package_metadata_is_consistent():
    assert package_metadata_problems(PACKAGE_ROOT) == []
