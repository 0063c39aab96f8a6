"""Server-rendered HTML pages (Jinja2). They read stored results only; nothing is recomputed on view."""

from __future__ import annotations

from fastapi import APIRouter

router = APIRouter(include_in_schema=False)
