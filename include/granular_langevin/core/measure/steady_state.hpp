// Whether the averaged stretch of a run or a record is a steady state, from its averaging
// blocks: no trend of E_K or Z across them, none of the COM's fluctuations (the blocks' variance
// of Z and mean V_z^2, where the record has them: a noise that changes leaves the means alone),
// and (for a run, which has the tallies) an energy input that the dissipation balances. Shared by the run summary,
// the stream summary and the record analysis, so that all say the same of one trajectory.
#pragma once

#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <vector>

#include "granular_langevin/core/measure/estimate.hpp"

namespace granular_langevin::core {

// A difference counts when it is this many standard errors out and above the floor: relative
// for the drifts (of the whole mean) and the imbalance (of the larger of input and dissipation).
constexpr double kSteadySigmas = 4.0;
constexpr double kDriftFloor = 0.005;
constexpr double kImbalanceFloor = 0.01;
// The fluctuations' trend counts above this relative change: a block's variance scatters far more
// than its mean, and a few per cent of trend is within what the block length's bias can make of
// a slow drift in the mean.
constexpr double kFluctuationFloor = 0.05;

struct SteadyState {
  std::optional<bool> steady;  // nullopt: fewer than 4 blocks, too few to tell
  // The blocks' linear trend as the change between the halves' centres, over |whole mean|.
  Estimate E_K_drift, Z_drift;
  // Of the fluctuations, where the input has them: the change between the halves' means, over
  // |whole mean|.
  std::optional<Estimate> Z_var_drift, V2_drift;
  std::optional<Estimate> imbalance;  // (input - dissipation) / max(input, dissipation)
  std::string note;                   // why not steady, and the warm-up it would take ("" otherwise)
};

struct SteadyInput {
  std::vector<double> E_K, Z;  // block means, in time order [energy], [length]
  // The COM's fluctuations per block (empty: not known): Z's variance in the block [length^2] and
  // the mean V_z^2 [length^2/time^2].
  std::vector<double> Z_var, V2;
  double block_time = 0.0;  // simulated time per block [time]
  double warmup = 0.0;      // the warm-up before the first block [time]
  // The gas's own time c/g [time]: blocks shorter than it hold correlated fluctuations that
  // passed for a drift (Fig. 3 records of a few c/g were "not steady" in 2 of 3 seeds), so the
  // drifts' errors count pieces of c/g, not blocks, as independent. 0: not known.
  double gas_time = 0.0;
  // Energy input and dissipation rates per block [energy/time] (empty: not known), and the
  // mean energy the gas holds (kinetic and potential) [energy].
  std::vector<double> input, dissipation;
  double stored_energy = 0.0;
};

SteadyState steady_state(const SteadyInput& in);
// The verdict as the messages carry it: 1 steady, 0 not, -1 too short to tell.
inline int steady_code(const SteadyState& s) { return s.steady ? (*s.steady ? 1 : 0) : -1; }
// steady (true/false/null), steady_note, E_K_drift(_err), Z_drift(_err), energy_imbalance(_err).
void put_steady_state(nlohmann::json& j, const SteadyState& s);

}  // namespace granular_langevin::core
