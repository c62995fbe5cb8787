"""CAN and LCM tooling for dbc/brake.dbc and the SIL's LCM link.

e2e     -- CRC-8 SAE J1850 and alive counter of the protected frames, and a receive
           check with the firmware's verdicts (firmware/e2e.c)
dbc     -- the bus database: load, encode a message with E2E, decode and check a frame
bus     -- python-can bus options shared by the monitor and the injector
lcmlog  -- lcm-logger event logs, LCM type fingerprints and brakelink_can_bundle_t
errors  -- the one error type, rendered as the one line the tools print
cli     -- the argument parser that reports a bad option as one line
monitor -- tools/can_monitor.py: live or candump-log bus monitor with E2E verdicts
inject  -- tools/can_inject.py: send DBC-encoded (and E2E-protected or corrupted) frames
lcm_csv -- tools/lcm_log_csv.py: an lcm-logger log of the SIL's link to CSV and plots
"""
