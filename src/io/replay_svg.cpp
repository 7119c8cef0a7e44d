// The static Fig. 5 plot (paper Fig. 5): stacked panels of polylines over a shared time axis,
// written as a standalone SVG document.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "replay_internal.hpp"

namespace caravan::replay_detail {

namespace {

constexpr double kWidth = 760.0;
constexpr double kPanelHeight = 200.0;
constexpr double kLeft = 64.0, kRight = 16.0, kTop = 44.0, kGap = 34.0, kBottom = 40.0;

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", v);
  return buf;
}

// About `count` round tick values covering [lo, hi] (steps 1, 2, 2.5, 5 times a power of ten).
std::vector<double> NiceTicks(double lo, double hi, int count) {
  std::vector<double> ticks;
  if (!(hi > lo)) return {lo};
  const double raw = (hi - lo) / std::max(1, count);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = 10.0 * mag;
  for (const double m : {1.0, 2.0, 2.5, 5.0, 10.0}) {
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  }
  for (double v = std::ceil(lo / step) * step; v <= hi + 1e-9 * step; v += step) {
    ticks.push_back(std::abs(v) < 1e-9 * step ? 0.0 : v);
  }
  // A round step can leave a short axis with one label: ask for more until there are three.
  if (ticks.size() < 3 && count < 64) return NiceTicks(lo, hi, 2 * count);
  return ticks;
}

std::string TickLabel(double v, double step) {
  int digits = static_cast<int>(-std::floor(std::log10(step) + 1e-9));
  const double scaled = step * std::pow(10.0, digits);
  if (std::abs(scaled - std::round(scaled)) > 1e-6) ++digits;  // steps of 2.5
  digits = std::clamp(digits, 0, 8);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

}  // namespace

std::string XmlEscape(std::string_view s) {
  std::string out;
  out.reserve(s.size());
  for (const char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      default:
        // Control characters are not allowed in XML 1.0 (except tab, newline, carriage return).
        if (static_cast<unsigned char>(c) >= 0x20 || c == '\t' || c == '\n' || c == '\r') out += c;
    }
  }
  return out;
}

std::string RobotColor(std::size_t robot_index) {
  static constexpr std::array<const char*, 8> kColors = {"#1f77b4", "#ff7f0e", "#9467bd", "#8c564b",
                                                         "#e377c2", "#17becf", "#bcbd22", "#7f7f7f"};
  return kColors[robot_index % kColors.size()];
}

