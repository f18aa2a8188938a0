#!/usr/bin/python3
"""Checks digmap's A* path costs (before smoothing) against skimage.graph.MCP_Geometric.

Both are optimal on the same 8-connected graph with edge cost = step length x mean of the two
cells' costs, so the costs must agree. Run with /usr/bin/python3 (Debian's python3-skimage):

  /usr/bin/python3 tests/bench/plan/mcp_compare.py BUILD_DIR [SIDE] [PAIRS]

BUILD_DIR holds tests/bench/plan/plan_mcp_export. Exit status 0 when every pair matches.
"""
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from skimage.graph import MCP_Geometric


def main():
    build = sys.argv[1] if len(sys.argv) > 1 else "build"
    side = int(sys.argv[2]) if len(sys.argv) > 2 else 1000
    pairs = int(sys.argv[3]) if len(sys.argv) > 3 else 6
    tool = os.path.join(build, "tests", "bench", "plan", "plan_mcp_export")
    with tempfile.TemporaryDirectory() as out:
        subprocess.run([tool, out, str(side), str(pairs)], check=True)
        meta = json.load(open(os.path.join(out, "paths.json")))
        cost = np.fromfile(os.path.join(out, "cost.f32"), dtype=np.float32)
        cost = cost.reshape(meta["rows"], meta["cols"]).astype(np.float64)
    ok = True
    for p in meta["paths"]:
        s, g = tuple(p["start"]), tuple(p["goal"])
        t0 = time.time()
        mcp = MCP_Geometric(cost, fully_connected=True)
        cum, _ = mcp.find_costs([s], [g])
        ms = (time.time() - t0) * 1e3
        ref = float(cum[g])
        ours = p["cost_cells"]
        rel = abs(ours - ref) / max(1.0, abs(ref))
        good = rel < 1e-5
        ok &= good
        print(f"{s} -> {g}: digmap A* {ours:.6f}  MCP_Geometric {ref:.6f}  rel diff {rel:.2e}  "
              f"(A* {p['expansions']} expansions; MCP {ms:.0f} ms)  {'OK' if good else 'MISMATCH'}")
    print("all match" if ok else "MISMATCH")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
