#pragma once
// The Magic Formula tire model, steady state, from .tir property files:
//   [P] H. B. Pacejka, "Tire and Vehicle Dynamics", 3rd ed., Butterworth-Heinemann 2012,
//       ch. 4.3.2, eqs. (4.E1)-(4.E78) (MF 6.1 with the MF 5.2 / PAC2002 forms it extends);
//   [B] I. J. M. Besselink, A. J. C. Schmeitz, H. B. Pacejka, "An improved Magic Formula/
//       Swift tyre model that can handle inflation pressure changes", Vehicle System
//       Dynamics 48 (S1), 2010 (the MF 6.1 pressure, camber and My terms);
//   [T] TNO MF-Tyre 5.2 equation manual (PAC2002: the Fy camber terms PHY3/PVY3,
//       LGAX/LGAY/LGAZ, the Mx and My forms).
// Two variants, chosen by [MODEL] FITTYP / PROPERTY_FILE_FORMAT:
//   MfVersion::mf52  FITTYP 6 or 21, or PROPERTY_FILE_FORMAT 'PAC2002' / 'MF_52' / 'MF_05'
//   MfVersion::mf61  FITTYP 61 or 62, or 'MF_61' / 'MF_62' (the MF 6.2 extras are ignored).
// Implemented: pure slip Fx0, Fy0, Mz0; combined slip with the weighting functions
// Gx_alpha, Gy_kappa and the kappa-induced side force SVy_kappa; Mz combined (equivalent
// slips, s Fx arm); Mx (MF 6.1 form, reduces to the PAC2002 one); My (PAC2002 form for
// mf52, MF 6.1 form with (Fz/Fz0)^QSY7 (p/p0)^QSY8 for mf61); the scaling factors; the
// effective rolling radius Re (BREFF, DREFF, FREFF); units per [UNITS]; slip clamping to
// the file's ranges. Not implemented: transient behaviour (relaxation lengths PTX/PTY,
// belt dynamics), turn slip (zeta factors = 1), the speed dependence of friction (LMUV),
// the MF 6.2 additions, TYRESIDE mirroring, the vertical model (Fz is an input).
// Sign conventions: TYDEX C-axis as in tire.hpp (the .tir coefficients assume it).
#include <array>
#include <string>
#include <vector>

#include "twin/tire/tir_file.hpp"
#include "twin/tire/tire.hpp"

