"""A client generated from the server's OpenAPI document by a standard generator (openapi-python-client)
uploads a log, waits for its verdict and lists logs: the document is complete enough to build on."""

from __future__ import annotations

import importlib
import io
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from tests.web.api_support import run_jobs
from tests.web.conftest import Server

GENERATOR = Path(sys.executable).with_name("openapi-python-client")


@pytest.fixture
def generated(server: Server, tmp_path: Path) -> Any:
    """The generated package, imported from a temporary folder."""
    with server.client(server.token("viewer")) as client:
        spec = client.get("/openapi.json")
    assert spec.status_code == 200
    (tmp_path / "openapi.json").write_bytes(spec.content)
    made = subprocess.run([str(GENERATOR), "generate", "--path", str(tmp_path / "openapi.json"), "--meta",
                           "none", "--output-path", str(tmp_path / "propwatch_client")],
                          capture_output=True, text=True, timeout=300)
    assert made.returncode == 0, made.stdout + made.stderr
    # the one route it cannot describe is the PNG picture: binary answers are left to plain HTTP
    assert "Unsupported content_type image/png" in made.stdout or "image/png" not in made.stdout
    sys.path.insert(0, str(tmp_path))
    try:
        yield importlib.import_module("propwatch_client")
    finally:
        sys.path.remove(str(tmp_path))
        for name in [m for m in sys.modules if m == "propwatch_client" or m.startswith("propwatch_client.")]:
            del sys.modules[name]


def _api(name: str) -> Any:
    return importlib.import_module(f"propwatch_client.{name}")


def test_a_generated_client_uploads_waits_and_lists(server: Server, generated: Any,
                                                   sim_log: Any) -> None:
    models, types = _api("models"), _api("types")
    upload_log, get_log, list_logs = (_api(f"api.api.{n}") for n in ("upload_log", "get_log", "list_logs"))
    data = Path(sim_log(duration_s=49.0, imu_rate_hz=25)).read_bytes()

    def body(airframe: str) -> Any:
        return models.BodyUploadLog(file=types.File(payload=io.BytesIO(data), file_name="hover.bin"),
                                    airframe=airframe)

    with generated.AuthenticatedClient(base_url=server.url, token=server.token("maintainer")) as client:
        answer = upload_log.sync_detailed(client=client, body=body("generated"))
        uploaded = answer.parsed
        assert answer.status_code == 202 and isinstance(uploaded, models.Uploaded)
        assert answer.headers["location"] == uploaded.api_url and uploaded.api_url.endswith(f"/{uploaded.id}")
        deadline = time.monotonic() + 60
        while True:
            run_jobs(server)
            log = get_log.sync(client=client, log_id=uploaded.id)
            assert isinstance(log, models.LogDetail)
            if str(log.status) == "done" or time.monotonic() > deadline:
                break
            time.sleep(0.1)
        assert str(log.status) == "done" and log.analysis is not None
        assert str(log.analysis.verdict) == "unknown" and log.analysis.reason  # no baseline: what is missing
        page = list_logs.sync(client=client, verdict=models.ListLogsVerdictType0("unknown"), limit=10)
        assert isinstance(page, models.LogPage) and [row.id for row in page.logs] == [uploaded.id]
        assert page.next_ is None
        again = upload_log.sync_detailed(client=client, body=body("other"))
        assert again.status_code == 200 and again.parsed.duplicate_of == uploaded.id
