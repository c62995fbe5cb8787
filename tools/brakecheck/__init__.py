"""Target and hardening checks.

pil           -- tools/pil.py: qemu processor-in-the-loop, bitwise against the host (make pil)
target_report -- tools/target_report.py: flash, RAM, stack and instruction budgets
fuzz_run      -- tools/fuzz_run.py: libFuzzer runs and their execution counts
misra_check   -- tools/misra_check.py: cppcheck MISRA C:2012 against the deviation list
safety_doc    -- tools/safety_doc.py: docs/SAFETY.md's tables from docs/safety/failure_modes.toml and the firmware (make safety-doc)
coverage      -- tools/coverage.py: lcov line and branch coverage of firmware/
"""