namespace twin::tire {

// X(section, KEY, default, required, dimension): every coefficient the model reads. A key
// of a read section not listed here is reported in MagicFormula::warnings.
// Dimension: how [UNITS] converts the value to SI (none for the dimensionless MF
// coefficients, which the format defines in SI).
#define TWIN_MF_COEFFICIENTS(X)                                                          \
  X(DIMENSION, UNLOADED_RADIUS, 0.0, true, length)                                       \
  X(DIMENSION, WIDTH, 0.0, false, length)                                                \
  X(DIMENSION, ASPECT_RATIO, 0.0, false, none)                                           \
  X(DIMENSION, RIM_RADIUS, 0.0, false, length)                                           \
  X(DIMENSION, RIM_WIDTH, 0.0, false, length)                                            \
  X(VERTICAL, FNOMIN, 0.0, true, force)                                                  \
  X(VERTICAL, VERTICAL_STIFFNESS, 0.0, false, stiffness)                                 \
  X(VERTICAL, VERTICAL_DAMPING, 0.0, false, damping)                                     \
  X(VERTICAL, BREFF, 0.0, false, none)                                                   \
  X(VERTICAL, DREFF, 0.0, false, none)                                                   \
  X(VERTICAL, FREFF, 0.0, false, none)                                                   \
  X(VERTICAL, NOMPRES, 0.0, false, pressure)                                             \
  X(OPERATING_CONDITIONS, INFLPRES, 0.0, false, pressure)                                \
  X(TIRE_CONDITIONS, IP, 0.0, false, pressure)                                           \
  X(TIRE_CONDITIONS, IP_NOM, 0.0, false, pressure)                                       \
  X(MODEL, LONGVL, 16.7, false, speed)                                                   \
  X(MODEL, VXLOW, 1.0, false, speed)                                                     \
  X(LONG_SLIP_RANGE, KPUMIN, -1.5, false, none)                                          \
  X(LONG_SLIP_RANGE, KPUMAX, 1.5, false, none)                                           \
  X(SLIP_ANGLE_RANGE, ALPMIN, -1.5708, false, angle)                                     \
  X(SLIP_ANGLE_RANGE, ALPMAX, 1.5708, false, angle)                                      \
  X(INCLINATION_ANGLE_RANGE, CAMMIN, -0.26181, false, angle)                             \
  X(INCLINATION_ANGLE_RANGE, CAMMAX, 0.26181, false, angle)                              \
  X(VERTICAL_FORCE_RANGE, FZMIN, 0.0, false, force)                                      \
  X(VERTICAL_FORCE_RANGE, FZMAX, 1e300, false, force)                                    \
  X(SCALING_COEFFICIENTS, LFZO, 1.0, false, none)                                        \
  X(SCALING_COEFFICIENTS, LCX, 1.0, false, none)                                         \
  X(SCALING_COEFFICIENTS, LMUX, 1.0, false, none)                                        \
  X(SCALING_COEFFICIENTS, LEX, 1.0, false, none)                                         \
  X(SCALING_COEFFICIENTS, LKX, 1.0, false, none)                                         \
  X(SCALING_COEFFICIENTS, LHX, 1.0, false, none)                                         \
  X(SCALING_COEFFICIENTS, LVX, 1.0, false, none)                                         \
  X(SCALING_COEFFICIENTS, LGAX, 1.0, false, none)                                        \
  X(SCALING_COEFFICIENTS, LCY, 1.0, false, none)                                         \
  X(SCALING_COEFFICIENTS, LMUY, 1.0, false, none)                                        \
  X(SCALING_COEFFICIENTS, LEY, 1.0, false, none)                                         \
  X(SCALING_COEFFICIENTS, LKY, 1.0, false, none)                                         \
  X(SCALING_COEFFICIENTS, LKYC, 1.0, false, none)                                        \
  X(SCALING_COEFFICIENTS, LKZC, 1.0, false, none)                                        \
  X(SCALING_COEFFICIENTS, LHY, 1.0, false, none)                                         \
  X(SCALING_COEFFICIENTS, LVY, 1.0, false, none)                                         \
  X(SCALING_COEFFICIENTS, LGAY, 1.0, false, none)                                        \
  X(SCALING_COEFFICIENTS, LTR, 1.0, false, none)                                         \
  X(SCALING_COEFFICIENTS, LRES, 1.0, false, none)                                        \
  X(SCALING_COEFFICIENTS, LGAZ, 1.0, false, none)                                        \
  X(SCALING_COEFFICIENTS, LXAL, 1.0, false, none)                                        \
  X(SCALING_COEFFICIENTS, LYKA, 1.0, false, none)                                        \
  X(SCALING_COEFFICIENTS, LVYKA, 1.0, false, none)                                       \
  X(SCALING_COEFFICIENTS, LS, 1.0, false, none)                                          \
  X(SCALING_COEFFICIENTS, LMX, 1.0, false, none)                                         \
  X(SCALING_COEFFICIENTS, LVMX, 1.0, false, none)                                        \
  X(SCALING_COEFFICIENTS, LMY, 1.0, false, none)                                         \
  X(LONGITUDINAL_COEFFICIENTS, PCX1, 0.0, true, none)                                    \
  X(LONGITUDINAL_COEFFICIENTS, PDX1, 0.0, true, none)                                    \
  X(LONGITUDINAL_COEFFICIENTS, PDX2, 0.0, true, none)                                    \
  X(LONGITUDINAL_COEFFICIENTS, PDX3, 0.0, false, none)                                   \
  X(LONGITUDINAL_COEFFICIENTS, PEX1, 0.0, true, none)                                    \
  X(LONGITUDINAL_COEFFICIENTS, PEX2, 0.0, false, none)                                   \
  X(LONGITUDINAL_COEFFICIENTS, PEX3, 0.0, false, none)                                   \
  X(LONGITUDINAL_COEFFICIENTS, PEX4, 0.0, false, none)                                   \
  X(LONGITUDINAL_COEFFICIENTS, PKX1, 0.0, true, none)                                    \
  X(LONGITUDINAL_COEFFICIENTS, PKX2, 0.0, false, none)                                   \
  X(LONGITUDINAL_COEFFICIENTS, PKX3, 0.0, false, none)                                   \
  X(LONGITUDINAL_COEFFICIENTS, PHX1, 0.0, false, none)                                   \
  X(LONGITUDINAL_COEFFICIENTS, PHX2, 0.0, false, none)                                   \
  X(LONGITUDINAL_COEFFICIENTS, PVX1, 0.0, false, none)                                   \
  X(LONGITUDINAL_COEFFICIENTS, PVX2, 0.0, false, none)                                   \
  X(LONGITUDINAL_COEFFICIENTS, PPX1, 0.0, false, none)                                   \
  X(LONGITUDINAL_COEFFICIENTS, PPX2, 0.0, false, none)                                   \
  X(LONGITUDINAL_COEFFICIENTS, PPX3, 0.0, false, none)                                   \
  X(LONGITUDINAL_COEFFICIENTS, PPX4, 0.0, false, none)                                   \
  X(LONGITUDINAL_COEFFICIENTS, RBX1, 0.0, false, none)                                   \
  X(LONGITUDINAL_COEFFICIENTS, RBX2, 0.0, false, none)                                   \
  X(LONGITUDINAL_COEFFICIENTS, RBX3, 0.0, false, none)                                   \
  X(LONGITUDINAL_COEFFICIENTS, RCX1, 1.0, false, none)                                   \
  X(LONGITUDINAL_COEFFICIENTS, REX1, 0.0, false, none)                                   \
  X(LONGITUDINAL_COEFFICIENTS, REX2, 0.0, false, none)                                   \
  X(LONGITUDINAL_COEFFICIENTS, RHX1, 0.0, false, none)                                   \
  X(OVERTURNING_COEFFICIENTS, QSX1, 0.0, false, none)                                    \
  X(OVERTURNING_COEFFICIENTS, QSX2, 0.0, false, none)                                    \
  X(OVERTURNING_COEFFICIENTS, QSX3, 0.0, false, none)                                    \
  X(OVERTURNING_COEFFICIENTS, QSX4, 0.0, false, none)                                    \
  X(OVERTURNING_COEFFICIENTS, QSX5, 0.0, false, none)                                    \
  X(OVERTURNING_COEFFICIENTS, QSX6, 0.0, false, none)                                    \
  X(OVERTURNING_COEFFICIENTS, QSX7, 0.0, false, none)                                    \
  X(OVERTURNING_COEFFICIENTS, QSX8, 0.0, false, none)                                    \
  X(OVERTURNING_COEFFICIENTS, QSX9, 0.0, false, none)                                    \
  X(OVERTURNING_COEFFICIENTS, QSX10, 0.0, false, none)                                   \
  X(OVERTURNING_COEFFICIENTS, QSX11, 0.0, false, none)                                   \
  X(OVERTURNING_COEFFICIENTS, QPX1, 0.0, false, none)                                    \
  X(LATERAL_COEFFICIENTS, PCY1, 0.0, true, none)                                         \
  X(LATERAL_COEFFICIENTS, PDY1, 0.0, true, none)                                         \
  X(LATERAL_COEFFICIENTS, PDY2, 0.0, true, none)                                         \
  X(LATERAL_COEFFICIENTS, PDY3, 0.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, PEY1, 0.0, true, none)                                         \
  X(LATERAL_COEFFICIENTS, PEY2, 0.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, PEY3, 0.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, PEY4, 0.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, PEY5, 0.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, PKY1, 0.0, true, none)                                         \
  X(LATERAL_COEFFICIENTS, PKY2, 0.0, true, none)                                         \
  X(LATERAL_COEFFICIENTS, PKY3, 0.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, PKY4, 2.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, PKY5, 0.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, PKY6, 0.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, PKY7, 0.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, PHY1, 0.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, PHY2, 0.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, PHY3, 0.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, PVY1, 0.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, PVY2, 0.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, PVY3, 0.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, PVY4, 0.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, PPY1, 0.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, PPY2, 0.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, PPY3, 0.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, PPY4, 0.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, PPY5, 0.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, RBY1, 0.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, RBY2, 0.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, RBY3, 0.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, RBY4, 0.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, RCY1, 1.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, REY1, 0.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, REY2, 0.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, RHY1, 0.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, RHY2, 0.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, RVY1, 0.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, RVY2, 0.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, RVY3, 0.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, RVY4, 0.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, RVY5, 0.0, false, none)                                        \
  X(LATERAL_COEFFICIENTS, RVY6, 0.0, false, none)                                        \
  X(ROLLING_COEFFICIENTS, QSY1, 0.0, false, none)                                        \
  X(ROLLING_COEFFICIENTS, QSY2, 0.0, false, none)                                        \
  X(ROLLING_COEFFICIENTS, QSY3, 0.0, false, none)                                        \
  X(ROLLING_COEFFICIENTS, QSY4, 0.0, false, none)                                        \
  X(ROLLING_COEFFICIENTS, QSY5, 0.0, false, none)                                        \
  X(ROLLING_COEFFICIENTS, QSY6, 0.0, false, none)                                        \
  X(ROLLING_COEFFICIENTS, QSY7, 0.0, false, none)                                        \
  X(ROLLING_COEFFICIENTS, QSY8, 0.0, false, none)                                        \
  X(ALIGNING_COEFFICIENTS, QBZ1, 0.0, true, none)                                        \
  X(ALIGNING_COEFFICIENTS, QBZ2, 0.0, false, none)                                       \
  X(ALIGNING_COEFFICIENTS, QBZ3, 0.0, false, none)                                       \
  X(ALIGNING_COEFFICIENTS, QBZ4, 0.0, false, none)                                       \
  X(ALIGNING_COEFFICIENTS, QBZ5, 0.0, false, none)                                       \
  X(ALIGNING_COEFFICIENTS, QBZ6, 0.0, false, none)                                       \
  X(ALIGNING_COEFFICIENTS, QBZ9, 0.0, false, none)                                       \
  X(ALIGNING_COEFFICIENTS, QBZ10, 0.0, false, none)                                      \
  X(ALIGNING_COEFFICIENTS, QCZ1, 0.0, true, none)                                        \
  X(ALIGNING_COEFFICIENTS, QDZ1, 0.0, true, none)                                        \
  X(ALIGNING_COEFFICIENTS, QDZ2, 0.0, false, none)                                       \
  X(ALIGNING_COEFFICIENTS, QDZ3, 0.0, false, none)                                       \
  X(ALIGNING_COEFFICIENTS, QDZ4, 0.0, false, none)                                       \
  X(ALIGNING_COEFFICIENTS, QDZ6, 0.0, false, none)                                       \
  X(ALIGNING_COEFFICIENTS, QDZ7, 0.0, false, none)                                       \
  X(ALIGNING_COEFFICIENTS, QDZ8, 0.0, false, none)                                       \
  X(ALIGNING_COEFFICIENTS, QDZ9, 0.0, false, none)                                       \
  X(ALIGNING_COEFFICIENTS, QDZ10, 0.0, false, none)                                      \
  X(ALIGNING_COEFFICIENTS, QDZ11, 0.0, false, none)                                      \
  X(ALIGNING_COEFFICIENTS, QEZ1, 0.0, false, none)                                       \
  X(ALIGNING_COEFFICIENTS, QEZ2, 0.0, false, none)                                       \
  X(ALIGNING_COEFFICIENTS, QEZ3, 0.0, false, none)                                       \
  X(ALIGNING_COEFFICIENTS, QEZ4, 0.0, false, none)                                       \
  X(ALIGNING_COEFFICIENTS, QEZ5, 0.0, false, none)                                       \
  X(ALIGNING_COEFFICIENTS, QHZ1, 0.0, false, none)                                       \
  X(ALIGNING_COEFFICIENTS, QHZ2, 0.0, false, none)                                       \
  X(ALIGNING_COEFFICIENTS, QHZ3, 0.0, false, none)                                       \
  X(ALIGNING_COEFFICIENTS, QHZ4, 0.0, false, none)                                       \
  X(ALIGNING_COEFFICIENTS, SSZ1, 0.0, false, none)                                       \
  X(ALIGNING_COEFFICIENTS, SSZ2, 0.0, false, none)                                       \
  X(ALIGNING_COEFFICIENTS, SSZ3, 0.0, false, none)                                       \
  X(ALIGNING_COEFFICIENTS, SSZ4, 0.0, false, none)                                       \
  X(ALIGNING_COEFFICIENTS, PPZ1, 0.0, false, none)                                       \
  X(ALIGNING_COEFFICIENTS, PPZ2, 0.0, false, none)

// Coefficient index: MfCoef::PCX1 ... (the file's own names).
enum MfCoef : int {
#define TWIN_MF_ENUM(sec, key, def, req, dim) key,
  TWIN_MF_COEFFICIENTS(TWIN_MF_ENUM)
#undef TWIN_MF_ENUM
  kMfCoefCount
};

enum class MfVersion { mf52, mf61 };

struct MagicFormula {
  std::string name;  // the file
  MfVersion version = MfVersion::mf52;
  std::array<double, kMfCoefCount> c{};  // SI; by MfCoef
  std::string tyre_side = "LEFT";        // as read; mirroring is not implemented
  // Unsupported keys and sections ("file:line: ..."), and the optional coefficients that
  // took their default because the file lacks them (names only).
  std::vector<std::string> warnings;
  std::vector<std::string> defaulted;

