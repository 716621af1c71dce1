from fastapi import APIRouter

from app.services import catalog
from app.models import Health

router = APIRouter(tags=["health"])


@router.get("/health", response_model=Health, summary="Service status and version")
def health() -> dict:
    return catalog.health()
