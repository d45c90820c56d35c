#pragma once

#include <cstdio>
#include <cstdlib>

/// Always-on invariant check for bugs (not for bad input, which throws): prints the
/// expression and file:line, then aborts. Cf. DRAKE_DEMAND, glog's CHECK.
#define ONRAL_CHECK(condition)                                                              \
  do {                                                                                      \
    if (!(condition)) {                                                                     \
      std::fprintf(stderr, "%s:%d: internal error: check failed: %s\n", __FILE__, __LINE__, \
                   #condition);                                                             \
      std::abort();                                                                         \
    }                                                                                       \
  } while (false)
