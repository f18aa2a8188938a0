// Least-squares plane z = a x + b y + c from accumulated point sums (local windows of a DEM).
#pragma once

#include <algorithm>

namespace digmap {

// Accumulates points; Solve fits the plane. Coordinates are best taken relative to a
// reference point (a window's centre) so the sums stay well conditioned.
struct PlaneFitSums {
  double n = 0, sx = 0, sy = 0, sz = 0, sxx = 0, syy = 0, sxy = 0, sxz = 0, syz = 0;

  void Add(double x, double y, double z) {
    n += 1;
    sx += x;
    sy += y;
    sz += z;
    sxx += x * x;
    syy += y * y;
    sxy += x * y;
    sxz += x * z;
    syz += y * z;
  }

  // Sets a, b (slopes) and c (height at x = y = 0) and returns true; false (outputs left as
  // they are) with fewer than 3 points or (nearly) collinear ones.
  [[nodiscard]] bool Solve(double* a, double* b, double* c = nullptr) const {
    if (n < 3) return false;
    const double mx = sx / n, my = sy / n, mz = sz / n;
    const double cxx = sxx - sx * mx, cyy = syy - sy * my, cxy = sxy - sx * my;
    const double cxz = sxz - sx * mz, cyz = syz - sy * mz;
    const double det = cxx * cyy - cxy * cxy;
    if (!(det > 1e-9 * std::max(1.0, cxx * cyy))) return false;
    *a = (cxz * cyy - cyz * cxy) / det;
    *b = (cyz * cxx - cxz * cxy) / det;
    if (c) *c = mz - *a * mx - *b * my;
    return true;
  }
};

}  // namespace digmap
