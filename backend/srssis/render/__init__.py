"""Rendering samples: the Mitsuba variant, the sampler, irradiance estimators and the render service."""
