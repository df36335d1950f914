#include "frontend/cpu_features.h"

namespace vins::frontend {

bool cpu_has_avx2() {
#if defined(__GNUC__) && defined(__x86_64__)
  static const bool has = __builtin_cpu_supports("avx2") != 0;  // asked once per process
  return has;
#else
  return false;
#endif
}

}  // namespace vins::frontend
