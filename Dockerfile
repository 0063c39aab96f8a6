# propwatch: the web service and, with another command, a worker (same image). compose.yaml runs it for
# a fleet: PostgreSQL, an S3-compatible store and N workers on their own machines.
#   docker build -t propwatch .
#   docker run -p 8000:8000 -v propwatch-data:/data -e PROPWATCH_SECRET_KEY=... propwatch
#   docker run --no-healthcheck -v propwatch-data:/data -e PROPWATCH_DATABASE_URL=... propwatch worker
# (the HEALTHCHECK asks the web server; a worker container serves none)
# On a network, put nginx in front with deploy/nginx-propwatch.conf (TLS, per-client timeouts and
# limits, uploads streamed through); docs/deploy.md.

FROM python:3.11-slim AS build
ENV PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1
WORKDIR /src
RUN python -m venv /opt/venv
ENV PATH=/opt/venv/bin:$PATH
# Dependencies first: this layer is rebuilt only when pyproject.toml changes.
COPY pyproject.toml README.md ./
RUN mkdir app && touch app/__init__.py && pip install . && pip uninstall -y propwatch

FROM python:3.11-slim
# pg_dump and pg_restore for `propwatch backup` / `restore` on PostgreSQL
RUN apt-get update && apt-get install -y --no-install-recommends postgresql-client \
    && rm -rf /var/lib/apt/lists/*
# The code runs from /app (templates, static files and migrations sit beside it), not site-packages.
ENV PATH=/opt/venv/bin:$PATH PYTHONPATH=/app PYTHONUNBUFFERED=1 PROPWATCH_DATA_DIR=/data
RUN groupadd --system --gid 10001 propwatch \
    && useradd --system --uid 10001 --gid propwatch --home-dir /app --shell /usr/sbin/nologin propwatch \
    && mkdir -p /data && chown propwatch:propwatch /data
WORKDIR /app
COPY --from=build /opt/venv /opt/venv
COPY alembic.ini pyproject.toml ./
COPY app ./app
COPY migrations ./migrations
COPY templates ./templates
COPY static ./static
# Bytecode now: the runtime user cannot write __pycache__ into /app, so every process (each worker
# started, each CLI command) would compile every module again.
RUN python -m compileall -q app migrations
USER 10001:10001
VOLUME ["/data"]
EXPOSE 8000
STOPSIGNAL SIGTERM
HEALTHCHECK --interval=30s --timeout=5s --start-period=20s --retries=3 \
    CMD ["python", "-c", "import urllib.request,sys; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/healthz', timeout=4).status != 200)"]
ENTRYPOINT ["python", "-m", "app.cli"]
CMD ["serve", "--host", "0.0.0.0", "--port", "8000"]
