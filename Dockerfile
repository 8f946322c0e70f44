# The perceptlab app: uvicorn with several workers; migrations are applied at start.
FROM python:3.11-slim
WORKDIR /app
ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1
COPY pyproject.toml README.md alembic.ini ./
COPY server server
COPY analysis analysis
COPY stimuli stimuli
COPY migrations migrations
COPY web web
COPY experiments experiments
RUN pip install --no-cache-dir . && perceptlab stimuli build --quiet experiments/demo.yaml
EXPOSE 8000
CMD ["sh", "-c", "perceptlab db upgrade && perceptlab serve --host 0.0.0.0 --port 8000 --workers ${WORKERS:-4}"]
