"""socsim application layer: command line now; web service and live views build on it."""
