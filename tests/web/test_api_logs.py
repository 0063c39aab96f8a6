"""GET /api/v1/logs over HTTP: the filters as query parameters, pages through `next`, what each row
holds, and clear 400/422 answers for bad filters; any role may read, nobody anonymously."""

from __future__ import annotations

from datetime import timedelta

from tests.log_seed import START, seed_logs
from tests.web.api_support import problem
from tests.web.conftest import Server


def test_the_log_list_filters_and_pages_over_http(any_server: Server) -> None:
    truth = seed_logs(any_server.factory, 240)
    with any_server.client(any_server.token("viewer")) as client:
        seen, after = [], None
        while True:
            answer = client.get("/api/v1/logs", params={"limit": 70} | ({"after": after} if after else {}))
            assert answer.status_code == 200, answer.text
            body = answer.json()
            seen += body["logs"]
            after = body["next"]
            if after is None:
                break
        assert [row["id"] for row in seen] == [t["id"] for t in truth]
        row, fact = seen[0], truth[0]
        assert set(row) == {"id", "status", "airframe_id", "url", "api_url", "file", "uploaded_at",
                            "uploaded_by", "flown_at", "verdict"}
        assert (row["verdict"], row["status"], row["file"], row["uploaded_by"]) == (
            fact["verdict"], fact["status"], fact["file"], fact["uploader"])
        assert row["api_url"] == f"{any_server.url}/api/v1/logs/{row['id']}"

        frame = next(t["airframe_id"] for t in truth if t["airframe_id"])
        query = {"airframe_id": frame, "verdict": "suspect", "uploaded_by": "ci",
                 "flown_after": (START + timedelta(hours=10)).isoformat(),
                 "flown_before": (START + timedelta(hours=200)).isoformat(), "limit": 500}
        got = [r["id"] for r in client.get("/api/v1/logs", params=query).json()["logs"]]
        expected = [t["id"] for t in truth if t["airframe_id"] == frame and t["verdict"] == "suspect"
                    and t["uploader"] == "ci"
                    and START + timedelta(hours=10) <= t["flown_at"] < START + timedelta(hours=200)]
        assert got == expected and expected
        failed = client.get("/api/v1/logs", params={"status": "failed", "unassigned": "true", "limit": 500})
        assert [r["id"] for r in failed.json()["logs"]] == [
            t["id"] for t in truth if t["status"] == "failed" and t["airframe_id"] is None]

        assert "time zone" in problem(client.get("/api/v1/logs", params={"flown_after": "2026-03-01T10:00"}),
                                      400)
        problem(client.get("/api/v1/logs", params={"verdict": "broken"}), 422)
        problem(client.get("/api/v1/logs", params={"limit": 501}), 422)
        assert "not both" in problem(client.get("/api/v1/logs", params={"airframe_id": frame,
                                                                         "unassigned": "true"}), 400)
        assert "first page" in problem(client.get("/api/v1/logs", params={"after": "nonsense"}), 400)
    with any_server.client() as anonymous:
        problem(anonymous.get("/api/v1/logs"), 401)
