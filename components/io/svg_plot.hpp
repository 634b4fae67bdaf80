// A small SVG chart writer for the offline tools' --plot output: panels with axes, lines, points
// and a legend. Meant for a person to look at, not for publication.
#pragma once

#include <string>
#include <vector>

#include "ecompass/expected.hpp"

namespace ecompass::cli {

class SvgPlot {
 public:
  struct Panel {
    double x = 0, y = 0, width = 400, height = 300;     // placement in the figure, px
    double x_min = 0, x_max = 1, y_min = 0, y_max = 1;  // data range shown
    std::string title, x_label, y_label;
    bool equal_aspect = false;  // widen the shorter data range so circles stay round
  };

  SvgPlot(double width, double height, std::string title = {});

  // Adds a panel and returns its index for the drawing calls below.
  int add_panel(Panel panel);
  void line(int panel, const std::vector<double>& xs, const std::vector<double>& ys,
            const std::string& color, double stroke_width = 1.0, const std::string& label = {});
  void points(int panel, const std::vector<double>& xs, const std::vector<double>& ys,
              const std::string& color, double radius = 1.2, const std::string& label = {});
  // Smallest range covering `values` (finite ones), padded by `pad` of its span.
  static void range(const std::vector<double>& values, double& lo, double& hi, double pad = 0.05);

  std::string str() const;
  // Writes the SVG atomically.
  Expected<void> save(const std::string& path) const;

 private:
  struct Series {
    int panel;
    std::string label, color;
  };
  double px(const Panel& p, double x) const;
  double py(const Panel& p, double y) const;

  double width_, height_;
  std::string title_;
  std::vector<Panel> panels_;
  std::vector<std::string> body_;  // drawn elements per panel, in order
  std::vector<Series> legend_;
};

}  // namespace ecompass::cli
