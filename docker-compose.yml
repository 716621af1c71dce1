# Minimal for now: the CLI demo run. The web-service issue turns this into the API + dashboard
# + viser service with its database on a volume (and an optional dask profile).
services:
  socsim:
    image: python:3.11-slim
    working_dir: /app
    volumes:
      - .:/app
    command: ["sh", "-c", "pip install --quiet -e . && socsim run"]
