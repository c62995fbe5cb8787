"""Calibration tooling for the regenerative brake controller.

source   -- load and validate a tables/*.toml calibration source, derive values
cheaders -- learn field names, C types and counts from the interface headers
emit     -- render generated C files and calibration images
"""
