# propwatch for a fleet: PostgreSQL, an S3-compatible object store (MinIO) and N workers, none of which
# shares a disk with the web server. docs/deploy.md explains each part.
#   POSTGRES_PASSWORD=... MINIO_ROOT_PASSWORD=... PROPWATCH_SECRET_KEY=... docker compose up -d --scale worker=4
# Put nginx in front of `web` with deploy/nginx-propwatch.conf (TLS, per-client limits).

x-propwatch: &propwatch
  build: .
  image: propwatch
  restart: unless-stopped
  environment: &propwatch-env
    PROPWATCH_DATABASE_URL: postgresql+psycopg://propwatch:${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD}@postgres:5432/propwatch
    PROPWATCH_STORE_URL: s3://propwatch/fleet
    PROPWATCH_S3_ENDPOINT_URL: http://minio:9000
    AWS_ACCESS_KEY_ID: propwatch
    AWS_SECRET_ACCESS_KEY: ${MINIO_ROOT_PASSWORD:?set MINIO_ROOT_PASSWORD}

services:
  postgres:
    image: postgres:16
    restart: unless-stopped
    environment:
      POSTGRES_USER: propwatch
      POSTGRES_DB: propwatch
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD}
    volumes:
      - postgres-data:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "propwatch", "-d", "propwatch"]
      interval: 5s
      timeout: 3s
      retries: 20

  minio:
    image: minio/minio:latest
    restart: unless-stopped
    command: ["server", "/data", "--console-address", ":9001"]
    environment:
      MINIO_ROOT_USER: propwatch
      MINIO_ROOT_PASSWORD: ${MINIO_ROOT_PASSWORD:?set MINIO_ROOT_PASSWORD}
    volumes:
      - object-data:/data
    healthcheck:
      test: ["CMD", "mc", "ready", "local"]
      interval: 5s
      timeout: 3s
      retries: 20

  # once: the bucket the logs, pictures and features go to
  bucket:
    image: minio/mc:latest
    depends_on:
      minio:
        condition: service_healthy
    environment:
      MINIO_ROOT_PASSWORD: ${MINIO_ROOT_PASSWORD:?set MINIO_ROOT_PASSWORD}
    entrypoint: ["/bin/sh", "-c"]
    command: ["mc alias set store http://minio:9000 propwatch \"$$MINIO_ROOT_PASSWORD\" && mc mb --ignore-existing store/propwatch"]
    restart: "no"

  # the web server migrates the schema on start; the workers wait for it
  web:
    <<: *propwatch
    command: ["serve", "--host", "0.0.0.0", "--port", "8000", "--workers", "0"]
    environment:
      <<: *propwatch-env
      PROPWATCH_SECRET_KEY: ${PROPWATCH_SECRET_KEY:?set PROPWATCH_SECRET_KEY (32+ random characters)}
      PROPWATCH_FORWARDED_ALLOW_IPS: "*"
      PROPWATCH_WEB_PROCESSES: ${PROPWATCH_WEB_PROCESSES:-2}  # one per core the web server gets
    ports:
      - "127.0.0.1:8000:8000"
    depends_on:
      postgres:
        condition: service_healthy
      bucket:
        condition: service_completed_successfully

  worker:
    <<: *propwatch
    command: ["worker"]
    healthcheck:
      disable: true
    deploy:
      replicas: 2
    depends_on:
      web:
        condition: service_healthy

volumes:
  postgres-data:
  object-data:
