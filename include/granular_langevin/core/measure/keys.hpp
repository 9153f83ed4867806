// The names of every result key, declared once: a key that two results report (simulate
// --json's exact integrals and the sampled record's analysis) is one object here, so the two
// cannot drift apart in name, unit or meaning. The tables that bind keys to struct members sit
// next to their structs (run.hpp, record_analysis.hpp); schema.hpp walks them.
#pragma once

#include "granular_langevin/core/measure/schema.hpp"

namespace granular_langevin::core::keys {

inline constexpr Key E_K{"E_K", "energy", Scenes::All, "kinetic energy per particle, all components"};
inline constexpr Key E_K_x{"E_K_x", "energy", Scenes::TwoD, "its horizontal part"};
inline constexpr Key E_K_xy{"E_K_xy", "energy", Scenes::ThreeD, "its horizontal part, x and y together"};
inline constexpr Key E_K_z{"E_K_z", "energy", Scenes::TwoOrThreeD, "its vertical part"};
inline constexpr Key Z_mean{"Z_mean", "length", Scenes::All, "mean COM height"};
inline constexpr Key Z_var{"Z_var", "length^2", Scenes::All, "variance of the COM height"};
inline constexpr Key K_CM{"K_CM", "energy", Scenes::All, "COM kinetic energy (M/2) mean V_z^2"};
inline constexpr Key wall_force{"wall_force", "force", Scenes::All, "mean force of the bottom (M g when steady)"};
inline constexpr Key pair_flux{"pair_flux", "force", Scenes::All, "pair impulse per time"};
inline constexpr Key energy_input_rate{"energy_input_rate", "energy/time", Scenes::All, "energy the bottom gives"};
inline constexpr Key dissipation_rate{"dissipation_rate", "energy/time", Scenes::All, "energy the collisions lose"};
inline constexpr Key virial_residual{"virial_residual", "1", Scenes::All,
                                     "(2 K_z - M g Z + virials) / (M g Z), time means: 0 when steady"};
inline constexpr Key zeta{"zeta", "1", Scenes::Plate, "COM response amplitude over A0 (lock-in, bias subtracted)"};
inline constexpr Key theta{"theta", "rad", Scenes::Plate, "COM response phase"};
inline constexpr Key P_b{"P_b", "energy/time", Scenes::Plate, "power the plate injects"};
inline constexpr Key P_b_scaled{"P_b_scaled", "1", Scenes::Plate, "P_b / (M g A0 omega)"};
inline constexpr Key zeta_bias_correction{"zeta_bias_correction", "1", Scenes::Plate,
                                          "the noise's bias subtracted from (A0 zeta)^2, relative"};
inline constexpr Key drive_omega_hat{"drive_omega_hat", "1", Scenes::Plate, "the drive's omega c / g"};
inline constexpr Key A0_omega_over_c{"A0_omega_over_c", "1", Scenes::Plate, "A0 omega / c"};
inline constexpr Key mu_hat{"mu_hat", "g/c", Scenes::All, "friction of the Langevin fit"};
inline constexpr Key omega_hat{"omega_hat", "g/c", Scenes::All, "its restoring frequency Omega-hat"};
inline constexpr Key amplitude{"amplitude", "1", Scenes::All, "noise intensity A-hat = (I / M^2) N / (c g)"};
inline constexpr Key fdr_ratio{"fdr_ratio", "1", Scenes::All, "I / (2 M mu kT): 1 when the FDT holds"};
inline constexpr Key mu_hat_fdt{"mu_hat_fdt", "g/c", Scenes::All, "friction with the amplitude fixed by kT"};
inline constexpr Key omega_hat_fdt{"omega_hat_fdt", "g/c", Scenes::All, "its restoring frequency"};
inline constexpr Key sigma_hat{"sigma_hat", "1", Scenes::Plate, "zeta drive_omega_hat (the paper's 1.5)"};
inline constexpr Key sigma_hat_P_b{"sigma_hat_P_b", "1", Scenes::Plate, "2 P_b c / (M g A0^2 omega^2)"};
inline constexpr Key K_CM_over_E_K{"K_CM_over_E_K", "1", Scenes::Plate, "measured, batch means of the ratio"};
inline constexpr Key K_CM_over_E_K_model{"K_CM_over_E_K_model", "1", Scenes::Plate,
                                         "1 + N m (A0 zeta omega)^2 / (4 E_K)"};
inline constexpr Key K_CM_over_kT_half{"K_CM_over_kT_half", "1", Scenes::ThermalWall,
                                       "K_CM / (kT / 2), kT = 2 E_K / dimension"};
inline constexpr Key K_CM_over_Kz{"K_CM_over_Kz", "1", Scenes::ThermalWall, "K_CM / (m mean v_z^2 / 2)"};
inline constexpr Key lambda{"lambda", "1", Scenes::TwoD, "thermal wall: (sqrt(pi)/2) (N / L-hat) sqrt(1 - r^2)"};
inline constexpr Key lambda_c{"lambda_c", "1", Scenes::TwoD, "its critical value 1.0656859208"};
inline constexpr Key kcm_rescale{"kcm_rescale", "1", Scenes::ThermalWall,
                                 "m c^2 / (4 K_CM): the display spectrum's factor to mu-hat / D-hat"};
inline constexpr Key c{"c", "length/time", Scenes::All, "thermal speed sqrt(2 E_K / m)"};
inline constexpr Key kT{"kT", "energy", Scenes::All, "granular temperature 2 E_K / dimension"};
inline constexpr Key packing_fraction{"packing_fraction", "1", Scenes::Box, "phi = N pi d^3 / (6 V)"};
inline constexpr Key compressibility{"compressibility", "1", Scenes::Box, "P / (n kT) through the collision virial"};
inline constexpr Key compressibility_cs{"compressibility_cs", "1", Scenes::Box, "Carnahan-Starling's at phi"};
inline constexpr Key compressibility_kolafa{"compressibility_kolafa", "1", Scenes::Box,
                                            "Kolafa's at phi (to ~0.05 % below 0.5)"};
inline constexpr Key collision_rate{"collision_rate", "1/time", Scenes::Box, "pair collisions per sphere per time"};
inline constexpr Key collision_rate_enskog{"collision_rate_enskog", "1/time", Scenes::Box,
                                           "4 n d^2 g(d) sqrt(pi kT / m), g(d) Kolafa's"};

}  // namespace granular_langevin::core::keys
