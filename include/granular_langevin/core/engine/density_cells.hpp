// The 2D engine's neighbour cells, which follow the gas's density: rows cut bottom-up from the
// sorted heights so that each cell holds about one disk where the gas is dense and a few where
// it is dilute (never wider than a mean free path), each row with its own column count, the
// top row unbounded above. A row's columns are cut into stores of at most kStoreCols columns;
// the disks of a store sit ordered by column, cell c's being [cell_begin(c), cell_end(c)) there,
// so the neighbour cells of a cell form a few contiguous spans, each with one periodic-image
// shift. Each store mirrors its disks' trajectories: a span is one contiguous run of records.
//
// Hand-written because it is the engine's neighbour search (docs/engine.md), part of the
// product; its layout is what the pair filter streams through.
#pragma once

#include <cstddef>
#include <utility>
#include <vector>

namespace granular_langevin::core {

// A disk's free-fall trajectory in local time t: x = x0 + vx t, z = z0 + u t - g t^2 / 2.
struct DiskPath {
  double x0, z0, vx, u;  // [length], [length], [length/time], [length/time]
};

class DensityCells {
 public:
  // Cells are at least d (1 + kCellMargin) on a side, and neighbour ranges reach d (1 +
  // kCellMargin / 2): a partner within d is found even if round-off put a disk on the wrong
  // side of a cell edge, and a cell of exactly d (L = 10 d) does not pull in a fourth column.
  static constexpr double kCellMargin = 1e-6;
  // Disks per cell the re-cut aims at in the dense parts (kTargetPerCell) and at most in the
  // dilute parts (kDiluteOccupancy); tuned on the shipped N = 1000 and N = 200 scenes (docs/engine.md).
  static constexpr double kTargetPerCell = 1.0;
  static constexpr double kDiluteOccupancy = 8.0;
  static constexpr std::size_t kOverfull = 24;  // a cell this full asks for an early re-cut
  // Columns per store at most: a disk entering or leaving a store shifts the store's arrays and
  // renumbers its later cells, so a store as wide as a row made each move between rows cost
  // O(L-hat) (docs/performance.md); rows of L-hat = 10 have one store each.
  static constexpr int kStoreCols = 32;

  struct Mirror : DiskPath {
    int id;  // the disk
  };
  struct Store {
    std::vector<Mirror> disks;
  };
  struct Span {
    int store, first_cell, last_cell;  // cells first..last (inclusive) of one store
    double shift;                      // x shift of their images [length]
    bool sweep;                        // x runs free in this row or the disk's: sweep the images
  };

  // N disks of diameter d in a box of width L [length].
  DensityCells(long N, double L, double d);

  // New rows and columns from the disks' heights z, and every disk filed by its position
  // (x_free: x unwrapped where it runs free) with its trajectory. false when the heights are far
  // beyond what a double resolves (rows could not be cut above one another).
  bool recut(const std::vector<double>& x_free, const std::vector<double>& z, const std::vector<DiskPath>& paths);
  int cell_of(double x, double z) const;  // of a position (x in [0, L) or free)

  // Disk i into `cell`, at the end of its range; true if the cell is now overfull.
  bool insert(int i, int cell, const DiskPath& path);
  void remove(int i);
  // Disk i to the next (+1) or previous (-1) cell of its store; true if that one is overfull.
  bool step_column(int i, int dir);
  void set(int i, const DiskPath& path) {
    static_cast<DiskPath&>(stores_[cell_store_[cell_[i]]].disks[pos_[i]]) = path;
  }

  int rows() const { return static_cast<int>(row_cols_.size()); }
  int cells() const { return static_cast<int>(cell_begin_.size()); }
  int stores() const { return static_cast<int>(stores_.size()); }
  int cell(int i) const { return cell_[i]; }  // disk i's cell
  int row_of(int c) const { return cell_row_[c]; }
  double row_lo(int k) const { return row_lo_[k]; }  // row k spans [row_lo(k), row_lo(k + 1)) [length]
  int row_cols(int k) const { return row_cols_[k]; }
  double row_width(int k) const { return row_width_[k]; }  // of its columns [length]
  int row_first(int k) const { return row_first_[k]; }     // its first cell
  int store_of(int c) const { return cell_store_[c]; }
  const Store& store(int s) const { return stores_[s]; }
  int cell_begin(int c) const { return cell_begin_[c]; }
  int cell_end(int c) const { return cell_end_[c]; }
  // Cell c's neighbour spans: span(n) for n in [spans_begin(c), spans_begin(c + 1)).
  int spans_begin(int c) const { return nbr_begin_[c]; }
  const Span& span(int n) const { return spans_[n]; }

 private:
  long N_;
  double L_, d_;
  std::vector<double> row_lo_, row_width_;
  std::vector<int> row_cols_, row_first_;
  std::vector<int> cell_row_;
  std::vector<Store> stores_;
  std::vector<int> cell_store_;      // each cell's store
  std::vector<int> store_end_cell_;  // one past each store's last cell
  std::vector<int> cell_begin_, cell_end_;
  std::vector<int> nbr_begin_;  // each cell's spans: spans_[nbr_begin_[c] ..]
  std::vector<Span> spans_;
  std::vector<int> cell_, pos_;  // each disk's cell and index in its store
};

// Inline: a cell crossing calls these, and crossings are most events in a dilute gas.
inline bool DensityCells::insert(int i, int cell, const DiskPath& path) {
  const int s = cell_store_[cell];
  std::vector<Mirror>& disks = stores_[s].disks;
  const int at = cell_end_[cell];
  disks.insert(disks.begin() + at, Mirror{path, i});
  for (int q = at; q < static_cast<int>(disks.size()); ++q) pos_[disks[q].id] = q;
  cell_[i] = cell;
  ++cell_end_[cell];
  for (int c = cell + 1; c < store_end_cell_[s]; ++c) ++cell_begin_[c], ++cell_end_[c];
  return static_cast<std::size_t>(cell_end_[cell] - cell_begin_[cell]) > kOverfull;
}

inline void DensityCells::remove(int i) {
  const int cell = cell_[i], s = cell_store_[cell];
  std::vector<Mirror>& disks = stores_[s].disks;
  const int at = pos_[i];
  disks.erase(disks.begin() + at);
  for (int q = at; q < static_cast<int>(disks.size()); ++q) pos_[disks[q].id] = q;
  --cell_end_[cell];
  for (int c = cell + 1; c < store_end_cell_[s]; ++c) --cell_begin_[c], --cell_end_[c];
}

inline bool DensityCells::step_column(int i, int dir) {
  // Swap the disk to the edge of its range that borders the target cell, then move the border
  // (the target is in the same store).
  const int cell = cell_[i];
  std::vector<Mirror>& disks = stores_[cell_store_[cell]].disks;
  const int edge = dir > 0 ? cell_end_[cell] - 1 : cell_begin_[cell];
  const int other = disks[edge].id, at = pos_[i];
  std::swap(disks[at], disks[edge]);
  pos_[other] = at;
  pos_[i] = edge;
  if (dir > 0)
    --cell_end_[cell], --cell_begin_[cell + 1];
  else
    ++cell_begin_[cell], ++cell_end_[cell - 1];
  const int target = cell + dir;
  cell_[i] = target;
  return static_cast<std::size_t>(cell_end_[target] - cell_begin_[target]) > kOverfull;
}

}  // namespace granular_langevin::core
