"""The ground station's integer states as data (pure): used by the machine, ``help`` and docs.

Each state has a code 0-99 (what the user types), a short name (shown in the
prompt and in ``/gs/fsm/state``), a one-line description, whether the vehicle
must be airborne to enter it, and a kind that the machine dispatches on.
docs/GROUND_STATION.md holds the same table (a test checks that they agree).
"""

from __future__ import annotations

import dataclasses

#: Kinds of state (what the machine does in them).
KINDS = ('idle', 'takeoff', 'hover', 'land', 'trajectory', 'phone', 'external', 'emergency')


@dataclasses.dataclass(frozen=True)
class StateInfo:
    """One row of the state table."""

    code: int
    name: str
    description: str
    needs_airborne: bool
    kind: str


IDLE, TAKEOFF, HOVER, LAND = 0, 1, 2, 3
COMPASS, WAYPOINTS, HOLD_POSE, FIGURE_EIGHT = 4, 5, 6, 7
SHUTTLE_X, SHUTTLE_Y, RECTANGLE, CIRCLE, STEPS_X, STEPS_Y = 10, 11, 12, 13, 14, 15
PHONE, EXTERNAL, KILL = 17, 20, 99

TABLE: tuple[StateInfo, ...] = (
    StateInfo(IDLE, 'idle', 'disarmed, motors off; no setpoint is sent (refused while airborne)',
              False, 'idle'),
    StateInfo(TAKEOFF, 'takeoff', 'arm, climb at the current x, y to the hover height, then 2',
              False, 'takeoff'),
    StateInfo(HOVER, 'hover', 'brake smoothly and hold the position where the vehicle stops',
              True, 'hover'),
    StateInfo(LAND, 'land', 'descend at the current x, y, disarm on touchdown, then 0 '
              '(from any state)', False, 'land'),
    StateInfo(COMPASS, 'compass', 'waypoints N, E, S, W at compass_radius from the origin, '
              'then the origin, at hover height; then 2', True, 'trajectory'),
    StateInfo(WAYPOINTS, 'waypoints', 'fly the waypoints of the YAML file waypoint_file; '
              'then 2', True, 'trajectory'),
    StateInfo(HOLD_POSE, 'hold', 'position hold at the pose measured now (goes back to it '
              'after braking)', True, 'trajectory'),
    StateInfo(FIGURE_EIGHT, 'figure8', 'one figure-eight (default 2.4 m x 1.2 m, 10 s) about '
              'the current position; then 2', True, 'trajectory'),
    StateInfo(SHUTTLE_X, 'shuttle_x', 'shuttle along x at constant speed (drag '
              'identification); then 2', True, 'trajectory'),
    StateInfo(SHUTTLE_Y, 'shuttle_y', 'shuttle along y at constant speed (drag '
              'identification); then 2', True, 'trajectory'),
    StateInfo(RECTANGLE, 'rectangle', 'rectangle (default 2.0 m along x, 1.2 m along y) from '
              'the current position; then 2', True, 'trajectory'),
    StateInfo(CIRCLE, 'circle', 'one circle (default radius 0.8 m, 8 s) through the '
              'current position; then 2', True, 'trajectory'),
    StateInfo(STEPS_X, 'steps_x', 'velocity steps +v, 0, -v, 0 along x (velocity mode); '
              'then 2', True, 'trajectory'),
    StateInfo(STEPS_Y, 'steps_y', 'velocity steps +v, 0, -v, 0 along y (velocity mode); '
              'then 2', True, 'trajectory'),
    StateInfo(PHONE, 'phone', 'phone velocity control in {C} (/gs/phone/command); holds '
              'when it goes quiet', True, 'phone'),
    StateInfo(EXTERNAL, 'external', 'forward /gs/setpoint/external (offboard) after the '
              'geofence; holds when they stop', True, 'external'),
    StateInfo(KILL, 'kill', 'emergency stop: KILL (motors off at once) from any state, '
              'then 0', False, 'emergency'),
)

STATES: dict[int, StateInfo] = {s.code: s for s in TABLE}


def info(code: int) -> StateInfo | None:
    """The row of ``code``, or None when no such state exists."""
    return STATES.get(code)


def name_of(code: int) -> str:
    """The short name of ``code`` (``'?'`` for an unknown code)."""
    row = STATES.get(code)
    return row.name if row else '?'


def known_codes() -> str:
    """The defined codes, space separated (for refusal messages)."""
    return ' '.join(str(s.code) for s in TABLE)


def table_text() -> str:
    """The table as plain text (``help`` in the terminal)."""
    lines = ['code  name       airborne  what it does']
    for s in TABLE:
        lines.append(f'{s.code:>4}  {s.name:<10} {"yes" if s.needs_airborne else "-":<8}  '
                     f'{s.description}')
    lines.append('other input: help | q (quit) | sleep SECONDS | # comment')
    return '\n'.join(lines)


def markdown_table() -> str:
    """The table as Markdown rows (the form in docs/GROUND_STATION.md)."""
    lines = ['| code | name | needs airborne | what it does |', '|---|---|---|---|']
    for s in TABLE:
        lines.append(f'| {s.code} | `{s.name}` | {"yes" if s.needs_airborne else "no"} | '
                     f'{s.description} |')
    return '\n'.join(lines)
