"""Run every benchmark case and write ``benchmarks/latest.json`` (a plain script, not a test)."""

from __future__ import annotations

import json
import platform
from pathlib import Path

from stst import __version__
from stst.bench import LOOP_KEYS, NS_KEYS, loop_benchmarks, ns_benchmarks, run_benchmarks


def main() -> None:
    rows = run_benchmarks()
    loop = loop_benchmarks()
    ns = ns_benchmarks()
    record = {
        "stst": __version__,
        "python": platform.python_version(),
        "machine": platform.machine(),
        "benchmarks": rows,
        **loop,
        **ns,
    }
    path = Path(__file__).with_name("latest.json")
    path.write_text(json.dumps(record, indent=2) + "\n")
    for r in rows:
        print(
            f"{r['case']:20s} {r['samples_per_s']:12,.0f} samples/s  {r['real_time_factor']:7.1f} x real time"
        )
    for key in LOOP_KEYS:
        print(f"{key:30s} {loop[key]}")
    for key in NS_KEYS:
        print(f"{key:30s} {ns[key]}")
    for key in ("ns_note", "large_ns_note"):
        if ns.get(key):
            print(f"{key}: {ns[key]}")


if __name__ == "__main__":
    main()
