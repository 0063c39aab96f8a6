"""Webhooks: a flight judged suspect or fault, or an analysis that failed for good, is posted as JSON to
every webhook of its airframe and of the fleet, signed with the webhook's secret.

Each event becomes a delivery row in the same transaction as what caused it, so none is lost or sent
for something that did not happen. Workers send the due ones between jobs: a 2xx answer delivers it,
anything else (another status, no answer in time, a refused connection) queues it again after a pause
that doubles each time, until its attempts run out. A delivery being sent is leased, so two workers
never send it at once and one that died mid-send is sent again after the lease.

Receivers check ``X-Propwatch-Signature: sha256=<hex>``, the HMAC-SHA256 of the body with the secret.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import logging
from datetime import timedelta
from typing import Any
from urllib.parse import urlsplit

import httpx
from sqlalchemy import and_, or_, select, update
from sqlalchemy.orm import Session, sessionmaker

from app.config import Settings
from app.db.models import Airframe, FlightLog, Webhook, WebhookDelivery, utcnow
from app.errors import InputError, NotFoundError
from app.services import audit

log = logging.getLogger(__name__)
EVENTS = ("verdict", "job_failed")
FLAGGED = ("suspect", "fault")
MIN_SECRET_CHARS = 16
LEASE_S = 60.0
MAX_BACKOFF_S = 3600.0
SIGNATURE_HEADER = "X-Propwatch-Signature"


def signature(secret: str, body: bytes) -> str:
    return "sha256=" + hmac.new(secret.encode(), body, hashlib.sha256).hexdigest()


def create(*, session: Session, name: str, url: str, secret: str, airframe_id: int | None,
           actor: str | None) -> Webhook:
    parts = urlsplit(url)
    if parts.scheme not in ("http", "https") or not parts.hostname:
        raise InputError("the webhook's url must be an http:// or https:// URL with a host")
    if len(secret) < MIN_SECRET_CHARS:
        raise InputError(f"the secret must be at least {MIN_SECRET_CHARS} characters")
    if airframe_id is not None and session.get(Airframe, airframe_id) is None:
        raise NotFoundError(f"no airframe {airframe_id}")
    hook = Webhook(name=name.strip() or parts.hostname, url=url, secret=secret, airframe_id=airframe_id,
                   created_by=actor)
    session.add(hook)
    session.flush()
    audit.record(session=session, actor=actor, action="create_webhook", target=f"webhook {hook.id}",
                 detail={"url": url, "airframe": airframe_id})
    return hook


def hooks(*, session: Session) -> list[Webhook]:
    return list(session.scalars(select(Webhook).order_by(Webhook.id)))


def get(*, session: Session, webhook_id: int) -> Webhook:
    hook = session.get(Webhook, webhook_id)
    if hook is None:
        raise NotFoundError(f"no webhook {webhook_id}")
    return hook


def delete(*, session: Session, webhook_id: int, actor: str | None) -> None:
    hook = get(session=session, webhook_id=webhook_id)
    audit.record(session=session, actor=actor, action="delete_webhook", target=f"webhook {hook.id}",
                 detail={"url": hook.url})
    session.delete(hook)


def deliveries(*, session: Session, webhook_id: int, before: int | None,
               limit: int) -> tuple[list[WebhookDelivery], int | None]:
    """A webhook's deliveries, newest first, below the id ``before``; and the id the next page starts
    below, if there is one."""
    get(session=session, webhook_id=webhook_id)
    query = select(WebhookDelivery).where(WebhookDelivery.webhook_id == webhook_id)
    if before is not None:
        query = query.where(WebhookDelivery.id < before)
    rows = list(session.scalars(query.order_by(WebhookDelivery.id.desc()).limit(limit + 1)))
    return rows[:limit], rows[limit - 1].id if len(rows) > limit else None


def queue(*, session: Session, settings: Settings, log: FlightLog, event: str, detail: dict[str, Any]) -> int:
    """Add a delivery of ``event`` about ``log`` for every webhook of its airframe and of the fleet, in
    the caller's transaction; how many."""
    now = utcnow()
    found = list(session.scalars(select(Webhook).where(or_(Webhook.airframe_id.is_(None),
                                                            Webhook.airframe_id == log.airframe_id))))
    for hook in found:
        delivery = WebhookDelivery(webhook_id=hook.id, event=event, log_id=log.id, body="", status="queued",
                                   attempts=0, max_attempts=settings.webhook_max_attempts, run_after=now,
                                   created_at=now)
        session.add(delivery)
        session.flush()  # its id goes into the body
        delivery.body = json.dumps({
            "event": event, "delivery": delivery.id, "webhook": hook.id, "sent_for": now.isoformat(),
            "log": {"id": log.id, "file": log.original_name, "airframe_id": log.airframe_id,
                    "api": f"/api/v1/logs/{log.id}", "page": f"/flights/{log.id}"},
            **detail}, separators=(",", ":"), allow_nan=False)
    return len(found)


