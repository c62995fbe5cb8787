"""CAN and LCM tooling for dbc/brake.dbc and the SIL's LCM link.

e2e     -- CRC-8 SAE J1850 and alive counter of the protected frames, and a receive
           check with the firmware's verdicts (firmware/e2e.c)
dbc     -- the bus database: load, encode a message with E2E, decode and check a frame
bus     -- python-can bus options shared by the monitor and the injector
lcmlog  -- lcm-logger event logs, LCM type fingerprints and brakelink_can_bundle_t
errors  -- the one error type, rendered as the one line the tools print
"""
