"""How far the samples a motion-table frame shows are from that frame's own camera: for each judged
frame of a scene's bench path, the newest and older sample's pose (the last pose, and the predicted
one) against the display camera, in metres, degrees of turn and degrees of FOV.

    PYTHONPATH=backend .venv/bin/python docs/bench/history/pose_errors.py cornell [frames]
"""

import math
import sys

import numpy as np

from srssis.bench import motion
from srssis.bench.path import bench_path
from srssis.scene.gltf import load_gltf
from srssis.scene.registry import resolve

RATE, LATENCY, FPS, SECONDS = 4.0, 0.25, 30.0, 4.0  # the motion table's defaults, its 4 s path


def error(display, sample) -> tuple[float, float, float]:
    shift = float(np.linalg.norm(display.position - sample.position))
    turn = display.matrix[:3, :3].T @ sample.matrix[:3, :3]
    angle = math.degrees(math.acos(np.clip((np.trace(turn) - 1) / 2, -1, 1)))
    return shift, angle, sample.fov - display.fov


def main(scene: str, frames: int = 6) -> None:
    data = load_gltf(resolve(scene))
    cameras = bench_path(data, dict(data.poses), FPS, SECONDS)
    for shown in motion.timeline(len(cameras), FPS, RATE, LATENCY, frames):
        display, parts = cameras[shown.frame], [f"t={shown.time:.2f} s alpha={shown.alpha:.2f}"]
        for k in (shown.newer, shown.older):
            if k is None:
                continue
            last = error(display, cameras[motion.pose_frame(k, RATE, FPS)])
            ahead = error(display, motion.predicted_pose(cameras, k, RATE, FPS, LATENCY))
            parts.append(f"sample {k}: last pose {last[0]:.2f} m {last[1]:.1f}° FOV {last[2]:+.1f}°, "
                         f"predicted {ahead[0]:.2f} m {ahead[1]:.1f}° FOV {ahead[2]:+.1f}°")
        print(" | ".join(parts))


if __name__ == "__main__":
    main(sys.argv[1], *(int(a) for a in sys.argv[2:3]))
