// The drive's response from a lock-in and its blocks' pieces (docs/physics.md §3.2), shared by
// the exact run summary and the record analysis.
//
// Hand-written: one of the product's estimators. The pieces of a lock-in taken by parts (from
// V_z, or from differences of Z) add up to the whole and share no end terms, so their batch
// means are its errors: the part along the response (X, Y) for the amplitude, the part across
// it for the phase. The two differ (the bed's slow changes move the phase more than the
// amplitude), so one noise PSD for both would be wrong for one of them.
#pragma once

#include <vector>

#include "granular_langevin/core/measure/estimate.hpp"

namespace granular_langevin::core {

struct LockinResponse {
  Estimate zeta;       // |(X, Y)| less the noise's bias, over A0 [1]; its error along (X, Y)
  Estimate theta;      // atan2(Y, X) [rad]; its error across (X, Y), over |(X, Y)|
  double noise = 0.0;  // Var X + Var Y, subtracted from X^2 + Y^2 [length^2] (0: fewer than 2 blocks)
};

// X, Y: the whole record's lock-in [length]; block_X, block_Y: each block's, in time order;
// A0: the plate's amplitude [length].
LockinResponse lockin_response(double X, double Y, const std::vector<double>& block_X,
                               const std::vector<double>& block_Y, double A0);

}  // namespace granular_langevin::core
