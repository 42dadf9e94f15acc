#include "dem_section.h"

#include <algorithm>
#include <cmath>

#include <cpl_string.h>
#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "seamap/core/fs.h"
#include "seamap/core/image.h"
#include "seamap/formats/dense_cloud.h"
#include "seamap/geo/raster.h"
#include "svg_plot.h"

namespace seamap::report {
namespace {

std::string ImgTag(const std::vector<uchar>& png, const std::string& alt) {
  char* b64 = CPLBase64Encode(static_cast<int>(png.size()), png.data());
  const std::string tag = "<img alt=\"" + Escape(alt) + "\" style=\"max-width:100%\" src=\"data:image/png;base64," +
                          std::string(b64) + "\">";
  CPLFree(b64);
  return tag;
}

// Band values (NaN = no data) as a colour image between their 2nd and 98th
// percentiles; the range goes into `range`.
std::vector<uchar> ColourMap(const cv::Mat& values, cv::Vec2d* range) {
  const std::vector<float> v = SortedValidValues(values);
  cv::Mat out(values.size(), CV_8UC4, cv::Scalar(255, 255, 255, 0));
  if (!v.empty()) {
    const float lo = v[v.size() / 50], hi = std::max(lo + 1e-9f, v[v.size() * 49 / 50]);
    *range = {lo, hi};
    cv::Mat grey(values.size(), CV_8U, cv::Scalar(0)), colour;
    for (int r = 0; r < values.rows; ++r) {
      for (int c = 0; c < values.cols; ++c) {
        const float x = values.at<float>(r, c);
        if (!std::isnan(x)) grey.at<uint8_t>(r, c) = cv::saturate_cast<uint8_t>(255 * (x - lo) / (hi - lo));
      }
    }
    cv::applyColorMap(grey, colour, cv::COLORMAP_VIRIDIS);
    for (int r = 0; r < values.rows; ++r) {
      for (int c = 0; c < values.cols; ++c) {
        if (std::isnan(values.at<float>(r, c))) continue;
        const cv::Vec3b b = colour.at<cv::Vec3b>(r, c);
        out.at<cv::Vec4b>(r, c) = cv::Vec4b(b[0], b[1], b[2], 255);
      }
    }
  }
  std::vector<uchar> png;
  cv::imencode(".png", out, png);
  return png;
}

std::string Row(const std::string& key, const std::string& value) {
  return "<tr><th>" + Escape(key) + "</th><td>" + Escape(value) + "</td></tr>\n";
}

// DEM minus reference on the DEM's overview grid (the reference resampled by
// GDAL warp): a blue-white-red map, symmetric about 0 at the 98th percentile
// of |difference|, and the difference's statistics.
std::string DifferenceSection(const std::string& dem_path, const std::string& reference) {
  cv::Size size;
  GeoRaster grid = ReadGeoTiffHeader(dem_path, &size);
  const cv::Mat dem = ReadRasterOverview(dem_path, 1, 900);
  grid.cell_size_m *= static_cast<double>(size.width) / dem.cols;
  const cv::Mat ref = WarpToGrid(reference, 1, grid, dem.cols, dem.rows);
  cv::Mat diff(dem.size(), CV_32F, cv::Scalar(NAN));
  std::vector<float> v, a;
  long dem_cells = 0;
  for (int r = 0; r < dem.rows; ++r) {
    for (int c = 0; c < dem.cols; ++c) {
      const float z = dem.at<float>(r, c), z_ref = ref.at<float>(r, c);
      if (std::isnan(z)) continue;
      ++dem_cells;
      if (std::isnan(z_ref)) continue;
      diff.at<float>(r, c) = z - z_ref;
      v.push_back(z - z_ref);
      a.push_back(std::abs(z - z_ref));
    }
  }
  std::string html = "<h3>Difference to the reference DEM</h3>\n";
  if (v.empty()) {
    return html + "<p>" + Escape(reference) + " does not overlap the DEM.</p>\n";
  }
  double sum = 0, sum2 = 0;
  for (const float d : v) {
    sum += d;
    sum2 += double(d) * d;
  }
  std::sort(v.begin(), v.end());
  std::sort(a.begin(), a.end());
  const float span = std::max(1e-6f, a[a.size() * 49 / 50]);
  cv::Mat out(diff.size(), CV_8UC4, cv::Scalar(255, 255, 255, 0));
  for (int r = 0; r < diff.rows; ++r) {
    for (int c = 0; c < diff.cols; ++c) {
      const float d = diff.at<float>(r, c);
      if (std::isnan(d)) continue;
      const double t = std::clamp(d / span, -1.0f, 1.0f);  // -1 blue, 0 white, +1 red
      const auto fade = cv::saturate_cast<uint8_t>(255 * (1 - std::abs(t)));
      out.at<cv::Vec4b>(r, c) = t < 0 ? cv::Vec4b(255, fade, fade, 255) : cv::Vec4b(fade, fade, 255, 255);
    }
  }
  std::vector<uchar> png;
  cv::imencode(".png", out, png);
  const double n = static_cast<double>(v.size());
  html += "<table>\n" + Row("reference", reference) +
          Row("DEM cells it covers", fmt::format("{:.1f} % (overview cells of {:.3f} m)", 100.0 * n / dem_cells,
                                                 grid.cell_size_m)) +
          Row("DEM - reference", fmt::format("mean {:+.4f} m, median {:+.4f} m, RMS {:.4f} m, 95th percentile of "
                                             "|difference| {:.4f} m",
                                             sum / n, v[v.size() / 2], std::sqrt(sum2 / n), a[a.size() * 19 / 20])) +
          "</table>\n<p>As the products are, without horizontal alignment: <code>seamap evaluate</code> finds the "
          "best horizontal shift against a ground truth.</p>\n" +
          fmt::format("<p>Blue: DEM below the reference; red: above (full colour at &plusmn;{:.4f} m).</p>\n", span) +
          ImgTag(png, "DEM minus reference") + "\n";
  return html;
}

}  // namespace

std::string DemSection(const Workspace& workspace, const std::string& reference_dem) {
  const ProductFiles products = workspace.Products();
  if (!fs::exists(workspace.Dem().Manifest()) || !fs::exists(products.Dem())) return "";
  const nlohmann::json m = nlohmann::json::parse(ReadTextFile(workspace.Dem().Manifest()));
  const nlohmann::json& s = m["summary"];
  std::string html = "<h2>DEM</h2>\n<table>\n";
  html += Row("grid", fmt::format("{} x {} cells of {:.3f} m, EPSG:{}", s.value("width", 0), s.value("height", 0),
                                  s.value("cell_size_m", 0.0), s.value("epsg", 0)));
  html += Row("cells with an elevation", fmt::format("{} from {} points", s.value("cells", 0L), s.value("points", 0L)));
  if (s.contains("elevation_range_m") && s["elevation_range_m"][0].is_number()) {
    html += Row("elevation range", fmt::format("{:.3f} .. {:.3f} m", s["elevation_range_m"][0].get<double>(),
                                               s["elevation_range_m"][1].get<double>()));
  }
  html += Row("median sigma", fmt::format("{:.4f} m", s.value("median_sigma_m", 0.0)));
  html += Row("estimator, fusion", s.value("estimator", "") + ", " + s.value("fusion", ""));
  std::string per_source;
  for (size_t k = 0; k < s["sources"].size(); ++k) {
    per_source += fmt::format("{}{}: {} cells", k ? "; " : "", s["sources"][k].get<std::string>(),
                              s["cells_per_source"][k].get<long>());
  }
  html += Row("sources", per_source);
  html += Row("filled holes, median-filtered cells",
              fmt::format("{}, {}", s.value("filled_cells", 0L), s.value("median_filtered_cells", 0L)));
  html += Row("traversability (navigable, obstacle cells)",
              fmt::format("{}, {}", s["traversability_cells"].value("navigable", 0L),
                          s["traversability_cells"].value("obstacle", 0L)));
  html += "</table>\n";
  if (fs::exists(products.DemPreview())) {
    const std::string bytes = ReadTextFile(products.DemPreview());
    html += "<h3>Colour-relief hillshade (transparent: no data)</h3>\n" +
            ImgTag(std::vector<uchar>(bytes.begin(), bytes.end()), "DEM hillshade") + "\n";
  }
  if (fs::exists(products.OrthoPreview())) {
    const std::string bytes = ReadTextFile(products.OrthoPreview());
    html += "<h3>Orthomosaic</h3>\n" + ImgTag(std::vector<uchar>(bytes.begin(), bytes.end()), "orthomosaic") + "\n";
  }
  cv::Vec2d range(0, 0);
  const std::vector<uchar> sigma = ColourMap(ReadRasterOverview(products.Dem().string(), 2, 900), &range);
  html += fmt::format("<h3>Elevation sigma (viridis, {:.4f} .. {:.4f} m)</h3>\n", range[0], range[1]) +
          ImgTag(sigma, "DEM sigma") + "\n";
  if (!reference_dem.empty()) html += DifferenceSection(products.Dem().string(), reference_dem);

  // Stereo density per pair, from the dense clouds' sidecars.
  const fs::path dense_manifest = workspace.Dense().Manifest();
  if (fs::exists(dense_manifest)) {
    const nlohmann::json dm = nlohmann::json::parse(ReadTextFile(dense_manifest));
    std::vector<double> pair, density;
    for (int k = 0; k < dm["summary"].value("chunks", 0); ++k) {
      const fs::path info = workspace.Dense().CloudInfo(k);
      if (!fs::exists(info)) continue;
      for (const auto& p : ReadDenseCloudInfo(info.string())["pairs"]) {
        pair.push_back(p.value("pair", 0));
        density.push_back(100 * p.value("density", 0.0));
      }
    }
    SvgPlot plot("Dense stereo: matched pixels per pair", "pair", "density (% of the image)");
    plot.AddPoints(pair, density, "#1f77b4", "density");
    html += "<div class=\"plots\">\n" + plot.Render(900, 300) + "</div>\n";
  }
  return html;
}

std::string MeshSection(const Workspace& workspace) {
  const fs::path manifest = workspace.Mesh().Manifest();
  if (!fs::exists(manifest)) return "";
  const nlohmann::json s = nlohmann::json::parse(ReadTextFile(manifest))["summary"];
  const ProductFiles products = workspace.Products();
  const long faces = s.value("faces", 0L), full = s.value("full_faces", 0L);
  std::string html = "<h2>Terrain mesh</h2>\n<table>\n";
  html += Row("faces, vertices", fmt::format("{} ({:.1f}x fewer than the DEM's grid mesh of {}), {}", faces,
                                             faces ? double(full) / faces : 0.0, full, s.value("vertices", 0L)));
  html += Row("decimation bound", fmt::format("{:.1f} mm ({:.2f} DEM median sigmas)", 1000 * s.value("max_error_m", 0.0),
                                              s.value("max_error_m", 0.0) / std::max(1e-12, s.value("dem_median_sigma_m", 1.0))));
  html += Row("textured faces",
              fmt::format("{:.2f} % ({} charts in {} tile atlases, the largest {} x {} px; at least {:.2f} texels per "
                          "image pixel)",
                          100 * s.value("textured_fraction", 0.0), s.value("charts", 0), s.value("atlases", 0),
                          s["largest_atlas_px"][0].get<int>(), s["largest_atlas_px"][1].get<int>(),
                          s.value("texel_scale", 0.0)));
  html += Row("colour step across chart seams", fmt::format("{:.1f} grey levels raw, {:.1f} levelled (median in each tile)",
                                                            s.value("seam_step_raw_grey", 0.0),
                                                            s.value("seam_step_levelled_grey", 0.0)));
  if (s.value("tile_seam_vertices", 0L) > 0) {
    html += Row("colour step across tile edges",
                fmt::format("90th percentile {:.1f} grey levels raw, {:.1f} levelled (median {:.1f}, {:.1f}) at {} "
                            "shared vertices",
                            s.value("tile_seam_step_raw_p90_grey", 0.0), s.value("tile_seam_step_levelled_p90_grey", 0.0),
                            s.value("tile_seam_step_raw_grey", 0.0), s.value("tile_seam_step_levelled_grey", 0.0),
                            s.value("tile_seam_vertices", 0L)));
  }
  html += "</table>\n";
  if (fs::exists(products.MeshPreview())) {
    const std::string bytes = ReadTextFile(products.MeshPreview());
    html += fmt::format("<h3>Textured mesh from the south-south-west, 50&deg; up (relief exaggerated {:.1f}x)</h3>\n",
                        s.value("preview_exaggeration", 1.0)) +
            ImgTag(std::vector<uchar>(bytes.begin(), bytes.end()), "textured mesh") + "\n";
  }
  return html;
}

}  // namespace seamap::report
