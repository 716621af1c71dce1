"""Traffic signal controllers. Importing this package registers all of them."""

from core.controllers import fixed, maxpressure, soc, soc2, soc2m, socm, sotl  # noqa: F401  (registration)
from core.controllers.registry import describe_all, get, names

__all__ = ["get", "names", "describe_all"]
