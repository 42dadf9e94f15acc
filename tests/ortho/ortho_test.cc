// The orthomosaic's options (the orthomosaic itself against the truth:
// tests/integration/products_test.cc).
#include <gtest/gtest.h>

#include "seamap/ortho/ortho.h"
#include "support/test_support.h"

namespace seamap {
namespace {

TEST(OrthoOptions, DefaultsPassAndEachConstraintFails) {
  testing::ExpectDefaultsPassAndEachBreakFails<OrthoOptions>({
      {[](OrthoOptions* o) { o->oversample = 0; }, "oversample"},
      {[](OrthoOptions* o) { o->views = 0; }, "views"},
      {[](OrthoOptions* o) { o->nadir_power = -1; }, "nadir_power"},
      {[](OrthoOptions* o) { o->feather = 0.7; }, "feather"},
      {[](OrthoOptions* o) { o->colour_correction = "auto"; }, "colour_correction"},
      {[](OrthoOptions* o) { o->tile_cells = 1; }, "tile_cells"},
      {[](OrthoOptions* o) { o->cache_images = 1; }, "cache_images"},
      {[](OrthoOptions* o) { o->preview_px = 1; }, "preview_px"}});
}

}  // namespace
}  // namespace seamap
