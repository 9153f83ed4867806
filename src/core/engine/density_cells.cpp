#include "granular_langevin/core/engine/density_cells.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace granular_langevin::core {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
long floor_div(long j, long n) { return j >= 0 ? j / n : -((-j + n - 1) / n); }
}  // namespace

DensityCells::DensityCells(long N, double L, double d) : N_(N), L_(L), d_(d), cell_(N, -1), pos_(N, -1) {}

int DensityCells::cell_of(double x, double z) const {
  const int k = static_cast<int>(std::upper_bound(row_lo_.begin() + 1, row_lo_.end(), z) - row_lo_.begin()) - 1;
  const int col = std::clamp(static_cast<int>(std::floor(x / row_width_[k])), 0, row_cols_[k] - 1);
  return row_first_[k] + col;
}

bool DensityCells::recut(const std::vector<double>& x_free, const std::vector<double>& z,
                         const std::vector<DiskPath>& paths) {
  bool resolved = true;
  std::vector<double> h(z);
  std::sort(h.begin(), h.end());

  const double side_min = d_ * (1.0 + kCellMargin);
  const int nx_max = static_cast<int>(std::clamp<double>(std::floor(L_ / side_min), 1.0, double(std::max(1L, N_))));
  const long m_full = std::max(1L, static_cast<long>(std::ceil(kTargetPerCell * nx_max)));
  row_lo_.assign(1, -kInf);
  row_cols_.clear();
  // Rows bottom-up, from the local number density n of the next m_full disks: where the gas is
  // dense (mean free path below d) a cell is side_min wide, one disk; where it is dilute,
  // crossings outnumber collisions, and a cell grows towards kDiluteOccupancy disks, but never
  // beyond a mean free path. Rows are at least side_min high, and each takes at least one
  // disk, so there are at most N rows.
  const auto cell_side = [&](double n_local) {  // n_local [1/length^2] -> cell side [length]
    const double mean_free_path = 1.0 / (2.0 * std::sqrt(2.0) * n_local * d_);
    return std::max(side_min, std::min(std::sqrt(kDiluteOccupancy / n_local), mean_free_path));
  };
  double lo = h.empty() ? 0.0 : h[0] - 0.5 * d_;
  long p = 0;
  while (N_ - p > m_full) {
    const auto top_for = [&](long m) { return std::max(0.5 * (h[p + m - 1] + h[p + m]), lo + side_min); };
    const double n_local = double(m_full) / (L_ * (top_for(m_full) - lo));  // [1/length^2]
    const double side = cell_side(n_local);
    const int cols = std::clamp(static_cast<int>(L_ / side), 1, nx_max);
    const long m = std::clamp(static_cast<long>(std::ceil(n_local * L_ * side)), 1L, N_ - p - 1);
    const double top = top_for(m);
    if (!(top > lo)) {  // lo + side_min == lo: heights far beyond kResolvedHeight d
      resolved = false;
      ++p;  // so the loop still ends; the run stops after this event
    }
    row_cols_.push_back(cols);
    row_lo_.push_back(top);
    lo = top;
    while (p < N_ && h[p] < top) ++p;
  }
  // The top row is unbounded above; its columns follow the density of its own disks, up to the
  // highest, like the rows below: the dilute hot tail is where columns cost the most crossings.
  {
    const long m = N_ - p;
    const double height = std::max(h.empty() ? 0.0 : h.back() + 0.5 * d_ - lo, side_min);
    const double n_local = double(m) / (L_ * height);  // [1/length^2]
    const double side = cell_side(n_local);
    const int cols_for_disks = std::clamp(static_cast<int>(m / kTargetPerCell), 1, nx_max);
    row_cols_.push_back(std::clamp(static_cast<int>(L_ / side), 1, cols_for_disks));
  }

  const int n_rows = rows();
  row_width_.resize(n_rows);
  row_first_.resize(n_rows + 1);
  row_first_[0] = 0;
  for (int k = 0; k < n_rows; ++k) {
    row_width_[k] = L_ / row_cols_[k];
    row_first_[k + 1] = row_first_[k] + row_cols_[k];
  }
  const int n_cells = row_first_[n_rows];
  cell_row_.resize(n_cells);
  // Each row's columns in ceil(cols / kStoreCols) stores of near-equal width, bottom-up.
  cell_store_.resize(n_cells);
  store_end_cell_.clear();
  for (int k = 0; k < n_rows; ++k) {
    const int parts = (row_cols_[k] + kStoreCols - 1) / kStoreCols;
    for (int part = 0; part < parts; ++part) {
      const int first = row_first_[k] + row_cols_[k] * part / parts;
      const int end = row_first_[k] + row_cols_[k] * (part + 1) / parts;
      for (int c = first; c < end; ++c) cell_store_[c] = static_cast<int>(store_end_cell_.size());
      store_end_cell_.push_back(end);
    }
  }
  nbr_begin_.assign(1, 0);
  spans_.clear();
  const double reach = d_ * (1.0 + 0.5 * kCellMargin);
  for (int k = 0; k < n_rows; ++k) {
    for (int c = 0; c < row_cols_[k]; ++c) {
      cell_row_[row_first_[k] + c] = k;
      // Every (cell, image) of rows k-1..k+1 that overlaps this cell's x-range widened by d,
      // as runs of adjacent cells with one shift.
      const double lo_x = c * row_width_[k] - reach, hi_x = (c + 1) * row_width_[k] + reach;
      for (int q = std::max(0, k - 1); q <= std::min(n_rows - 1, k + 1); ++q) {
        if (row_cols_[k] == 1 || row_cols_[q] == 1) {                    // x runs free on one side: sweep images
          for (int first = row_first_[q]; first < row_first_[q + 1];) {  // of every store of row q
            const int end = store_end_cell_[cell_store_[first]];
            spans_.push_back(Span{cell_store_[first], first, end - 1, 0.0, true});
            first = end;
          }
          continue;
        }
        const long n = row_cols_[q];
        const long j_lo = static_cast<long>(std::floor(lo_x / row_width_[q]));
        const long j_hi = static_cast<long>(std::ceil(hi_x / row_width_[q])) - 1;
        for (long j = j_lo; j <= j_hi; ++j) {
          const long wrap = floor_div(j, n);
          const int cell = row_first_[q] + static_cast<int>(j - wrap * n);
          const double shift = double(wrap) * L_;
          if (j > j_lo && spans_.back().shift == shift && spans_.back().store == cell_store_[cell])
            spans_.back().last_cell = cell;
          else
            spans_.push_back(Span{cell_store_[cell], cell, cell, shift, false});
        }
      }
      nbr_begin_.push_back(static_cast<int>(spans_.size()));
    }
  }
  // Fill the stores by counting sort on the cell index.
  std::vector<int> cell_of_disk(N_), count(n_cells, 0);
  for (long i = 0; i < N_; ++i) ++count[cell_of_disk[i] = cell_of(x_free[i], z[i])];
  const int n_stores = static_cast<int>(store_end_cell_.size());
  stores_.resize(n_stores);
  cell_begin_.resize(n_cells);
  cell_end_.resize(n_cells);
  for (int s = 0, c = 0; s < n_stores; ++s) {
    int offset = 0;
    for (; c < store_end_cell_[s]; ++c) {
      cell_begin_[c] = cell_end_[c] = offset;
      offset += count[c];
    }
    stores_[s].disks.resize(offset);
  }
  for (long i = 0; i < N_; ++i) {
    const int c = cell_of_disk[i];
    const int at = cell_end_[c]++;
    stores_[cell_store_[c]].disks[at] = Mirror{paths[i], static_cast<int>(i)};
    cell_[i] = c;
    pos_[i] = at;
  }
  return resolved;
}

}  // namespace granular_langevin::core
