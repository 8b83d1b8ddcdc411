"""Ground station (Bangura et al. 2015, Sec. 5.1).

Will hold the ``ground_station_fsm`` node (integer states 0-99 typed in a
terminal, trajectory generator, geofence) and the ``phone_bridge`` node
(phone web page over websockets).
"""
