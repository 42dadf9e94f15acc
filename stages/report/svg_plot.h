// Minimal SVG line/scatter plots for the self-contained report (no external
// resources, so the page opens offline and in any browser).
#pragma once

#include <string>
#include <vector>

namespace seamap::report {

class SvgPlot {
 public:
  SvgPlot(std::string title, std::string x_label, std::string y_label, bool equal_aspect = false)
      : title_(std::move(title)), x_label_(std::move(x_label)), y_label_(std::move(y_label)), equal_(equal_aspect) {}

  void AddLine(const std::vector<double>& x, const std::vector<double>& y, const std::string& colour,
               const std::string& label, bool dashed = false);
  // `extent` false: outliers (rejected fixes): only the points within one
  // span of the other series' view widen it; those outside it are left out
  // and counted in the legend.
  void AddPoints(const std::vector<double>& x, const std::vector<double>& y, const std::string& colour,
                 const std::string& label, bool extent = true);
  // Series with an empty label are drawn without a legend entry.
  // An <svg> element; "" when there is nothing to plot.
  std::string Render(int width = 640, int height = 420) const;

 private:
  struct Series {
    std::vector<double> x, y;
    std::string colour, label;
    bool points = false, dashed = false, extent = true;
  };
  std::string title_, x_label_, y_label_;
  bool equal_;
  std::vector<Series> series_;
};

// HTML-escapes text.
std::string Escape(const std::string& text);

}  // namespace seamap::report
