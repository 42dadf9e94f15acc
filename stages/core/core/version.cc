#include "seamap/core/version.h"

namespace seamap {
const char* SeamapVersion() { return SEAMAP_VERSION; }
}  // namespace seamap
