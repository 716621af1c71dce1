# socsim web service: API (+ dashboard, same port) on 8000, live viser view on 8080.
# docker compose up                  → the service, its SQLite database on the volume socsim-data
# docker compose --profile dask up   → plus a Dask scheduler and two workers (SOCSIM_DASK_SCHEDULER)
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1 \
    NUMBA_CACHE_DIR=/var/cache/socsim/numba
WORKDIR /app

COPY pyproject.toml README.md ./
COPY core ./core
COPY app ./app
COPY static ./static
# editable: the service serves the dashboard from static/ beside app/ (app/main.py)
RUN pip install --quiet -e '.[plots,dask,postgres]' \
 && useradd --create-home --uid 1000 socsim \
 && mkdir -p /data /var/cache/socsim/numba \
 && chown -R socsim /data /var/cache/socsim

USER socsim
# Compile every controller's kernels once into the image's kernel cache and mark them warm, so
# that the service starts no background warm-up and workers load them.
RUN socsim warm --all --no-progress

WORKDIR /data
# Inside the container the service must listen on all interfaces; compose publishes the ports
# on the host's loopback only. Set SOCSIM_API_TOKEN before publishing them any wider.
ENV SOCSIM_HOST=0.0.0.0 SOCSIM_PORT=8000 SOCSIM_VISER_HOST=0.0.0.0 SOCSIM_VISER_PORT=8080 \
    SOCSIM_DATABASE_URL=sqlite:////data/socsim.db
EXPOSE 8000 8080
HEALTHCHECK --interval=30s --timeout=5s --start-period=30s \
  CMD python -c "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/api/health', timeout=4)"
CMD ["socsim", "serve"]
