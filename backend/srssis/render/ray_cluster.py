"""Where the render workers run: a local Ray instance begun here, or an existing cluster joined
(`srssis serve --workers N`, `--ray ADDRESS`; docs/ray.md). Imported only then: the in-process
renderer needs no Ray."""

from __future__ import annotations

import os

import ray

from srssis.render.ray_workers import RayRenderer, fitting_nodes


def start(workers: int | None = None, address: str | None = None, threads: int | None = None,
          dashboard: bool = False, niceness: int | None = None, **options) -> RayRenderer:
    """Render workers: on a local Ray instance begun here (`workers` actors whose Mitsuba threads
    add up to the cores; Ray turns its token authentication on for a local instance) or, with
    `address`, on an existing cluster (one worker per node with a CPU by default, spread over the
    nodes, each with all its node's cores unless `threads`). A GPU the cluster has is shared by
    the workers (up to one each). `niceness`: the local workers' (Ray's default is 15: on a busy
    machine the web process, encoding and sending, goes first)."""
    if address is None:
        count = workers or 1
        per_worker = threads or max(1, (os.cpu_count() or 1) // count)
        # "local": a new instance, even where `ray start` left a cluster's address in /tmp/ray
        context = ray.init(address="local", num_cpus=count * per_worker, include_dashboard=dashboard,
                           **({"_system_config": {"worker_niceness": niceness}} if niceness is not None else {}),
                           **({"dashboard_host": "127.0.0.1"} if dashboard else {}), log_to_driver=True)
        cpus, spread = per_worker, False
    else:
        context = ray.init(address=address)
        count = workers or max(1, len(fitting_nodes(1)))
        per_worker, cpus, spread = threads or 0, 1, True
    gpus = ray.cluster_resources().get("GPU", 0)
    renderer = RayRenderer(count, per_worker, num_cpus=cpus, num_gpus=min(1.0, gpus / count) if gpus else 0,
                           spread=spread, **options)
    renderer.owns_ray = address is None
    url = getattr(context, "dashboard_url", None)
    renderer.dashboard_url = f"http://{url}" if url and not url.startswith("http") else (url or None)
    return renderer
