from fastapi import APIRouter

from app.services import catalog
from app.models import ControllerPublic

router = APIRouter(tags=["controllers"])


@router.get("/controllers", response_model=list[ControllerPublic],
            summary="Every controller with its description and parameters (defaults, ranges)")
def list_controllers() -> list[dict]:
    return catalog.controllers()


@router.get("/scenario", summary="Every scenario field with its default and range (the dashboard's builder)")
def scenario_fields() -> dict:
    return catalog.scenario_schema()
