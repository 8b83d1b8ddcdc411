"""Flight-log import (``vaa import``): PX4 ULog and ArduPilot DataFlash logs -> rosbag2 bags.

* :mod:`.flight_log`: the pure in-memory log (numpy, NED/FRD, SI), the time
  window and the rate rules;
* :mod:`.ulog`: PX4 ULog -> FlightLog (pyulog);
* :mod:`.dataflash`: ArduPilot DataFlash -> FlightLog (pymavlink DFReader);
* :mod:`.ros_bag_out`: FlightLog -> the bag (vaa_bag.BagWriter, vaa_common.ros_cdr,
  frames through vaa_common.frames).
"""
