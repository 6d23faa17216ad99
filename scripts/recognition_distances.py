"""Distances of the designed policy's boundary signature (grasp_cell.grasping.designed): the same
object in other poses against different objects, the measurement behind
``DesignedConfig.match_distance``.

    python scripts/recognition_distances.py [--world mechanical|cell] [--poses 4] [--objects NAME ...]

Prints the largest and the 95th-percentile same-object distance, the smallest and the 5th-percentile
different-object distance, the closest pair of different objects and the threshold in use.
"""

from __future__ import annotations

import argparse
import itertools
import json

import numpy as np

from grasp_cell.experiments.registry import get_entry
from grasp_cell.experiments.worlds import world_factory
from grasp_cell.grasping.designed import DesignedConfig, descriptor, descriptor_distance


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--world", choices=("mechanical", "cell"), default="mechanical")
    p.add_argument("--poses", type=int, default=4)
    p.add_argument("--objects", nargs="*", default=None, help="default: Experiment 2's objects")
    args = p.parse_args()
    entry = get_entry("2")
    names = args.objects or list(entry.model_objects if args.world == "mechanical" else entry.config.objects)
    world = world_factory(args.world)()
    cfg = DesignedConfig()
    try:
        sigs = {}
        for n in names:
            sigs[n] = []
            for s in range(args.poses):
                obs = world.observe(n, np.random.default_rng([7, s]))
                sigs[n].append(
                    descriptor(obs.silhouette, obs.kit.m_per_px, cfg.signature_bins, cfg.signature_harmonics)
                )
    finally:
        close = getattr(world, "close", None)
        if callable(close):
            close()
    same = [descriptor_distance(a, b) for v in sigs.values() for a, b in itertools.combinations(v, 2)]
    diff = {
        (a, b): min(descriptor_distance(x, y) for x in sigs[a] for y in sigs[b])
        for a, b in itertools.combinations(names, 2)
    }
    closest = min(diff, key=diff.get)
    print(
        json.dumps(
            {
                "world": args.world,
                "objects": len(names),
                "poses": args.poses,
                "same_max": round(max(same), 4),
                "same_p95": round(float(np.quantile(same, 0.95)), 4),
                "different_min": round(min(diff.values()), 4),
                "different_p5": round(float(np.quantile(list(diff.values()), 0.05)), 4),
                "closest_pair": list(closest),
                "match_distance": cfg.match_distance,
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main()
