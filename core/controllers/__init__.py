"""Traffic signal controllers. Importing this package registers all of them."""

from core.controllers import fixed, maxpressure  # noqa: F401  (registration side effect)
from core.controllers.registry import describe_all, get, names

__all__ = ["get", "names", "describe_all"]
