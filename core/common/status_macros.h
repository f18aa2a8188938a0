// Propagation helpers for absl::Status / absl::StatusOr.
#pragma once

#include "absl/status/status.h"
#include "absl/status/statusor.h"

// Returns from the enclosing function if `expr` (an absl::Status) is not OK.
#define DIGMAP_RETURN_IF_ERROR(expr)             \
  do {                                           \
    const ::absl::Status _digmap_st = (expr);    \
    if (!_digmap_st.ok()) return _digmap_st;     \
  } while (false)

#define DIGMAP_CONCAT_INNER(a, b) a##b
#define DIGMAP_CONCAT(a, b) DIGMAP_CONCAT_INNER(a, b)

// `DIGMAP_ASSIGN_OR_RETURN(auto x, Foo());` assigns the value or returns the error.
#define DIGMAP_ASSIGN_OR_RETURN(lhs, expr) \
  DIGMAP_ASSIGN_OR_RETURN_IMPL(DIGMAP_CONCAT(_digmap_sor_, __LINE__), lhs, expr)
#define DIGMAP_ASSIGN_OR_RETURN_IMPL(tmp, lhs, expr) \
  auto tmp = (expr);                                 \
  if (!tmp.ok()) return std::move(tmp).status();     \
  lhs = std::move(tmp).value()
