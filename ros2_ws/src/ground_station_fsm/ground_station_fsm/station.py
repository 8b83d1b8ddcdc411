"""The ground station's session on plain values: what the node does with each input.

Pure (no ROS, no clock reads, no I/O of its own): the node converts each message
(:mod:`~ground_station_fsm.conversions`) and passes it here with the node time;
:class:`Station` hands it to the :class:`~ground_station_fsm.machine.GroundStationFsm`
and to the session rules of :mod:`~ground_station_fsm.session` (vehicle inputs,
quitting), and writes every line for stdout through the ``say`` it was given, in
the order they happen. One FSM step (:meth:`Station.step`) takes, in this order:

1. the latest mocap pose (decoded once per step, not at its 100 Hz);
2. the terminal's items (state requests, lines, ``q``, ``wait`` marks);
3. the pose-staleness and phone timeouts;
4. the simulator's speed (``require_sim_at_speed`` only);

then steps the machine. After the node has published the step's output,
:meth:`Station.after_step` applies the quit policy (land, then quit). Times are
node-clock seconds (``now``) or monotonic wall seconds (``wall``), passed in.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from typing import Any

from ground_station_fsm import session as ses
from ground_station_fsm import states as st
from ground_station_fsm.machine import (
    ESTIMATOR_STATUS_OK,
    FsmOutput,
    GroundStationFsm,
    PhoneInput,
    estimator_ready_for_takeoff,
    params_from_values,
)
from ground_station_fsm.trajectories import Setpoint, WaypointError, parse_waypoints

#: (NED velocity [m/s], yaw [rad], attitude FRD->NED (w, x, y, z)) of an estimate, or None
Estimate = tuple[Any, float, tuple[float, ...]] | None
#: (NED position [m], yaw [rad] or None, arrival node time [s]) of a mocap pose
Pose = tuple[Any, float | None, float]
#: reads the waypoint file again: (waypoints, speed, dwell); ValueError names the problem
WaypointLoader = Callable[[], tuple[Any, float | None, float | None]]


class Station:
    """The FSM with its session rules; every line to print goes to ``say``."""

    def __init__(self, machine: GroundStationFsm, say: Callable[[str], None], *,
                 pose_timeout_s: float, phone_timeout_s: float,
                 require_sim_at_speed: bool = False, require_recorder: bool = False,
                 load_waypoints: WaypointLoader | None = None) -> None:
        """Wrap ``machine``; ``load_waypoints`` (if any) is read now and at each request of 5.

        Raises:
            ValueError: the waypoint file cannot be used (at start the node exits 2).
        """
        self.machine = machine
        self._say = say
        self.watch = ses.VehicleWatch(pose_timeout_s, phone_timeout_s)
        self.quit = ses.QuitPolicy()
        self.require_sim_at_speed = require_sim_at_speed
        self._load_waypoints = load_waypoints
        self._sim_status: tuple[float, bool, float] | None = None   # (now, at speed, rtf)
        self.last: FsmOutput | None = None      # the last step's output
        self._last_step_now = 0.0
        if load_waypoints is not None:
            machine.set_waypoints(*load_waypoints())
        if require_sim_at_speed:
            machine.on_graph_speed(False)
        self.require_recorder = require_recorder
        if require_recorder:
            machine.on_recording(False)

    @classmethod
    def from_parameters(cls, machine_values: Mapping[str, Any], node_values: Mapping[str, Any],
                        say: Callable[[str], None],
                        read_text: Callable[[str], str]) -> Station:
        """The station of the node's parameters, the machine's and the node's own.

        ``machine_values``: :data:`~ground_station_fsm.machine.PARAMETERS` by name;
        ``node_values``: :data:`~ground_station_fsm.usage.NODE_PARAMETERS` by name;
        ``read_text(path)``: the text of a file (OSError when it cannot be read), for
        the ``waypoint_file``.

        Raises:
            ValueError: a parameter or the waypoint file is not usable (the node exits 2).
        """
        machine = GroundStationFsm(params_from_values(machine_values))
        path = str(node_values['waypoint_file'])
        return cls(machine, say, pose_timeout_s=float(machine_values['pose_timeout']),
                   phone_timeout_s=float(node_values['phone_disconnect_timeout']),
                   require_sim_at_speed=bool(node_values['require_sim_at_speed']),
                   require_recorder=bool(node_values['wait_for_recorder']),
                   load_waypoints=(lambda: waypoints_of_file(path, read_text)) if path
                   else None)

    def say(self, text: str | None) -> None:
        """Print ``text`` unless it is empty or None."""
        if text:
            self._say(text)

    # --------------------------------------------------------------- inputs

    def request(self, code: int, source: str, now: float) -> None:
        """A state request; a request of 5 first reads the waypoint file again."""
        if code == st.WAYPOINTS and self._load_waypoints is not None:
            try:
                self.machine.set_waypoints(*self._load_waypoints())
            except ValueError as error:
                self.machine.message = f'refused 5 waypoints ({source}): {error}'
                self.say(self.machine.message)
                return
        self.say(self.machine.request(code, source, now)[1])

    def on_external_setpoint(self, now: float, setpoint: Setpoint, wall: float) -> None:
        """An external setpoint (state 20); refusals said, the same one every 2 s."""
        ok, message = self.machine.on_external_setpoint(now, setpoint)
        if not ok and self.watch.refusal(message, wall):
            self.say(message)

    def on_phone(self, now: float, command: PhoneInput) -> None:
        """A phone command: buttons, or velocity in {C} for state 17."""
        self.watch.phone(command.client_id, now)
        self.say(self.machine.on_phone(now, command)[1])

    def on_sim_status(self, now: float, at_speed: bool, real_time_factor: float) -> None:
        """The simulator's speed (``require_sim_at_speed``), used at the next step."""
        self._sim_status = (now, at_speed, real_time_factor)

    def on_recorder(self, hears: bool) -> None:
        """Whether the bag recorder now hears the FSM and the vehicle (said when it starts)."""
        if hears and self.machine.vehicle.recording is False:
            self.say('recording: the bag recorder hears the FSM and the vehicle')
        self.machine.on_recording(hears or self.machine.vehicle.recording is True)

    @property
    def waits_for_recorder(self) -> bool:
        """Whether take-off still waits for the bag recorder (the node asks the graph)."""
        return self.require_recorder and self.machine.vehicle.recording is False

    def on_estimator(self, now: float, initialized: bool, status: int,
                     estimate: Callable[[], Estimate]) -> None:
        """An estimate's health; ``estimate()`` is called only when it is used (<= 50 Hz)."""
        ok = estimator_ready_for_takeoff(initialized, status)
        use, changed = self.watch.estimator(now, ok)
        if not use:
            return
        if changed:
            self.say(ses.estimator_text(ok, initialized, status, ESTIMATOR_STATUS_OK))
        values = estimate()
        if values is None:
            self.machine.on_vehicle(now, estimator_ok=False)
            return
        velocity_ned, yaw, attitude = values
        self.machine.on_vehicle(now, velocity_ned=velocity_ned, yaw=yaw, attitude=attitude,
                                estimator_ok=ok)

    def on_controller(self, now: float, armed: bool, landed: bool) -> None:
        """Armed and landed from the controller."""
        self.say(self.watch.controller_status(armed, landed))
        self.machine.on_vehicle(now, armed=armed, landed=landed)

    # -------------------------------------------------------------- the step

    def step(self, now: float, items: Iterable[ses.TerminalItem],
             pose: Pose | None = None) -> FsmOutput:
        """Take the pose, the terminal's items and the timeouts (see above); step the FSM."""
        if pose is not None:
            position_ned, yaw, arrival = pose
            self.machine.on_vehicle(arrival, position_ned=position_ned, yaw=yaw)
            self.say(self.watch.pose(arrival))
        self._handle_items(items, now)
        self.say(self.watch.pose_check(now))
        for client in self.watch.phones_gone(now):
            self.say(self.machine.on_phone_disconnected(now, client)[1])
        if self.require_sim_at_speed:
            on_ground_idle = self.machine.state == st.IDLE and \
                not self.machine.vehicle_airborne()
            at_speed, text = self.watch.graph_speed(now, self._sim_status, on_ground_idle)
            self.machine.on_graph_speed(at_speed)
            self.say(text)
        out = self.machine.step(now)
        self.last, self._last_step_now = out, now
        return out

    def _handle_items(self, items: Iterable[ses.TerminalItem], now: float) -> None:
        for item in items:
            if isinstance(item, ses.Mark):
                item.event.set()
            elif isinstance(item, ses.Say):
                self.say(item.text)
            elif isinstance(item, ses.Closed):
                self.say(ses.closed_text(self.machine.state))
            elif isinstance(item, ses.RequestState):
                self.request(item.code, 'terminal', now)
            elif isinstance(item, ses.LandThenQuit):
                self._carry_out(self.quit.on_land_then_quit(), now)
            elif isinstance(item, ses.Quit):
                if self._carry_out(self.quit.on_quit(self.machine.vehicle_airborne()), now):
                    break                   # quitting: the rest of the lines are not read

    def _carry_out(self, step: ses.QuitStep, now: float) -> bool:
        """Request the landing, then say the lines; True when the node is to stop."""
        if step.land_source is not None:
            self.request(st.LAND, step.land_source, now)
        for text in step.say:
            self.say(text)
        return step.stop

    def after_step(self, out: FsmOutput, now: float) -> bool:
        """The quit policy after a published step; True: the node is to stop now."""
        return self._carry_out(self.quit.after_step(out.state, self.machine.vehicle_airborne()),
                               now)

    def on_sigint(self) -> bool:
        """A SIGINT; True: stop at once (see :meth:`session.QuitPolicy.on_sigint`)."""
        return self.quit.on_sigint(stepped=self.last is not None,
                                   airborne=self.machine.vehicle_airborne())

    def time_in_state(self, now: float) -> float:
        """[s] in the last step's state as of node time ``now``."""
        assert self.last is not None
        return self.last.time_in_state + now - self._last_step_now


def waypoints_of_file(path: str, read_text: Callable[[str], str]
                      ) -> tuple[Any, float | None, float | None]:
    """The waypoints of the file ``path`` (:func:`trajectories.parse_waypoints`).

    Raises:
        ValueError: the file cannot be read or used; the message starts with its path.
    """
    try:
        return parse_waypoints(read_text(path))
    except OSError as error:
        raise ValueError(f'waypoint_file {path}: {error.strerror}') from None
    except WaypointError as error:
        raise ValueError(f'waypoint_file {path}: {error}') from None
