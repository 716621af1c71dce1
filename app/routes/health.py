from fastapi import APIRouter

from app import services
from app.models import Health

router = APIRouter(tags=["health"])


@router.get("/health", response_model=Health, summary="Service status and version")
def health() -> dict:
    return services.health()
