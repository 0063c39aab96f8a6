"""GET /api/v1/logs/{id}/plots: made by the worker while it reads the log, gzipped for clients that take
it, kept over re-scores without the log being read again, gone with the log, and a clear 404 before."""

from __future__ import annotations

import gzip
import json

import httpx
import pytest

from app.services import baselines
from app.store import plots_key
from tests.conftest import realdata_path
from tests.web.api_support import problem, run_jobs, upload
from tests.web.conftest import Server

GOOD, CUT = "propcut/good_prop_hover_2.BIN", "propcut/25_mm_cut_hover_1.BIN"


@pytest.mark.realdata
def test_the_plots_of_a_flight_are_served_from_the_store(any_server: Server) -> None:
    token = any_server.token("maintainer")
    with any_server.client(token) as client:
        good = upload(client, realdata_path(GOOD), "good.BIN").json()["id"]
        cut = upload(client, realdata_path(CUT), "cut.BIN").json()["id"]
        problem(client.get(f"/api/v1/logs/{cut}/plots"), 404)  # not read by a worker yet
        assert run_jobs(any_server) == 2
        answer = client.get(f"/api/v1/logs/{cut}/plots")  # httpx asks for gzip and inflates it
        assert answer.status_code == 200 and answer.headers["content-encoding"] == "gzip"
        plots = answer.json()
        assert plots["accel"]["name"] == "IMU[0]" and plots["spectrum"]["segments"] > 8
        assert plots["motors"]["channels"] == ["motor 1", "motor 2", "motor 3", "motor 4"]
        assert [m[2] for m in plots["modes"]] and plots["params"]
        with httpx.Client(base_url=any_server.url, headers={"Authorization": f"Bearer {token}",
                                                              "Accept-Encoding": "identity"}) as plain:
            raw = plain.get(f"/api/v1/logs/{cut}/plots")
        assert "content-encoding" not in raw.headers and json.loads(raw.content) == plots

        kept = any_server.settings.data_dir / plots_key(cut)
        stamp = kept.stat().st_mtime_ns
        with any_server.factory() as session:
            airframe = client.get(f"/api/v1/logs/{cut}").json()["airframe_id"]
            baselines.set_baseline(session=session, settings=any_server.settings, airframe_id=airframe,
                                   log_ids=[good], note="", actor="tests")
        assert run_jobs(any_server) == 2
        assert kept.stat().st_mtime_ns == stamp  # re-scored from kept features: the log was not read
        assert gzip.decompress(kept.read_bytes()) == raw.content

        assert client.delete(f"/api/v1/logs/{cut}").status_code == 204
        assert not kept.exists()
        problem(client.get(f"/api/v1/logs/{cut}/plots"), 404)
    with any_server.client() as anonymous:
        problem(anonymous.get(f"/api/v1/logs/{good}/plots"), 401)
