"""Running the SIL (build/host/sil) and reporting on it.

demo         -- tools/demo.py: Table 4 cases + UDDS against the paper (make demo)
results      -- tools/results.py: the results table of docs/RESULTS.md (make results)
abs_stops    -- tools/abs_stops.py: full-pedal ABS stops block of docs/RESULTS.md
fault_matrix -- tools/fault_matrix.py: every diagnostic injected, docs/FAULT_MATRIX.md
plot_run     -- tools/plot_run.py: PNG plots of one SIL trace
link_bench   -- tools/link_bench.py: link throughput and latency figures (make bench)
vcan_vm      -- tools/vcan_vm.py: the SocketCAN link inside a qemu VM (make test-vcan)
sim          -- the SIL in this process (build/host/libbrakesim.so): brakesim.run(...), SimError
sweep        -- tools/sweep.py: scenario grids and Monte Carlo studies on Dask (make sweep)
"""

from .sim import RunResult, SimError, run, run_full  # noqa: F401