std::string FigureSvg(const std::string& title, const std::vector<SvgPanel>& panels, double t0, double t1,
                      const std::vector<SvgMark>& marks) {
  if (!(t1 > t0)) t1 = t0 + 1.0;
  const double height = kTop + static_cast<double>(panels.size()) * (kPanelHeight + kGap) - kGap + kBottom;
  const double plot_w = kWidth - kLeft - kRight;
  std::ostringstream os;
  os << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
     << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << kWidth << "\" height=\"" << Num(height)
     << "\" viewBox=\"0 0 " << kWidth << ' ' << Num(height) << "\" font-family=\"sans-serif\" font-size=\"11\">\n"
     << "<rect width=\"100%\" height=\"100%\" fill=\"#ffffff\"/>\n"
     << "<text x=\"" << kLeft << "\" y=\"22\" font-size=\"14\" font-weight=\"bold\">" << XmlEscape(title)
     << "</text>\n";
  const auto X = [&](double t) { return kLeft + (t - t0) / (t1 - t0) * plot_w; };
  const std::vector<double> t_ticks = NiceTicks(t0, t1, 8);
  const double t_step = t_ticks.size() > 1 ? t_ticks[1] - t_ticks[0] : 1.0;

  for (std::size_t p = 0; p < panels.size(); ++p) {
    const SvgPanel& panel = panels[p];
    const double top = kTop + static_cast<double>(p) * (kPanelHeight + kGap);
    const double bottom = top + kPanelHeight;
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (const auto& s : panel.series) {
      for (std::size_t k = 0; k < s.y.size() && k < s.t.size(); ++k) {
        if (std::isfinite(s.y[k]) && s.t[k] >= t0 && s.t[k] <= t1) {
          lo = std::min(lo, s.y[k]);
          hi = std::max(hi, s.y[k]);
        }
      }
    }
    if (!std::isfinite(lo)) {
      lo = 0.0;
      hi = 1.0;
    }
    if (hi - lo < 1e-9) {
      const double m = std::max(1e-3, std::abs(lo) * 0.1);
      lo -= m;
      hi += m;
    }
    const double pad = 0.06 * (hi - lo);
    lo -= pad;
    hi += pad;
    const auto Y = [&](double v) { return top + (hi - v) / (hi - lo) * kPanelHeight; };

    os << "<g>\n<text x=\"" << kLeft << "\" y=\"" << Num(top - 8) << "\" font-weight=\"bold\">" << XmlEscape(panel.title)
       << (panel.unit.empty() ? "" : " [" + XmlEscape(panel.unit) + "]") << "</text>\n";
    for (const auto& m : marks) {
      const double a = std::clamp(m.t0, t0, t1), b = std::clamp(m.t1, t0, t1);
      if (m.t1 > m.t0) {
        os << "<rect x=\"" << Num(X(a)) << "\" y=\"" << Num(top) << "\" width=\"" << Num(X(b) - X(a)) << "\" height=\""
           << Num(kPanelHeight) << "\" fill=\"" << XmlEscape(m.color) << "\" fill-opacity=\"0.12\"/>\n";
      } else if (m.t0 >= t0 && m.t0 <= t1) {
        os << "<line x1=\"" << Num(X(a)) << "\" y1=\"" << Num(top) << "\" x2=\"" << Num(X(a)) << "\" y2=\"" << Num(bottom)
           << "\" stroke=\"" << XmlEscape(m.color) << "\" stroke-dasharray=\"4 3\"/>\n";
      }
      if (p == 0 && !m.label.empty()) {
        os << "<text x=\"" << Num(X(a) + 3) << "\" y=\"" << Num(top + 12) << "\" fill=\"" << XmlEscape(m.color) << "\">"
           << XmlEscape(m.label) << "</text>\n";
      }
    }
    // Grid, ticks and labels.
    os << "<g stroke=\"#e3e3e3\" stroke-width=\"1\">\n";
    for (const double v : t_ticks) {
      os << "<line x1=\"" << Num(X(v)) << "\" y1=\"" << Num(top) << "\" x2=\"" << Num(X(v)) << "\" y2=\"" << Num(bottom) << "\"/>\n";
    }
    const std::vector<double> y_ticks = NiceTicks(lo, hi, 5);
    for (const double v : y_ticks) {
      os << "<line x1=\"" << kLeft << "\" y1=\"" << Num(Y(v)) << "\" x2=\"" << Num(kLeft + plot_w) << "\" y2=\"" << Num(Y(v))
         << "\"/>\n";
    }
    os << "</g>\n<g fill=\"#444\">\n";
    for (const double v : t_ticks) {
      os << "<text x=\"" << Num(X(v)) << "\" y=\"" << Num(bottom + 14) << "\" text-anchor=\"middle\">" << TickLabel(v, t_step)
         << "</text>\n";
    }
    const double y_step = y_ticks.size() > 1 ? y_ticks[1] - y_ticks[0] : 1.0;
    for (const double v : y_ticks) {
      os << "<text x=\"" << Num(kLeft - 6) << "\" y=\"" << Num(Y(v) + 4) << "\" text-anchor=\"end\">" << TickLabel(v, y_step)
         << "</text>\n";
    }
    os << "</g>\n<rect x=\"" << kLeft << "\" y=\"" << Num(top) << "\" width=\"" << Num(plot_w) << "\" height=\""
       << Num(kPanelHeight) << "\" fill=\"none\" stroke=\"#888\"/>\n";
    // Curves: one polyline per run of finite samples.
    for (const auto& s : panel.series) {
      std::ostringstream pts;
      auto flush = [&]() {
        const std::string text = pts.str();
        if (!text.empty()) {
          os << "<polyline fill=\"none\" stroke=\"" << XmlEscape(s.color) << "\" stroke-width=\"1.5\" points=\"" << text << "\"/>\n";
        }
        pts.str("");
      };
      for (std::size_t k = 0; k < s.y.size() && k < s.t.size(); ++k) {
        if (!std::isfinite(s.y[k]) || !std::isfinite(s.t[k]) || s.t[k] < t0 || s.t[k] > t1) {
          flush();
          continue;
        }
        pts << Num(X(s.t[k])) << ',' << Num(Y(s.y[k])) << ' ';
      }
      flush();
    }
    // Legend, top right inside the panel.
    double lx = kLeft + plot_w - 8;
    for (auto it = panel.series.rbegin(); it != panel.series.rend(); ++it) {
      const double w = 7.0 * static_cast<double>(it->label.size()) + 26.0;
      lx -= w;
      os << "<line x1=\"" << Num(lx) << "\" y1=\"" << Num(top + 12) << "\" x2=\"" << Num(lx + 16) << "\" y2=\"" << Num(top + 12)
         << "\" stroke=\"" << XmlEscape(it->color) << "\" stroke-width=\"2.5\"/>\n"
         << "<text x=\"" << Num(lx + 20) << "\" y=\"" << Num(top + 16) << "\">" << XmlEscape(it->label) << "</text>\n";
    }
    os << "</g>\n";
  }
  os << "<text x=\"" << Num(kLeft + plot_w / 2) << "\" y=\"" << Num(height - 8) << "\" text-anchor=\"middle\">time [s]</text>\n"
     << "</svg>\n";
  return os.str();
}

}  // namespace caravan::replay_detail
