"""Scenario files: vehicle, wind, sensor, link and fault parameters plus a mission.

A scenario is a YAML mapping (``ros2_ws/src/vaa_sim/scenarios/NAME.yaml``):

```yaml
description: one line
duration: 60.0            # [s] default length of a batch run
sim: {vehicle: {...}, wind: {...}, imu: {...}, mag: {...}, mocap: {...}}   # params.py names
link: {latency_s: 0.01, loss_probability: 0.0, ...}                        # link.LinkParams
faults: [{kind: mocap_dropout, start: 25.0, duration: 10.0}, ...]          # faults.py
mission: [{at: 1.0, do: takeoff, altitude: 1.0}, ...]                      # mission.py
rc: [0, 0, -1, 0, 1, 0, 0, 0]                                              # virtual transmitter
```
Unknown keys are errors (a typo must not silently fall back to a default).
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from vaa_sim.faults import FaultSchedule
from vaa_sim.link import LinkError, LinkParams
from vaa_sim.params import ParameterError, SimParams, from_mapping
from vaa_sim.simulation import RC_NEUTRAL

TOP_LEVEL_KEYS = ('description', 'duration', 'sim', 'link', 'faults', 'mission', 'rc')


@dataclasses.dataclass(frozen=True)
class Scenario:
    """A loaded, validated scenario."""

    name: str
    description: str
    duration: float                       # [s]
    sim: SimParams
    link: LinkParams
    faults: FaultSchedule
    mission: tuple[Mapping[str, Any], ...]
    rc: tuple[float, ...]


def scenario_dirs() -> list[Path]:
    """Where named scenarios are looked up: the installed share dir, then the source tree."""
    dirs = []
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
        try:
            dirs.append(Path(get_package_share_directory('vaa_sim')) / 'scenarios')
        except PackageNotFoundError:
            pass
    except ImportError:
        pass
    dirs.append(Path(__file__).resolve().parents[1] / 'scenarios')
    return [d for d in dirs if d.is_dir()]


def available() -> list[str]:
    """Names of the scenarios that ship with the package."""
    names: set[str] = set()
    for d in scenario_dirs():
        names.update(p.stem for p in d.glob('*.yaml'))
    return sorted(names)


def find(name_or_path: str) -> Path:
    """Resolve a scenario name (``figure8``) or a path to a YAML file."""
    path = Path(name_or_path)
    if path.suffix in ('.yaml', '.yml') and path.is_file():
        return path
    for d in scenario_dirs():
        candidate = d / f'{name_or_path}.yaml'
        if candidate.is_file():
            return candidate
    raise ParameterError(f'no scenario {name_or_path!r}; available: {", ".join(available())}')


def from_dict(name: str, data: Mapping[str, Any]) -> Scenario:
    """Validate a scenario mapping."""
    if not isinstance(data, Mapping):
        raise ParameterError(f'scenario {name}: expected a mapping at the top level')
    unknown = sorted(set(data) - set(TOP_LEVEL_KEYS))
    if unknown:
        raise ParameterError(f'scenario {name}: unknown key(s) {unknown}; known: '
                             f'{list(TOP_LEVEL_KEYS)}')
    sim = from_mapping(SimParams, data.get('sim') or {}, 'sim').validate()
    try:
        link_data = dict(data.get('link') or {})
        if 'link_down_windows' in link_data:
            windows = link_data['link_down_windows']
            link_data['link_down_windows'] = tuple(tuple(w) for w in windows)
        link = LinkParams(**link_data)
    except (TypeError, LinkError) as exc:
        raise ParameterError(f'scenario {name}: link: {exc}') from None
    faults = FaultSchedule.from_list(data.get('faults') or [])
    windows = tuple(link.link_down_windows) + tuple(faults.windows('radio_loss'))
    link = dataclasses.replace(link, link_down_windows=windows)
    rc = tuple(float(c) for c in data.get('rc', RC_NEUTRAL))
    if len(rc) != 8:
        raise ParameterError(f'scenario {name}: rc needs 8 channels')
    duration = float(data.get('duration', 60.0))
    if not 0.0 < duration <= 3600.0:
        raise ParameterError(f'scenario {name}: duration not in (0, 3600] s')
    return Scenario(name, str(data.get('description', '')), duration, sim, link, faults,
                    tuple(data.get('mission') or ()), rc)


def apply_overrides(data: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """A copy of a scenario mapping with dotted keys set (``sim.vehicle.mass: 1.95``).

    Intermediate mappings are created when missing; a key that walks into a
    value which is not a mapping is an error. The result is validated by
    :func:`from_dict` like any scenario, so unknown names are refused there.
    """
    out: dict[str, Any] = copy.deepcopy(dict(data))
    for dotted, value in overrides.items():
        keys = dotted.split('.')
        if not all(keys):
            raise ParameterError(f'override {dotted!r}: empty name between dots')
        node = out
        for i, key in enumerate(keys[:-1]):
            child = node.setdefault(key, {})
            if child is None:
                child = node[key] = {}
            if not isinstance(child, dict):
                raise ParameterError(f'override {dotted!r}: {".".join(keys[:i + 1])} is not a '
                                     'mapping')
            node = child
        node[keys[-1]] = value
    return out


def load(name_or_path: str, overrides: Mapping[str, Any] | None = None) -> Scenario:
    """Load a named scenario or a YAML file, with optional dotted-key overrides.

    ParameterError with the reason if anything is invalid.
    """
    path = find(name_or_path)
    try:
        data = yaml.safe_load(path.read_text(encoding='utf-8'))
    except yaml.YAMLError as exc:
        raise ParameterError(f'{path}: not valid YAML: {exc}') from None
    if overrides:
        data = apply_overrides(data or {}, overrides)
    return from_dict(path.stem, data or {})
