#include "granular_langevin/ros/spectrogram.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <string>

namespace granular_langevin::ros_wrappers {

namespace {
// A 3 x 5 pixel font for the labels, hand-written: no font library in the message path, and
// the labels need a dozen glyphs. Each glyph: five rows of three bits, top row first.
struct Glyph {
  char c;
  std::array<std::uint8_t, 5> rows;
};
constexpr Glyph kFont[] = {
    {'0', {7, 5, 5, 5, 7}}, {'1', {2, 6, 2, 2, 7}}, {'2', {7, 1, 7, 4, 7}}, {'3', {7, 1, 7, 1, 7}},
    {'4', {5, 5, 7, 1, 1}}, {'5', {7, 4, 7, 1, 7}}, {'6', {7, 4, 7, 5, 7}}, {'7', {7, 1, 1, 1, 1}},
    {'8', {7, 5, 7, 5, 7}}, {'9', {7, 5, 7, 1, 7}}, {'-', {0, 0, 7, 0, 0}}, {'.', {0, 0, 0, 0, 2}},
    {'e', {0, 7, 7, 4, 7}}, {'l', {2, 2, 2, 2, 3}}, {'o', {0, 7, 5, 5, 7}}, {'g', {7, 5, 7, 1, 6}},
    {'P', {6, 5, 6, 4, 4}}, {'w', {0, 5, 5, 7, 5}}, {'c', {0, 7, 4, 4, 7}}, {'/', {1, 1, 2, 4, 4}},
    {'W', {5, 5, 5, 7, 5}}, {' ', {0, 0, 0, 0, 0}}};
constexpr int kScale = 2;             // font pixels per glyph pixel
constexpr int kAdvance = 4 * kScale;  // glyph width and gap [pixels]
constexpr int kLeft = 40, kTop = 24, kBottom = 8, kBarGap = 8, kBarWidth = 12, kRight = 44;  // [pixels]

struct Canvas {
  sensor_msgs::Image& img;
  void put(int x, int y, const std::uint8_t (&rgb)[3]) {
    if (x < 0 || y < 0 || x >= int(img.width) || y >= int(img.height)) return;
    std::copy(rgb, rgb + 3, img.data.begin() + std::ptrdiff_t(std::size_t(y) * img.step + std::size_t(x) * 3));
  }
  void text(int x, int y, const std::string& s, const std::uint8_t (&rgb)[3]) {  // y: the glyphs' top
    for (const char ch : s) {
      for (const Glyph& g : kFont) {
        if (g.c != ch) continue;
        for (int r = 0; r < 5; ++r)
          for (int b = 0; b < 3; ++b)
            if (g.rows[std::size_t(r)] & (4 >> b))
              for (int dy = 0; dy < kScale; ++dy)
                for (int dx = 0; dx < kScale; ++dx) put(x + b * kScale + dx, y + r * kScale + dy, rgb);
      }
      x += kAdvance;
    }
  }
};

// Dark blue -> teal -> yellow, a perceptually ordered ramp, at u in [0, 1].
void ramp(double u, std::uint8_t (&rgb)[3]) {
  rgb[0] = static_cast<std::uint8_t>(255.0 * u);
  rgb[1] = static_cast<std::uint8_t>(40.0 + 200.0 * u);
  rgb[2] = static_cast<std::uint8_t>(120.0 * (1.0 - u) + 30.0);
}

std::string decade_label(int d) {
  static const char* names[] = {"1e-3", ".01", "0.1", "1", "10", "100", "1e3"};
  return d >= -3 && d <= 3 ? names[d + 3] : (d < 0 ? "1e" + std::to_string(d) : "1e" + std::to_string(d));
}
}  // namespace

void Spectrogram::add(const std::vector<double>& grid_power, double omega_hat) {
  columns_.push_back(Column{grid_power, omega_hat});
  if (columns_.size() > kColumns) columns_.pop_front();
}

sensor_msgs::Image Spectrogram::image() const {
  sensor_msgs::Image img;
  const int rows = columns_.empty() ? 0 : int(columns_.back().power.size());
  const int plot_w = int(kColumns) * kCell, plot_h = rows * kCell;
  img.width = static_cast<uint32_t>(kLeft + plot_w + kBarGap + kBarWidth + kRight);
  img.height = static_cast<uint32_t>(kTop + plot_h + kBottom);
  img.encoding = "rgb8";
  img.step = img.width * 3;
  img.data.assign(std::size_t(img.step) * img.height, 24);  // dark grey: no ordinate yet
  Canvas canvas{img};
  const std::uint8_t white[3] = {255, 255, 255}, grey[3] = {150, 150, 150};
  // The colour scale spans the finite log powers shown.
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const Column& c : columns_)
    for (const double P : c.power)
      if (P > 0.0 && std::isfinite(P)) lo = std::min(lo, std::log10(P)), hi = std::max(hi, std::log10(P));
  const int offset = int(kColumns - columns_.size());  // the newest column at the right
  const auto row_of = [&](double w_hat) {              // the grid bin of w-hat, or -1 off the grid
    const double k = (std::log10(w_hat) - low_) * per_decade_;
    return std::isfinite(k) && k >= 0.0 && k < rows ? int(k) : -1;
  };
  for (int x = 0; x < int(columns_.size()); ++x) {
    const Column& c = columns_[std::size_t(x)];
    for (int y = 0; y < rows; ++y) {
      const double P = c.power[std::size_t(y)];
      if (!(P > 0.0 && std::isfinite(P))) continue;
      std::uint8_t rgb[3];
      ramp(hi > lo ? (std::log10(P) - lo) / (hi - lo) : 0.5, rgb);
      for (int dy = 0; dy < kCell; ++dy)
        for (int dx = 0; dx < kCell; ++dx)
          canvas.put(kLeft + (offset + x) * kCell + dx, kTop + (rows - 1 - y) * kCell + dy, rgb);
    }
    if (const int y = c.omega_hat > 0.0 ? row_of(c.omega_hat) : -1; y >= 0)  // the fitted resonance
      for (int dx = 0; dx < kCell; ++dx)
        canvas.put(kLeft + (offset + x) * kCell + dx, kTop + (rows - 1 - y) * kCell + kCell / 2, white);
  }
  // The w-hat axis: a tick and a label at each decade.
  for (int d = low_; d <= low_ + rows / std::max(1, per_decade_); ++d) {
    const int y = kTop + plot_h - (d - low_) * per_decade_ * kCell;
    for (int dx = -4; dx < 0; ++dx) canvas.put(kLeft + dx, y, white);
    for (int dx = 0; dx < plot_w; dx += 6) canvas.put(kLeft + dx, y, grey);  // a dotted grid line
    const std::string label = decade_label(d);
    canvas.text(kLeft - 6 - int(label.size()) * kAdvance, y - 5, label, white);
  }
  canvas.text(2, 2, "w c/g", white);
  // The colour bar with its range in log10 of the scaled power.
  const int bar_x = kLeft + plot_w + kBarGap;
  for (int y = 0; y < plot_h; ++y) {
    std::uint8_t rgb[3];
    ramp(1.0 - double(y) / std::max(1, plot_h - 1), rgb);
    for (int dx = 0; dx < kBarWidth; ++dx) canvas.put(bar_x + dx, kTop + y, rgb);
  }
  if (hi >= lo) {
    char text[16];
    std::snprintf(text, sizeof text, "%.1f", hi);
    canvas.text(bar_x + kBarWidth + 3, kTop, text, white);
    std::snprintf(text, sizeof text, "%.1f", lo);
    canvas.text(bar_x + kBarWidth + 3, kTop + plot_h - 10, text, white);
  }
  canvas.text(bar_x - 8, 2, "log P", white);
  return img;
}

}  // namespace granular_langevin::ros_wrappers
