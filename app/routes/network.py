"""Network descriptions over HTTP (docs/network.md; issue 29): the schema, the paper's grid as
a description, and a check of any description that names the element it refuses."""

from __future__ import annotations

import json
from importlib import resources
from typing import Any

from fastapi import APIRouter, Body, Query

from app.deps import SettingsDep, TokenDep
from app.errors import FieldError
from core.config import ConfigError, Scenario
from core.network.builders import grid
from core.network.compiler import runnable
from core.network.validate import DescriptionError, load

router = APIRouter(tags=["network"])
SCHEMA = json.loads(resources.files("core.network").joinpath("schema.json").read_text())


@router.get("/network/schema", summary="The JSON Schema of a network description (docs/network.md)")
def network_schema() -> dict:
    return SCHEMA


@router.get("/network/grid", summary="The paper's grid as a network description (cell for cell the network a run "
                                     "of the same fields builds)")
def network_grid(settings: SettingsDep, rows: int = Query(4, ge=1, le=64), cols: int = Query(4, ge=1, le=64),
                 link_cells: int = Query(40, ge=3, le=1000), stages: str = "two-phase",
                 pocket_cells: int = Query(0, ge=0, le=999), q: float = Query(540.0, ge=0, le=3600),
                 turn_left: float = Query(0.0, ge=0, le=1), turn_right: float = Query(0.0, ge=0, le=1)) -> dict:
    if max(rows, cols) > settings.max_grid:
        raise FieldError(["query", "rows" if rows > settings.max_grid else "cols"],
                         f"grid: {rows}x{cols} is larger than this service's limit max_grid = {settings.max_grid} "
                         "(SOCSIM_MAX_GRID) rows and columns", 422, "limit_exceeded")
    try:
        sc = Scenario(grid=(rows, cols), link_cells=link_cells, stages=stages, pocket_cells=pocket_cells, q=q,
                      turn_left=turn_left, turn_right=turn_right)
    except ConfigError as err:
        raise FieldError(["query", str(err.field).split(".")[0]], str(err)) from None
    return grid(*sc.grid, sc.link_cells, sc.stages, sc.pocket_cells, q=sc.q, turn_left=sc.turn_left,
                turn_right=sc.turn_right, setup_time_s=sc.setup_time_s, min_green_s=sc.min_green_s).to_dict()


@router.post("/network/check", dependencies=[TokenDep], summary="Check a network description: its summary (name, content hash, counts) and whether "
                                       "today's kernels run it (runs; else field and limit), or a 422 that names the element and the rule it breaks")
def network_check(description: Any = Body(..., description="a network description (docs/network.md)")) -> dict:
    try:
        checked = load(description)
    except DescriptionError as err:
        raise FieldError(["body", str(err.field).removeprefix("network").lstrip(".") or "description"],
                         str(err)) from None
    return {**checked.summary(), **runnable(checked)}
