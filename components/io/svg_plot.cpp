#include "svg_plot.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "atomic_file.hpp"

namespace ecompass::cli {

namespace {
constexpr double kMargin = 45.0;  // room for tick labels inside each panel

std::string escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '&':
        out += "&amp;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}
}  // namespace

SvgPlot::SvgPlot(double width, double height, std::string title)
    : width_(width), height_(height), title_(std::move(title)) {}

int SvgPlot::add_panel(Panel p) {
  if (p.x_max <= p.x_min) p.x_max = p.x_min + 1;
  if (p.y_max <= p.y_min) p.y_max = p.y_min + 1;
  if (p.equal_aspect) {
    const double w = p.width - 2 * kMargin, h = p.height - 2 * kMargin;
    const double sx = (p.x_max - p.x_min) / w, sy = (p.y_max - p.y_min) / h;
    const double s = std::max(sx, sy);
    const double cx = 0.5 * (p.x_min + p.x_max), cy = 0.5 * (p.y_min + p.y_max);
    p.x_min = cx - 0.5 * s * w;
    p.x_max = cx + 0.5 * s * w;
    p.y_min = cy - 0.5 * s * h;
    p.y_max = cy + 0.5 * s * h;
  }
  panels_.push_back(p);
  body_.emplace_back();
  return static_cast<int>(panels_.size()) - 1;
}

double SvgPlot::px(const Panel& p, double x) const {
  return p.x + kMargin + (x - p.x_min) / (p.x_max - p.x_min) * (p.width - 2 * kMargin);
}
double SvgPlot::py(const Panel& p, double y) const {
  return p.y + p.height - kMargin - (y - p.y_min) / (p.y_max - p.y_min) * (p.height - 2 * kMargin);
}

void SvgPlot::line(int panel, const std::vector<double>& xs, const std::vector<double>& ys,
                   const std::string& color, double stroke_width, const std::string& label) {
  const Panel& p = panels_.at(static_cast<std::size_t>(panel));
  std::string& out = body_[static_cast<std::size_t>(panel)];
  std::string pts;
  auto flush = [&] {
    if (!pts.empty()) {
      out +=
          fmt::format("<polyline fill=\"none\" stroke=\"{}\" stroke-width=\"{}\" points=\"{}\"/>\n",
                      color, stroke_width, pts);
      pts.clear();
    }
  };
  const std::size_t n = std::min(xs.size(), ys.size());
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(xs[i]) || !std::isfinite(ys[i])) {
      flush();  // a gap in the data is a gap in the line
      continue;
    }
    pts += fmt::format("{:.1f},{:.1f} ", px(p, xs[i]), py(p, ys[i]));
  }
  flush();
  if (!label.empty()) legend_.push_back({panel, label, color});
}

void SvgPlot::points(int panel, const std::vector<double>& xs, const std::vector<double>& ys,
                     const std::string& color, double radius, const std::string& label) {
  const Panel& p = panels_.at(static_cast<std::size_t>(panel));
  std::string& out = body_[static_cast<std::size_t>(panel)];
  out += fmt::format("<g fill=\"{}\" fill-opacity=\"0.6\">\n", color);
  const std::size_t n = std::min(xs.size(), ys.size());
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(xs[i]) || !std::isfinite(ys[i])) continue;
    out += fmt::format("<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"{}\"/>\n", px(p, xs[i]),
                       py(p, ys[i]), radius);
  }
  out += "</g>\n";
  if (!label.empty()) legend_.push_back({panel, label, color});
}

void SvgPlot::range(const std::vector<double>& values, double& lo, double& hi, double pad) {
  lo = std::numeric_limits<double>::infinity();
  hi = -std::numeric_limits<double>::infinity();
  for (double v : values) {
    if (!std::isfinite(v)) continue;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  if (!std::isfinite(lo)) {
    lo = 0;
    hi = 1;
  }
  const double span = hi > lo ? hi - lo : 1.0;
  lo -= pad * span;
  hi += pad * span;
}

std::string SvgPlot::str() const {
  std::string out = fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{0}\" height=\"{1}\" viewBox=\"0 0 {0} "
      "{1}\" font-family=\"sans-serif\" font-size=\"11\">\n<rect width=\"100%\" height=\"100%\" "
      "fill=\"white\"/>\n",
      width_, height_);
  if (!title_.empty()) {
    out +=
        fmt::format("<text x=\"{}\" y=\"18\" text-anchor=\"middle\" font-size=\"15\">{}</text>\n",
                    width_ / 2, escape(title_));
  }
  for (std::size_t i = 0; i < panels_.size(); ++i) {
    const Panel& p = panels_[i];
    const double x0 = p.x + kMargin, y0 = p.y + kMargin;
    const double w = p.width - 2 * kMargin, h = p.height - 2 * kMargin;
    out += fmt::format(
        "<g>\n<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"none\" "
        "stroke=\"#888\"/>\n",
        x0, y0, w, h);
    for (int t = 0; t <= 4; ++t) {  // five ticks per axis
      const double fx = p.x_min + (p.x_max - p.x_min) * t / 4.0;
      const double fy = p.y_min + (p.y_max - p.y_min) * t / 4.0;
      out += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"middle\">{:.4g}</text>\n",
                         px(p, fx), y0 + h + 14, fx);
      out += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"end\">{:.4g}</text>\n",
                         x0 - 4, py(p, fy) + 4, fy);
      out += fmt::format(
          "<line x1=\"{0:.1f}\" x2=\"{0:.1f}\" y1=\"{1}\" y2=\"{2}\" stroke=\"#eee\"/>\n",
          px(p, fx), y0, y0 + h);
      out += fmt::format(
          "<line y1=\"{0:.1f}\" y2=\"{0:.1f}\" x1=\"{1}\" x2=\"{2}\" stroke=\"#eee\"/>\n",
          py(p, fy), x0, x0 + w);
    }
    out +=
        fmt::format("<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" font-size=\"13\">{}</text>\n",
                    x0 + w / 2, y0 - 8, escape(p.title));
    out += fmt::format("<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n", x0 + w / 2,
                       y0 + h + 30, escape(p.x_label));
    out += fmt::format(
        "<text transform=\"translate({},{}) rotate(-90)\" text-anchor=\"middle\">{}"
        "</text>\n",
        p.x + 10, y0 + h / 2, escape(p.y_label));
    out += fmt::format(
        "<svg x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" overflow=\"hidden\" "
        "viewBox=\"{} {} {} {}\">\n",
        x0, y0, w, h, x0, y0, w, h);
    out += body_[i];
    out += "</svg>\n";
    double ly = y0 + 14;
    for (const auto& s : legend_) {
      if (s.panel != static_cast<int>(i)) continue;
      out += fmt::format(
          "<rect x=\"{}\" y=\"{}\" width=\"10\" height=\"10\" fill=\"{}\"/>"
          "<text x=\"{}\" y=\"{}\">{}</text>\n",
          x0 + w - 110, ly - 9, s.color, x0 + w - 96, ly, escape(s.label));
      ly += 14;
    }
    out += "</g>\n";
  }
  out += "</svg>\n";
  return out;
}

Expected<void> SvgPlot::save(const std::string& path) const {
  return write_file_atomically(path, str());
}

}  // namespace ecompass::cli
