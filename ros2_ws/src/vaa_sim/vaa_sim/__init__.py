"""Simulated quadrotor for the VAA stack.

Will hold the ``sim`` node (rigid-body physics with rotor drag and wind,
IMU, magnetometer, ESC, Vicon, faults) and the ``radio_link`` node (the
915 MHz telemetry link emulation).
"""
