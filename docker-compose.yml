# The production stack: PostgreSQL (the store), Redis (the broker), a one-shot migration,
# the API and workers. Scale the workers: docker compose up -d --scale worker=4
# Every SYNERGY_* variable is a field of synergy_store.settings.Settings (see docs/service.md).
# Credentials come from .env beside this file (cp .env.example .env, then set them); compose
# refuses to start without them. TLS: put a terminating proxy in front of the API
# (docs/service.md, "TLS").

x-synergy-image: &synergy-image
  build:
    context: .
    dockerfile: services/Dockerfile
  image: synergy:latest

x-synergy-env: &synergy-env
  SYNERGY_DATABASE_URL: postgresql+psycopg://${POSTGRES_USER:?set it in .env}:${POSTGRES_PASSWORD:?set it in .env}@postgres:5432/${POSTGRES_DB:?set it in .env}
  SYNERGY_BROKER_URL: redis://:${REDIS_PASSWORD:?set it in .env}@redis:6379/0
  SYNERGY_DATA_DIR: /data
  # Longer than any training job, or Redis hands a running job to a second worker.
  SYNERGY_VISIBILITY_TIMEOUT: "604800"
  SYNERGY_LEASE_SECONDS: "120"

services:
  postgres:
    image: postgres:16.4-bookworm
    environment:
      POSTGRES_USER: ${POSTGRES_USER:?set it in .env}
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:?set it in .env}
      POSTGRES_DB: ${POSTGRES_DB:?set it in .env}
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U \"$$POSTGRES_USER\" -d \"$$POSTGRES_DB\""]
      interval: 5s
      timeout: 3s
      retries: 20
    restart: unless-stopped

  redis:
    image: redis:7.4.1-bookworm
    environment:
      REDIS_PASSWORD: ${REDIS_PASSWORD:?set it in .env}
    # Append-only file: queued messages survive a Redis restart. A password: the broker's
    # messages name the jobs to run.
    command: ["sh", "-c", "exec redis-server --appendonly yes --requirepass \"$$REDIS_PASSWORD\""]
    volumes:
      - redisdata:/data
    healthcheck:
      test: ["CMD-SHELL", "REDISCLI_AUTH=\"$$REDIS_PASSWORD\" redis-cli ping | grep -q PONG"]
      interval: 5s
      timeout: 3s
      retries: 20
    restart: unless-stopped

  migrate:
    <<: *synergy-image
    command: ["synergy", "db", "upgrade"]
    environment:
      <<: *synergy-env
    depends_on:
      postgres:
        condition: service_healthy
    restart: "no"

  api:
    <<: *synergy-image
    command: ["synergy", "serve", "--host", "0.0.0.0", "--port", "8000"]
    environment:
      <<: *synergy-env
      SYNERGY_HOST: 0.0.0.0
      SYNERGY_PORT: "8000"
      SYNERGY_EMBEDDED_WORKER: "false"
      SYNERGY_AUTH: required
    ports:
      - "8000:8000"
    depends_on:
      migrate:
        condition: service_completed_successfully
      redis:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/readyz', timeout=3)"]
      interval: 10s
      timeout: 5s
      retries: 6
    restart: unless-stopped

  worker:
    <<: *synergy-image
    command: ["synergy", "worker", "--queues", "train,compute", "--concurrency", "1"]
    environment:
      <<: *synergy-env
    volumes:
      # Training checkpoints (resume after a lost worker); outputs themselves live in PostgreSQL.
      - synergy-data:/data
    depends_on:
      migrate:
        condition: service_completed_successfully
      redis:
        condition: service_healthy
    healthcheck:
      test: ["CMD-SHELL", "celery -A synergy_worker.app inspect ping --timeout 5 >/dev/null"]
      interval: 30s
      timeout: 15s
      retries: 3
    # Give a running step time to notice SIGTERM; an unfinished task goes back on the queue.
    stop_grace_period: 60s
    restart: unless-stopped

volumes:
  pgdata:
  redisdata:
  synergy-data:
