# socsim: the web service (REST API + dashboard on 8000, viser live view on 8080) with its
# SQLite database on the named volume socsim-data.
#
#   docker compose up --build                 # the service alone, local worker pool
#   docker compose --profile dask up --build  # plus a Dask scheduler and two workers
#
# With the dask profile, set SOCSIM_DASK_SCHEDULER=tcp://dask-scheduler:8786 for the service
# (e.g. in .env next to this file) so its runs go to the cluster. Ports are published on the
# host's loopback only; set SOCSIM_API_TOKEN before exposing them further.
name: socsim

x-socsim-image: &socsim-image
  build: .
  image: socsim:latest

services:
  socsim:
    <<: *socsim-image
    command: ["socsim", "serve"]
    environment:
      SOCSIM_HOST: 0.0.0.0
      SOCSIM_PORT: "8000"
      SOCSIM_VISER_HOST: 0.0.0.0
      SOCSIM_VISER_PORT: "8080"
      SOCSIM_DATABASE_URL: sqlite:////data/socsim.db
      SOCSIM_API_TOKEN: ${SOCSIM_API_TOKEN:-}
      SOCSIM_DASK_SCHEDULER: ${SOCSIM_DASK_SCHEDULER:-}
    ports:
      - "127.0.0.1:8000:8000"   # API + dashboard
      - "127.0.0.1:8080:8080"   # viser live view
    volumes:
      - socsim-data:/data
    restart: unless-stopped

  dask-scheduler:
    <<: *socsim-image
    profiles: ["dask"]
    command: ["dask", "scheduler", "--host", "0.0.0.0", "--port", "8786", "--dashboard-address", ":8787"]
    ports:
      - "127.0.0.1:8787:8787"   # Dask dashboard

  dask-worker-1:
    <<: *socsim-image
    profiles: ["dask"]
    command: ["dask", "worker", "tcp://dask-scheduler:8786", "--nworkers", "1", "--nthreads", "1"]
    depends_on: [dask-scheduler]

  dask-worker-2:
    <<: *socsim-image
    profiles: ["dask"]
    command: ["dask", "worker", "tcp://dask-scheduler:8786", "--nworkers", "1", "--nthreads", "1"]
    depends_on: [dask-scheduler]

volumes:
  socsim-data:
