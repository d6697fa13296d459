"""The port `srssis serve --workers` tests bind: free, and out of the ranges a local Ray instance
takes its own ports from (the ephemeral range, and its workers' default range)."""

import socket
from pathlib import Path

from srssis.bench.harness import RAY_WORKER_PORTS, free_port_ray_leaves_alone


def test_the_port_is_free_and_neither_ephemeral_nor_a_ray_workers():
    ephemeral_low = int(Path("/proc/sys/net/ipv4/ip_local_port_range").read_text().split()[0])
    for _ in range(20):
        port = free_port_ray_leaves_alone()
        assert port not in RAY_WORKER_PORTS and port < ephemeral_low
        with socket.socket() as s:
            s.bind(("127.0.0.1", port))  # free: it binds
