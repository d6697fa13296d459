"""SRSSIS-web back-end: samples screen-space irradiance with Mitsuba 3 for a Three.js client."""

__version__ = "0.1.0"


class SrssisError(Exception):
    """An error caused by the user's input: reported as one line, never as a traceback."""
