"""What keeping a flight's features costs, stored as they are (app/analysis/features.py) or compressed
with zlib as numpy's savez_compressed does: bytes, time to write, time to read back. The zlib write is
the plain one, then its members loaded and deflated.

    python bench/features_store.py [--minutes 5 24] [--runs 5]

Simulated 400 Hz flights of MINUTES each, their features cut against a baseline of a 2-minute flight;
medians of RUNS. Prints Markdown.
"""

from __future__ import annotations

import argparse
import io
import os
import sys
import tempfile
from pathlib import Path

import numpy as np
from timing import median_ms

from app.analysis.features import from_bytes, to_bytes
from app.analysis.pipeline import build_baseline, features_for
from app.logs import read_log
from app.sim.simulator import FlightOptions, simulate_flight


def _compressed(data: bytes) -> bytes:
    """The same .npz, every member deflated."""
    with np.load(io.BytesIO(data), allow_pickle=False) as npz:
        members = {name: npz[name] for name in npz.files}
    out = io.BytesIO()
    np.savez_compressed(out, **members)
    return out.getvalue()


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--minutes", type=float, nargs="+", default=[5.0, 24.0])
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args()
    print("```sh\n" + " ".join([os.path.relpath(sys.executable), *sys.argv]) + "\n```\n")
    print("| log MB | stored | MB | write ms | read ms |\n|---:|---|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        simulate_flight(Path(tmp, "base.bin"), FlightOptions(duration_s=120.0, seed=1000))
        baseline = build_baseline([read_log(Path(tmp, "base.bin"))])
        for minutes in args.minutes:
            path = Path(tmp, f"f{minutes:g}.bin")
            simulate_flight(path, FlightOptions(duration_s=minutes * 60.0, seed=1))
            features = features_for(read_log(path), baseline)
            log_mb = path.stat().st_size / 1e6
            write, plain = median_ms(lambda f=features: to_bytes(f), args.runs)
            deflate, zipped = median_ms(lambda p=plain: _compressed(p), args.runs)
            for label, data, ms in (("as they are", plain, write), ("zlib", zipped, write + deflate)):
                read, _ = median_ms(lambda d=data: from_bytes(d), args.runs)
                print(f"| {log_mb:.1f} | {label} | {len(data) / 1e6:.2f} | {ms:.0f} | {read:.1f} |")


if __name__ == "__main__":
    main()
