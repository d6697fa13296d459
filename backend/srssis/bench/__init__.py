"""Measuring the system: the real client in headless Chromium against converged references."""
