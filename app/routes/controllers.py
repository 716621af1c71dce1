from fastapi import APIRouter

from app.deps import SettingsDep
from app.models import ControllerPublic
from app.services import catalog

router = APIRouter(tags=["controllers"])


@router.get("/controllers", response_model=list[ControllerPublic],
            summary="Every controller with its description and parameters (defaults, ranges)")
def list_controllers() -> list[dict]:
    return catalog.controllers()


@router.get("/scenario", summary="Every scenario field with its default and range (the dashboard's builder), "
                                  "and this service's own limits")
def scenario_fields(settings: SettingsDep) -> dict:
    return catalog.scenario_schema(settings)
