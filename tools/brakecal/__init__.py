"""Calibration tooling for the regenerative brake controller.

source   -- load and validate a tables/*.toml calibration source; shared physics helpers
fields   -- derive the value of every brake_calib_t / plant_params_t field from a source
pmsm     -- PMSM, CVT and axle loss models
split    -- optimal front/rear split of a braking torque between two axles
motors   -- the PMSM, CVT and axle models of a source
vehicle  -- a named vehicle: source + headers -> field values
cheaders -- learn field names, C types and counts from the interface headers
emit     -- render generated C files and calibration images
gen_tables   -- tools/gen_tables.py: write or check tables/generated, compile a source into an image
effmaps      -- tools/effmaps.py: loss, CVT and optimal-split maps of the second paper
quasi_static -- tools/quasi_static.py: independent quasi-static estimate of a braking case
"""
