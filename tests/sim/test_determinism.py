"""Same seed, same bytes; another seed, another flight."""

from __future__ import annotations

from pathlib import Path

from app.sim.simulator import FlightOptions, simulate_flight


def test_same_seed_same_bytes_other_seed_other_bytes(tmp_path: Path) -> None:
    paths = [tmp_path / name for name in ("a.bin", "b.bin", "c.bin")]
    for path, seed in zip(paths, (4, 4, 5), strict=True):
        simulate_flight(path, FlightOptions(duration_s=50.0, seed=seed, imbalance_gmm=3.0, batch=True))
    a, b, c = (p.read_bytes() for p in paths)
    assert a == b
    assert a != c
