"""The web service: the FastAPI app, its routes, live sessions and their protocol."""
