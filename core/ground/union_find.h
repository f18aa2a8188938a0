// Array-based union-find used by the grid labelling code (internal to ground and segment).
#pragma once

#include <cstdint>
#include <utility>

namespace digmap::ground::internal {

// Forest stored in an int32 array: p[i] >= 0 is the parent of i, p[root] = -size.
// Invariant kept by Union and Find: a parent's index is smaller than its child's, so the
// root of a set is its smallest index and one forward pass `p[i] = Root(p[i])` compresses all.
inline std::int32_t Find(std::int32_t* p, std::int32_t i) {
  while (p[i] >= 0) {
    const std::int32_t q = p[i];
    const std::int32_t qq = p[q];
    if (qq < 0) return q;
    p[i] = qq;  // path halving
    i = qq;
  }
  return i;
}

// Joins the sets of a and b; returns the new root.
inline std::int32_t Union(std::int32_t* p, std::int32_t a, std::int32_t b) {
  a = Find(p, a);
  b = Find(p, b);
  if (a == b) return a;
  if (a > b) std::swap(a, b);
  p[a] += p[b];
  p[b] = a;
  return a;
}

// After all unions: makes every member point straight at its root (roots keep -size).
// `member(i)` tells which entries are in the forest.
template <typename Member>
void CompressAll(std::int32_t* p, std::int64_t n, Member&& member) {
  for (std::int64_t i = 0; i < n; ++i) {
    if (!member(i)) continue;
    const std::int32_t q = p[i];
    if (q >= 0 && p[q] >= 0) p[i] = p[q];
  }
}

}  // namespace digmap::ground::internal
