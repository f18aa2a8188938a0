#!/usr/bin/env python3
"""Example: ask digmapd where a dump truck should wait and how to get there.

    venv/bin/python clients/python/examples/park_and_path.py --server 127.0.0.1:50051 --site 1
"""
import argparse

from digmap_client import Client


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--server", default="127.0.0.1:50051")
    p.add_argument("--site", type=int, required=True)
    p.add_argument("--vehicle", default="dump_truck")
    args = p.parse_args()
    with Client(args.server) as c:
        resp = c.suggest_parking(args.site, args.vehicle, k=3, with_path=True)
        if not resp.suggestions:
            print("no parking spot:", resp.reason)
            return
        for s in resp.suggestions:
            print(f"park at ({s.pose.x:.2f}, {s.pose.y:.2f}) score {s.score:.3f}: {s.reason}")
        best = resp.suggestions[0].pose
        path = c.plan_path(args.site, (best.x, best.y), vehicle=args.vehicle)
        print(f"semantic path {path.path.length_m:.1f} m, "
              f"{100 * path.path.occupied_share:.1f}% in frequently occupied areas; "
              f"obstacle-only {path.obstacle_only.length_m:.1f} m, "
              f"{100 * path.obstacle_only.occupied_share:.1f}%")


if __name__ == "__main__":
    main()
