#include "svg_plot.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

namespace seamap::report {
namespace {

// A "nice" tick step for a span (1, 2 or 5 times a power of ten).
double TickStep(double span, int target) {
  const double raw = span / std::max(1, target);
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    if (m * p >= raw) return m * p;
  }
  return 10 * p;
}

}  // namespace

std::string Escape(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '&': out += "&amp;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

void SvgPlot::AddLine(const std::vector<double>& x, const std::vector<double>& y, const std::string& colour,
                      const std::string& label, bool dashed) {
  series_.push_back({x, y, colour, label, false, dashed});
}

void SvgPlot::AddPoints(const std::vector<double>& x, const std::vector<double>& y, const std::string& colour,
                        const std::string& label, bool extent) {
  series_.push_back({x, y, colour, label, true, false, extent});
}

std::string SvgPlot::Render(int width, int height) const {
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  // The view over the points of the series with (or without) `extent` that `keep`.
  const auto widen = [&](bool extent, const auto& keep) {
    for (const Series& s : series_) {
      for (size_t i = 0; i < s.x.size() && s.extent == extent; ++i) {
        if (!keep(s.x[i], s.y[i])) continue;
        x0 = std::min(x0, s.x[i]);
        x1 = std::max(x1, s.x[i]);
        y0 = std::min(y0, s.y[i]);
        y1 = std::max(y1, s.y[i]);
      }
    }
  };
  widen(true, [](double x, double y) { return std::isfinite(x) && std::isfinite(y); });
  if (x0 > x1) return "";
  // Outlier series widen the view only with their points near it (within
  // one span of it either way).
  const double near_x0 = 2 * x0 - x1, near_x1 = 2 * x1 - x0, near_y0 = 2 * y0 - y1, near_y1 = 2 * y1 - y0;
  widen(false, [&](double x, double y) { return x >= near_x0 && x <= near_x1 && y >= near_y0 && y <= near_y1; });
  if (x1 - x0 < 1e-9) x0 -= 0.5, x1 += 0.5;
  if (y1 - y0 < 1e-9) y0 -= 0.5, y1 += 0.5;
  const double pad_x = 0.04 * (x1 - x0), pad_y = 0.06 * (y1 - y0);
  x0 -= pad_x, x1 += pad_x, y0 -= pad_y, y1 += pad_y;
  const double left = 70, right = 20, top = 36, bottom = 50;
  const double pw = width - left - right, ph = height - top - bottom;
  if (equal_) {
    // Same metres per pixel on both axes: widen the tighter range.
    const double sx = (x1 - x0) / pw, sy = (y1 - y0) / ph;
    if (sx > sy) {
      const double extra = (sx * ph - (y1 - y0)) / 2;
      y0 -= extra, y1 += extra;
    } else {
      const double extra = (sy * pw - (x1 - x0)) / 2;
      x0 -= extra, x1 += extra;
    }
  }
  auto X = [&](double v) { return left + (v - x0) / (x1 - x0) * pw; };
  auto Y = [&](double v) { return top + (y1 - v) / (y1 - y0) * ph; };
  std::string svg = fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" viewBox=\"0 0 {} {}\" "
      "font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n",
      width, height, width, height);
  svg += fmt::format("<text x=\"{}\" y=\"20\" text-anchor=\"middle\" font-size=\"14\">{}</text>\n", width / 2,
                     Escape(title_));
  // Grid and ticks.
  const double sx = TickStep(x1 - x0, 6), sy = TickStep(y1 - y0, 5);
  for (double v = std::ceil(x0 / sx) * sx; v <= x1; v += sx) {
    svg += fmt::format("<line x1=\"{0:.1f}\" y1=\"{1:.1f}\" x2=\"{0:.1f}\" y2=\"{2:.1f}\" stroke=\"#ddd\"/>"
                       "<text x=\"{0:.1f}\" y=\"{3:.1f}\" text-anchor=\"middle\">{4:g}</text>\n",
                       X(v), top, top + ph, top + ph + 16, std::abs(v) < 1e-12 ? 0.0 : v);
  }
  for (double v = std::ceil(y0 / sy) * sy; v <= y1; v += sy) {
    svg += fmt::format("<line x1=\"{0:.1f}\" y1=\"{1:.1f}\" x2=\"{2:.1f}\" y2=\"{1:.1f}\" stroke=\"#ddd\"/>"
                       "<text x=\"{3:.1f}\" y=\"{4:.1f}\" text-anchor=\"end\">{5:g}</text>\n",
                       left, Y(v), left + pw, left - 6, Y(v) + 4, std::abs(v) < 1e-12 ? 0.0 : v);
  }
  svg += fmt::format("<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#444\"/>\n", left, top,
                     pw, ph);
  svg += fmt::format("<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n", left + pw / 2, height - 10,
                     Escape(x_label_));
  svg += fmt::format("<text transform=\"translate(16,{}) rotate(-90)\" text-anchor=\"middle\">{}</text>\n",
                     top + ph / 2, Escape(y_label_));
  // Data.
  int legend_row = 0;
  for (const Series& s : series_) {
    int outside = 0;
    if (s.points) {
      for (size_t i = 0; i < s.x.size(); ++i) {
        if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
        if (s.x[i] < x0 || s.x[i] > x1 || s.y[i] < y0 || s.y[i] > y1) {
          ++outside;
          continue;
        }
        const double px = X(s.x[i]), py = Y(s.y[i]);
        svg += fmt::format("<path d=\"M{:.1f} {:.1f}l6 6m0 -6l-6 6\" stroke=\"{}\" stroke-width=\"1.5\"/>", px - 3,
                           py - 3, s.colour);
      }
      svg += "\n";
    } else {
      std::string d;
      bool pen = false;
      for (size_t i = 0; i < s.x.size(); ++i) {
        if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) {
          pen = false;
          continue;
        }
        d += fmt::format("{}{:.1f} {:.1f}", pen ? "L" : "M", X(s.x[i]), Y(s.y[i]));
        pen = true;
      }
      svg += fmt::format("<path d=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"1.5\"{}/>\n", d, s.colour,
                         s.dashed ? " stroke-dasharray=\"5 3\"" : "");
    }
    if (s.label.empty()) continue;  // a second line of an already labelled pair
    const double ly = top + 14 + 16 * legend_row++;
    svg += fmt::format("<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"14\" height=\"3\" fill=\"{}\"/>"
                       "<text x=\"{:.1f}\" y=\"{:.1f}\">{}</text>\n",
                       left + 10, ly - 4, s.colour, left + 30, ly,
                       Escape(outside > 0 ? fmt::format("{} ({} outside the view)", s.label, outside) : s.label));
  }
  svg += "</svg>\n";
  return svg;
}

}  // namespace seamap::report
