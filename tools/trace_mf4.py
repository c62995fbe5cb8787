#!/usr/bin/env python3
"""A SIL trace CSV (sil --trace-csv) as an ASAM MDF 4 file (asammdf).

  tools/trace_mf4.py TRACE.csv --out FILE.mf4 [--vehicle NAME] [--calib-source-hash HEX]
                     [--calib-crc32 HEX] [--scenario TEXT]

One channel group, time_s the master, every other column a channel with the unit its name's
suffix gives (brakeutil.mf4.unit_of); values exactly as in the CSV (int64 where every value is an
integer, else float64). The header's comment names the vehicle, the calibration (source hash and
CRC-32) and the scenario as ASAM common properties. `sil --trace-mf4 FILE` runs this after the
run. --out is written atomically (a device, FIFO or symlink target in place, - is stdout).
Errors: one line on stderr, exit status 2, no output.
"""
import argparse
import sys

from brakeutil.files import OutputSet, cleanup_on_signal
from brakeutil.mf4 import Mf4Error, read_trace_csv, write_groups

PROG = "trace_mf4"


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        print(f"{PROG}: {message}", file=sys.stderr)
        sys.exit(2)


def main(argv=None) -> int:
    ap = _Parser(prog="trace_mf4.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("csv", help="trace CSV (sil --trace-csv)")
    ap.add_argument("--out", required=True, metavar="FILE.mf4", help="the MDF 4 file")
    ap.add_argument("--vehicle", default="", help="vehicle (calibration) name for the header")
    ap.add_argument("--calib-source-hash", default="", metavar="HEX",
                    help="the calibration's source_hash (first 32 bits of its source's SHA-256)")
    ap.add_argument("--calib-crc32", default="", metavar="HEX", help="the calibration's CRC-32 as the run used it")
    ap.add_argument("--scenario", default="", help="what was run, for the header")
    args = ap.parse_args(argv)
    cleanup_on_signal()
    out = OutputSet()
    try:
        header, cols = read_trace_csv(args.csv)
        if len(cols["time_s"]) == 0:
            raise Mf4Error(f"{args.csv}:2: row: the trace has no rows")
        props = {"tool": "sil", "vehicle": args.vehicle, "calib_source_hash": args.calib_source_hash,
                 "calib_crc32": args.calib_crc32, "scenario": args.scenario, "trace_csv_header": ",".join(header)}
        data = {h: cols[h] for h in header[1:]}
        tmp = out.tmp_for(args.out, suffix=".mf4")
        write_groups(tmp, [("sil trace", cols["time_s"], data)], f"SIL trace of {args.vehicle}: {args.scenario}",
                     props)
        out.commit()
    except (Mf4Error, OSError) as exc:
        out.abort()
        print(f"{PROG}: {exc}", file=sys.stderr)
        return 2
    except BaseException:
        out.abort()
        raise
    return 0


if __name__ == "__main__":
    sys.exit(main())
