// The seamap version (from the CMake project version).
#pragma once

namespace seamap {
const char* SeamapVersion();
}  // namespace seamap
