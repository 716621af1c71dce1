"""One router per resource: health, controllers, jobs."""
