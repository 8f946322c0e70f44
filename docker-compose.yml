# perceptlab with PostgreSQL 16:
#   PERCEPTLAB_ADMIN_TOKEN=$(python3 -c 'import secrets; print(secrets.token_urlsafe(32))') \
#     docker compose up
# then open http://localhost:8000/e/demo (participants) and http://localhost:8000/admin/login.
services:
  app:
    build: .
    ports:
      - "8000:8000"
    environment:
      DATABASE_URL: postgresql+psycopg://perceptlab:perceptlab@db:5432/perceptlab
      PERCEPTLAB_EXPERIMENTS_DIR: /app/experiments
      PERCEPTLAB_ENVIRONMENT: production
      # Required: the app refuses to start in production without a real token.
      PERCEPTLAB_ADMIN_TOKEN: ${PERCEPTLAB_ADMIN_TOKEN:-}
      # Optional: serve clips from a CDN or bucket as BASE/{slug}/{file}.
      PERCEPTLAB_CLIP_BASE_URL: ${PERCEPTLAB_CLIP_BASE_URL:-}
      WORKERS: "4"
    volumes:
      - ./experiments:/app/experiments:ro
      - ./stimuli/clips:/app/stimuli/clips:ro
    depends_on:
      db:
        condition: service_healthy
    restart: unless-stopped
  db:
    image: postgres:16
    environment:
      POSTGRES_USER: perceptlab
      POSTGRES_PASSWORD: perceptlab
      POSTGRES_DB: perceptlab
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U perceptlab -d perceptlab"]
      interval: 5s
      timeout: 3s
      retries: 10
    restart: unless-stopped
volumes:
  pgdata:
