digmap_benchmark(plan_bench
  SOURCES plan_bench.cc
  DEPS digmap::plan)
# Writes a cost raster and A* costs for mcp_compare.py (skimage.graph.MCP_Geometric).
digmap_executable(plan_mcp_export
  SOURCES mcp_export.cc
  DEPS digmap::plan)
