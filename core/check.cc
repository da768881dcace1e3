#include "core/check.h"

#include <cstdio>
#include <cstdlib>

namespace tp {

void AbortWithMessage(const char* file, int line, const char* condition) {
  std::fprintf(stderr, "%s:%d: internal invariant failed: %s\n", file, line, condition);
  std::abort();
}

}  // namespace tp
