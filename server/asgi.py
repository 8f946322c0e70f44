"""The app for uvicorn with several workers: `uvicorn server.asgi:app --workers N`."""

from server.app import create_app

app = create_app()
