#!/usr/bin/env python3
"""The demo's queries: parking for a dump truck, the path to it with and without the semantic
layer, a relocalization run along the simulator's drive, and a PNG of it all.

    venv/bin/python clients/python/examples/demo_queries.py --server ADDR --site ID --sim DIR --out PNG
"""
import argparse
import csv
import json
import math
import os
import sys

from digmap_client import Client, common_pb2, semantic_map_pb2

def landmark_map_text(landmarks):
    """The paper's map file: 'Category, x, y: d1, ..., dn'."""
    lines = []
    for a in landmarks:
        ds = [math.hypot(a["x"] - b["x"], a["y"] - b["y"]) for b in landmarks]
        lines.append(f'{a["category"]}, {a["x"]!r}, {a["y"]!r}: ' + ", ".join(f"{d:.3f}" for d in ds))
    return "\n".join(lines) + "\n"


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--server", default="127.0.0.1:50051")
    p.add_argument("--site", type=int, required=True)
    p.add_argument("--sim", required=True, help="digmap-sim output folder")
    p.add_argument("--out", required=True, help="PNG to write")
    args = p.parse_args()
    with open(os.path.join(args.sim, "site.json")) as f:
        site = json.load(f)
    with Client(args.server) as c:
        park = c.suggest_parking(args.site, "dump_truck", k=3)
        if not park.suggestions:
            sys.exit("no parking suggestion: " + park.reason)
        print("Parking suggestions for a dump truck (best first):")
        for s in park.suggestions:
            print(f"  ({s.pose.x:.2f}, {s.pose.y:.2f}) heading {math.degrees(s.pose.yaw):.0f} deg, "
                  f"score {s.score:.3f}: {s.reason}")
        best = park.suggestions[0].pose
        path = c.plan_path(args.site, (best.x, best.y), compare=True)
        for name, r in (("semantic path     ", path.path), ("obstacle-only path", path.obstacle_only)):
            print(f"{name}: {r.length_m:6.1f} m, {100 * r.occupied_share:5.1f}% inside frequently "
                  f"occupied areas, {100 * r.road_share:5.1f}% on site roads, {r.expansions} A* "
                  f"expansions, {r.plan_ms:.1f} ms")

        c.import_sparse_map(args.site, landmark_map_text(site["landmarks"]))
        session = c.start_relocalization(args.site)
        with open(os.path.join(args.sim, "drive.csv")) as f:
            rows = list(csv.DictReader(f))
        for i, r in enumerate(rows):
            left = (r["left_category"], float(r["left_distance"])) if r["left_category"] else None
            right = (r["right_category"], float(r["right_distance"])) if r["right_category"] else None
            odom = (0.0, 0.0, 0.0) if i == 0 else (float(r["odom_forward"]), float(r["odom_left"]),
                                                    float(r["odom_yaw"]))
            resp = c.observe(session, left, right, odom)
            if resp.converged:
                err = math.hypot(resp.best.pose.x - float(r["x"]), resp.best.pose.y - float(r["y"]))
                print(f"Relocalization converged after {resp.step} steps at "
                      f"({resp.best.pose.x:.2f}, {resp.best.pose.y:.2f}) +- "
                      f"{resp.best.position_sigma_m:.2f} m, {err:.2f} m from the truth")
                break
        else:
            print(f"Relocalization: {len(resp.candidates)} candidates left after {resp.step} steps")

        req = semantic_map_pb2.RenderMapRequest(site_id=args.site, with_detections=True)
        for s in park.suggestions[:1]:
            req.poses.add(center=common_pb2.WorldPoint(x=s.pose.x, y=s.pose.y), length=8.0,
                          width=2.5, yaw=s.pose.yaw)
        for r, label, semantic in ((path.obstacle_only, "obstacle-only path", False),
                                   (path.path, "semantic path", True)):
            req.paths.add(points=r.points, label=label, semantic=semantic)
        img = c.semantic.RenderMap(req, timeout=60)
        with open(args.out, "wb") as f:
            f.write(img.png)
        print(f"Semantic map written to {args.out} ({img.width} x {img.height})")


if __name__ == "__main__":
    main()