  double operator[](MfCoef k) const { return c[k]; }
};

struct MfOptions {
  bool combined = true;          // false: pure-slip Fx0, Fy0, Mz0 only
  bool clamp_to_ranges = true;   // clamp kappa, alpha, gamma to the file's ranges, Fz <= FZMAX
};

// Name, section and SI conversion of the coefficients.
const char* mf_coef_name(MfCoef k);
const char* mf_coef_section(MfCoef k);

// Builds the model from a parsed file; throws TireFileError naming the missing required
// coefficient (and its section), an unsupported FITTYP or unit (with the line).
MagicFormula make_magic_formula(const TirFile& file);
MagicFormula load_magic_formula(const std::string& path);

// Forces and moments (TireOutput). Slip from kinematics: kappa = -(vx - Re omega) / vd,
// tan(alpha) = vy / vd, vd = max(|vx|, VXLOW); Re from (R0, Cz, BREFF, DREFF, FREFF).
// Partials by forward automatic differentiation (exact up to rounding).
TireOutput mf_forces(const MagicFormula& m, const TireInput& in, const MfOptions& opt = {});

// Pure longitudinal slip at zero slip angle and camber (planar wheels): fx, my, kappa and
// the partials d_dvx.fx, d_domega.fx; the rest of TireOutput zero. The same numbers as
// mf_forces with vy = gamma = 0 and combined = false, for a fraction of its cost.
TireOutput mf_longitudinal(const MagicFormula& m, const TireInput& in, const MfOptions& opt = {});
// Effective rolling radius Re at load fz (MF-Tyre 6.1: R0, Cz, BREFF, DREFF, FREFF), m.
double effective_radius(const MagicFormula& m, double fz);

// Pure-slip intermediate values at one load and camber (for checks and the docs):
// the longitudinal slip stiffness Kx = BxCxDx (4.E15), the cornering stiffness Ky =
// ByCyDy (4.E25), the peaks Dx, Dy, shape Cx, Cy, curvatures Ex, Ey (for positive slip),
// shifts SHx, SVx, SHy, SVy. Friction scaled by mu_scale.
struct MfPureTerms {
  double kx = 0, cx = 0, dx = 0, ex_pos = 0, ex_neg = 0, shx = 0, svx = 0;
  double ky = 0, cy = 0, dy = 0, ey_pos = 0, ey_neg = 0, shy = 0, svy = 0;
  double re = 0;  // m, effective rolling radius
};
MfPureTerms mf_pure_terms(const MagicFormula& m, double fz, double gamma, double mu_scale = 1.0);

}  // namespace twin::tire
