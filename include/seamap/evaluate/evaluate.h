// `seamap evaluate`: metrics of the products against ground truth, as JSON.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace seamap {

struct EvaluateOptions {
  std::string gt;        // ground-truth folder (simulator DIR/gt)
  std::string products;  // OUT/products
  double segment_m = 10.0;  // relative error per this much travelled (m, > 0)

  bool Check(std::string* why) const;
};

// Trajectory metrics (camera positions; world = local NED):
// {"trajectory": {"pairs", "ate": {"rms_m", "max_m"}, "ate_aligned": {...},
//  "rpe": {"segment_m", "count", "translation_rms_m", "translation_pct", "rotation_deg_per_m"},
//  "horizontal_consistency": {"count", "mean_nees_per_dof", "fraction_within_2sigma"}}}.
nlohmann::json RunEvaluate(const EvaluateOptions& options);

}  // namespace seamap

namespace CLI {
class App;
}
namespace seamap {
// Registers `seamap evaluate` on the main command line.
void AddEvaluateCommand(CLI::App* app);
}  // namespace seamap
