"""The JSON API under /api/v1 (contract in DESIGN.md). Routes parse input, call one service, shape output."""

from __future__ import annotations

from fastapi import APIRouter

router = APIRouter(prefix="/api/v1", tags=["api"])
