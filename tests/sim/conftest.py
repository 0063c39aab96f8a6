"""Simulated flights shared by the sim tests: each is written once per test run, in a temporary folder."""

from __future__ import annotations

import contextlib
import io
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
from pymavlink import DFReader

from app.sim.simulator import FlightOptions, FlightSummary, simulate_flight


@dataclass(frozen=True)
class Flight:
    path: Path
    summary: FlightSummary
    options: FlightOptions


def parse(path: Path) -> tuple[dict[str, list[Any]], str, int]:
    """Every message pymavlink reads, by type, what it printed, and where it stopped."""
    by_type: dict[str, list[Any]] = defaultdict(list)
    noise = io.StringIO()
    with contextlib.redirect_stdout(noise), contextlib.redirect_stderr(noise):
        with DFReader.DFReader_binary(str(path), zero_time_base=False) as reader:
            while (m := reader.recv_msg()) is not None:
                by_type[m.get_type()].append(m)
            offset = reader.offset
    return dict(by_type), noise.getvalue(), offset


@pytest.fixture(scope="session")
def fly(tmp_path_factory: pytest.TempPathFactory) -> Callable[..., Flight]:
    """Simulate (once per distinct options) and return the written flight."""
    cache: dict[FlightOptions, Flight] = {}
    folder = tmp_path_factory.mktemp("flights")

    def make(**kwargs: Any) -> Flight:
        options = FlightOptions(**kwargs)
        if options not in cache:
            path = folder / f"flight{len(cache)}.bin"
            cache[options] = Flight(path, simulate_flight(path, options), options)
        return cache[options]

    return make


@pytest.fixture(scope="session")
def standard(fly: Callable[..., Flight]) -> Flight:
    """A 60 s quad flight with a damaged rotor 2 and the batch sampler on."""
    return fly(duration_s=60.0, seed=7, imbalance_gmm=10.0, rotor=2, batch=True)


@pytest.fixture(scope="session")
def standard_messages(standard: Flight) -> dict[str, list[Any]]:
    messages, noise, offset = parse(standard.path)
    assert noise == "" and offset == standard.path.stat().st_size
    return messages