def for_analysis(*, session: Session, settings: Settings, log: FlightLog, verdict: str, reason: str,
                 suspect_rotor: int | None) -> int:
    """The ``verdict`` event of a flight judged suspect or fault (nothing for other verdicts)."""
    if verdict not in FLAGGED:
        return 0
    return queue(session=session, settings=settings, log=log, event="verdict",
                 detail={"verdict": verdict, "reason": reason, "suspect_rotor": suspect_rotor})


def _claim(session: Session) -> WebhookDelivery | None:
    now = utcnow()
    due = or_(and_(WebhookDelivery.status == "queued", WebhookDelivery.run_after <= now),
              and_(WebhookDelivery.status == "sending", WebhookDelivery.lease_until < now))
    while True:
        found = session.scalar(select(WebhookDelivery.id).where(due).order_by(WebhookDelivery.run_after)
                               .limit(1))
        if found is None:
            return None
        taken = session.execute(update(WebhookDelivery).where(WebhookDelivery.id == found, due).values(
            status="sending", lease_until=now + timedelta(seconds=LEASE_S),
            attempts=WebhookDelivery.attempts + 1))
        session.commit()
        if taken.rowcount:  # type: ignore[attr-defined]  # another worker may have taken it first
            return session.get(WebhookDelivery, found, populate_existing=True)


def _post(hook: Webhook, delivery: WebhookDelivery, timeout_s: float) -> tuple[int | None, str | None]:
    body = delivery.body.encode()
    headers = {"Content-Type": "application/json", SIGNATURE_HEADER: signature(hook.secret, body),
               "X-Propwatch-Event": delivery.event, "X-Propwatch-Delivery": str(delivery.id),
               "User-Agent": "propwatch-webhook"}
    try:
        answer = httpx.post(hook.url, content=body, headers=headers, timeout=timeout_s,
                            follow_redirects=False)
    except httpx.HTTPError as err:
        return None, f"{type(err).__name__}: {err}"[:500]
    if 200 <= answer.status_code < 300:
        return answer.status_code, None
    return answer.status_code, f"the receiver answered {answer.status_code}"


def deliver_due(*, factory: sessionmaker[Session], settings: Settings, limit: int = 20) -> int:
    """Send up to ``limit`` due deliveries, one after another; how many were tried."""
    tried = 0
    while tried < limit:
        with factory() as session:
            delivery = _claim(session)
            if delivery is None:
                return tried
            tried += 1
            hook = session.get(Webhook, delivery.webhook_id)
            if hook is None:  # deleted meanwhile: its deliveries went with it
                continue
            status, error = _post(hook, delivery, settings.webhook_timeout_s)
            delivery.last_status, delivery.last_error, delivery.lease_until = status, error, None
            if error is None:
                delivery.status, delivery.delivered_at = "delivered", utcnow()
            elif delivery.attempts >= delivery.max_attempts:
                delivery.status = "failed"
            else:
                pause = min(settings.webhook_retry_base_s * 2 ** (delivery.attempts - 1), MAX_BACKOFF_S)
                delivery.status, delivery.run_after = "queued", utcnow() + timedelta(seconds=pause)
            log.info("webhook %d delivery %d attempt %d: %s", hook.id, delivery.id, delivery.attempts,
                     "delivered" if error is None else error)
            session.commit()
    return tried
