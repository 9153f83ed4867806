// DensityCells on its own, against brute force: every disk filed once, in the cell that holds
// its position; every pair closer than d reachable through the first disk's neighbour spans
// with the right image shift; the ranges and ids consistent after any mix of moves.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "granular_langevin/core/engine/density_cells.hpp"

namespace granular_langevin::core {
namespace {

struct Gas {
  std::vector<double> x, z;
  std::vector<DiskPath> paths;
};

// A dense layer at the bottom under an exponential atmosphere, as a gas on a wall is (so that
// rows of one column and of many, and wide rows of several stores, all occur).
Gas gas(long N, double L, double d, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> ux(0.0, L);
  std::exponential_distribution<double> ez(1.0 / (20.0 * d));
  Gas g;
  for (long i = 0; i < N; ++i) {
    const double x = ux(rng),
                 z = i % 3 == 0 ? 0.5 * d + 3.0 * d * std::generate_canonical<double, 53>(rng) : 0.5 * d + ez(rng);
    g.x.push_back(x), g.z.push_back(z);
    g.paths.push_back(DiskPath{x, z, 0.0, 0.0});
  }
  return g;
}

void expect_consistent(const DensityCells& cells, long N) {
  std::vector<int> count(cells.cells(), 0);
  for (long i = 0; i < N; ++i) ++count[cells.cell(int(i))];
  long filed = 0;
  for (int s = 0; s < cells.stores(); ++s) {
    const auto& disks = cells.store(s).disks;
    filed += long(disks.size());
    for (int q = 0; q < int(disks.size()); ++q) {
      const int c = cells.cell(disks[q].id);
      ASSERT_EQ(cells.store_of(c), s);
      ASSERT_GE(q, cells.cell_begin(c));
      ASSERT_LT(q, cells.cell_end(c));
    }
  }
  EXPECT_EQ(filed, N);  // each disk once
  for (int c = 0; c < cells.cells(); ++c) ASSERT_EQ(cells.cell_end(c) - cells.cell_begin(c), count[c]) << c;
}

TEST(DensityCells, EveryDiskIsFiledOnceInTheCellOfItsPosition) {
  const long N = 3000;
  const double L = 300.0, d = 1.0;  // wide rows: several stores each
  const Gas g = gas(N, L, d, 7);
  DensityCells cells(N, L, d);
  ASSERT_TRUE(cells.recut(g.x, g.z, g.paths));
  EXPECT_GT(cells.rows(), 3);
  EXPECT_GT(cells.stores(), cells.rows());  // some row has more than kStoreCols columns
  expect_consistent(cells, N);
  for (long i = 0; i < N; ++i) {
    const int c = cells.cell(int(i)), k = cells.row_of(c);
    EXPECT_EQ(c, cells.cell_of(g.x[i], g.z[i]));
    EXPECT_GE(g.z[i], cells.row_lo(k));
    if (k + 1 < cells.rows()) {
      EXPECT_LT(g.z[i], cells.row_lo(k + 1));
    }
    const int col = c - cells.row_first(k);
    EXPECT_GE(g.x[i], col * cells.row_width(k) * (1 - 1e-12));
    EXPECT_LE(g.x[i], (col + 1) * cells.row_width(k) * (1 + 1e-12));
    EXPECT_GE(cells.row_width(k), d);  // no cell narrower than a disk
  }
}

TEST(DensityCells, EveryPairWithinADiameterIsReachedWithItsImageShift) {
  for (const double L : {10.0, 37.5, 300.0}) {
    const long N = 1500;
    const double d = 1.0;
    const Gas g = gas(N, L, d, 11);
    DensityCells cells(N, L, d);
    ASSERT_TRUE(cells.recut(g.x, g.z, g.paths));
    long pairs = 0;
    for (long i = 0; i < N; ++i) {
      for (long j = 0; j < N; ++j) {
        if (i == j) continue;
        for (const int image : {-1, 0, 1}) {  // j's image at x_j + image L
          const double dx = g.x[i] - (g.x[j] + image * L), dz = g.z[i] - g.z[j];
          if (dx * dx + dz * dz > d * d) continue;
          ++pairs;
          const int cj = cells.cell(int(j));
          bool found = false;
          const int ci = cells.cell(int(i));
          for (int n = cells.spans_begin(ci); n < cells.spans_begin(ci + 1) && !found; ++n) {
            const DensityCells::Span& s = cells.span(n);
            const bool holds = s.store == cells.store_of(cj) && s.first_cell <= cj && cj <= s.last_cell;
            found = holds && (s.sweep || s.shift == image * L);
          }
          ASSERT_TRUE(found) << "L " << L << ": disks " << i << " and " << j << " (image " << image << ")";
        }
      }
    }
    EXPECT_GT(pairs, N / 10) << L;  // the test saw close pairs at all
  }
}

TEST(DensityCells, MovesKeepRangesAndIdsConsistent) {
  const long N = 2000;
  const double L = 120.0, d = 1.0;
  const Gas g = gas(N, L, d, 5);
  DensityCells cells(N, L, d);
  ASSERT_TRUE(cells.recut(g.x, g.z, g.paths));
  std::mt19937 rng(3);
  int overfull = 0;
  for (int move = 0; move < 20000; ++move) {
    const int i = int(rng() % N), c = cells.cell(i), k = cells.row_of(c), col = c - cells.row_first(k);
    const int dir = rng() % 2 ? 1 : -1;
    const bool within = (dir > 0 && col + 1 < cells.row_cols(k)) || (dir < 0 && col > 0);
    if (within && cells.store_of(c + dir) == cells.store_of(c)) {
      overfull += cells.step_column(i, dir);
    } else {
      cells.remove(i);
      overfull += cells.insert(i, int(rng() % cells.cells()), g.paths[i]);
    }
    if (move % 1000 == 0) expect_consistent(cells, N);
  }
  expect_consistent(cells, N);
  EXPECT_GT(overfull, 0);  // random moves pile some cell beyond kOverfull, and it says so
  // The mirrored trajectory follows set().
  cells.set(17, DiskPath{1.0, 2.0, 3.0, 4.0});
  const int c = cells.cell(17);
  bool seen = false;
  for (const auto& m : cells.store(cells.store_of(c)).disks)
    if (m.id == 17) seen = m.x0 == 1.0 && m.z0 == 2.0 && m.vx == 3.0 && m.u == 4.0;
  EXPECT_TRUE(seen);
}

TEST(DensityCells, HeightsBeyondResolutionAreReported) {
  const long N = 200;
  std::vector<double> x(N), z(N);
  std::vector<DiskPath> paths(N);
  for (long i = 0; i < N; ++i)
    x[i] = 0.01 * double(i), z[i] = 1e300 * (1.0 + 1e-17 * double(i)), paths[i] = {x[i], z[i], 0, 0};
  DensityCells cells(N, 5.0, 1.0);
  EXPECT_FALSE(cells.recut(x, z, paths));
  expect_consistent(cells, N);
}

}  // namespace
}  // namespace granular_langevin::core
