"""What the Mitsuba integrators written here share (srssis.render.direct, srssis.render.sun): the
MIS weight of their first vertex, and registering a plugin once per variant."""

from __future__ import annotations

from typing import Callable

from srssis.render.variant import mitsuba, select_variant

_registered: set[tuple[str, str]] = set()  # (plugin name, variant)


def mis_weight(pdf_a, pdf_b):
    """The power heuristic's weight of a sample drawn with pdf_a against pdf_b (0 where undefined)."""
    import drjit as dr

    a2 = dr.square(pdf_a)
    w = a2 / (a2 + dr.square(pdf_b))
    return dr.detach(dr.select(dr.isfinite(w), w, 0))


def first_vertex_base(mi):
    """The base of an integrator whose first vertex is written out and whose paths go on with
    Mitsuba's `path` integrator from the second vertex (`self.path`, one segment shorter, so path
    lengths match a `path` of `max_depth`), and that vertex's hit (`first_hit`)."""

    class FirstVertexIntegrator(mi.SamplingIntegrator):
        def __init__(self, props):
            super().__init__(props)
            self.max_depth = int(props.get("max_depth", 8))
            self.path = mi.load_dict({"type": "path", "max_depth": self.max_depth - 1}) if self.max_depth >= 3 else None

        def first_hit(self, scene, ray, active):
            """(active, the first hit, where it found a surface) of a camera ray."""
            active = mi.Bool(active)
            si = scene.ray_intersect(mi.Ray3f(ray), ray_flags=mi.RayFlags.All, coherent=True, active=active)
            return active, si, active & si.is_valid()

    return FirstVertexIntegrator


def register(name: str, make_class: Callable) -> None:
    """Registers the integrator class `make_class(mi)` builds as `name` for the selected variant (idempotent)."""
    mi = mitsuba()
    key = (name, select_variant())
    if key in _registered:
        return
    cls = make_class(mi)
    try:
        mi.register_integrator(name, lambda props: cls(props))
    except Exception:  # already registered (e.g. by a reloaded copy of its module): keep that one
        pass
    _registered.add(key)


__all__ = ["first_vertex_base", "mis_weight", "register"]
