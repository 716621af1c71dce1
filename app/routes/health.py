from fastapi import APIRouter, Request

from app.services import catalog
from app.models import Health

router = APIRouter(tags=["health"])


@router.get("/health", response_model=Health, summary="Service status, version and the kernels' warm-up",
            description="`kernels.state` is `compiling` while the warm-up process compiles (`controller`, `done`, "
                        "`eta_s`; `pending`: per controller still to compile, the time until it is ready), "
                        "`ready` once it is done, `failed` with a `reason`, `off` without a warm-up "
                        "(`SOCSIM_WARMUP`); `ready` lists the controllers already compiled.")
def health(request: Request) -> dict:
    return catalog.health(getattr(request.app.state, "kernels", None))
