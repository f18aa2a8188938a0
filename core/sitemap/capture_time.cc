// ISO 8601 capture times as fractional days.
#include "core/sitemap/capture_time.h"

#include <chrono>
#include <cstdio>

#include "absl/strings/str_cat.h"

namespace digmap::sitemap {

absl::StatusOr<double> CaptureTimeDays(const std::string& t) {
  int y = 0, mo = 0, d = 0, h = 0, mi = 0;
  double s = 0;
  if (t.size() < 10 || std::sscanf(t.c_str(), "%4d-%2d-%2d", &y, &mo, &d) != 3 || t[4] != '-' ||
      t[7] != '-') {
    return absl::InvalidArgumentError(
        absl::StrCat("capture_time '", t, "' does not start with an ISO date YYYY-MM-DD"));
  }
  const std::chrono::year_month_day ymd{std::chrono::year(y), std::chrono::month(mo),
                                        std::chrono::day(d)};
  if (!ymd.ok() || y < 1900 || y > 3000) {
    return absl::InvalidArgumentError(absl::StrCat("capture_time '", t, "' is not a valid date"));
  }
  if (t.size() > 11 && (t[10] == 'T' || t[10] == ' ')) {
    (void)std::sscanf(t.c_str() + 11, "%2d:%2d:%lf", &h, &mi, &s);
  }
  const double days = std::chrono::sys_days(ymd).time_since_epoch().count();
  return days + (h + mi / 60.0 + s / 3600.0) / 24.0;
}

}  // namespace digmap::sitemap
