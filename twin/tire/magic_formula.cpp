// Magic Formula: model building from a .tir file, and the force evaluation written over
// a scalar type (double or Dual<3>) for exact partials.
#include "twin/tire/magic_formula.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <set>

#include "twin/tire/dual.hpp"

namespace twin::tire {
namespace {

enum class Dim { none, length, force, angle, speed, stiffness, damping, pressure };

struct CoefInfo {
  const char* section;
  const char* key;
  double fallback;
  bool required;
  Dim dim;
};

const CoefInfo kInfo[kMfCoefCount] = {
#define TWIN_MF_INFO(sec, key, def, req, dim) {#sec, #key, def, req, Dim::dim},
    TWIN_MF_COEFFICIENTS(TWIN_MF_INFO)
#undef TWIN_MF_INFO
};

// Keys of the read sections that are used but are not coefficients.
const std::set<std::string> kOtherKeys = {"PROPERTY_FILE_FORMAT", "FITTYP", "TYRESIDE",
                                          "LENGTH", "FORCE", "ANGLE", "MASS", "TIME",
                                          "PRESSURE", "USE_MODE"};

std::string lower(std::string s) {
  for (char& ch : s) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return s;
}

std::string upper(std::string s) {
  for (char& ch : s) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
  return s;
}

// SI factor of a [UNITS] entry.
double unit_factor(const TirFile& f, const std::string& key, const std::map<std::string, double>& units,
                   double fallback) {
  const TirEntry* e = f.find("UNITS", key);
  if (!e) return fallback;
  const auto it = units.find(lower(e->text));
  if (it == units.end()) {
    std::string list;
    for (const auto& [n, v] : units) list += (list.empty() ? "" : ", ") + n;
    throw TireFileError(f.path, e->line, key,
                        key + " = '" + e->text + "': unsupported unit (known: " + list + ")");
  }
  return it->second;
}

}  // namespace

const char* mf_coef_name(MfCoef k) { return kInfo[k].key; }
const char* mf_coef_section(MfCoef k) { return kInfo[k].section; }

MagicFormula make_magic_formula(const TirFile& f) {
  MagicFormula m;
  m.name = f.path;
  m.warnings = f.warnings;

  // Units.
  const double L = unit_factor(f, "LENGTH", {{"meter", 1.0}, {"metre", 1.0}, {"m", 1.0},
                                             {"mm", 1e-3}, {"millimeter", 1e-3}, {"cm", 1e-2},
                                             {"centimeter", 1e-2}, {"km", 1e3},
                                             {"inch", 0.0254}, {"in", 0.0254},
                                             {"foot", 0.3048}, {"ft", 0.3048}}, 1.0);
  const double F = unit_factor(f, "FORCE", {{"newton", 1.0}, {"n", 1.0}, {"kn", 1e3},
                                            {"kilonewton", 1e3}, {"lbf", 4.4482216152605},
                                            {"pound_force", 4.4482216152605},
                                            {"kgf", 9.80665}}, 1.0);
  const double A = unit_factor(f, "ANGLE", {{"radian", 1.0}, {"rad", 1.0},
                                            {"degree", M_PI / 180.0}, {"deg", M_PI / 180.0}}, 1.0);
  const double T = unit_factor(f, "TIME", {{"second", 1.0}, {"sec", 1.0}, {"s", 1.0},
                                           {"millisecond", 1e-3}, {"ms", 1e-3},
                                           {"minute", 60.0}, {"hour", 3600.0}}, 1.0);
  unit_factor(f, "MASS", {{"kg", 1.0}, {"kilogram", 1.0}, {"gram", 1e-3}, {"g", 1e-3},
                          {"pound_mass", 0.45359237}, {"lbm", 0.45359237}, {"tonne", 1e3}}, 1.0);
  const double P = unit_factor(f, "PRESSURE", {{"pascal", 1.0}, {"pa", 1.0}, {"kpa", 1e3},
                                               {"kilopascal", 1e3}, {"mpa", 1e6}, {"bar", 1e5},
                                               {"psi", 6894.757293168}}, F / (L * L));
  auto factor = [&](Dim d) {
    switch (d) {
      case Dim::length: return L;
      case Dim::force: return F;
      case Dim::angle: return A;
      case Dim::speed: return L / T;
      case Dim::stiffness: return F / L;
      case Dim::damping: return F * T / L;
      case Dim::pressure: return P;
      case Dim::none: break;
    }
    return 1.0;
  };

  // Version.
  const TirEntry* fit = f.find("MODEL", "FITTYP");
  const TirEntry* fmt = f.find("MODEL", "PROPERTY_FILE_FORMAT");
  if (fit) {
    if (!fit->is_number) {
      throw TireFileError(f.path, fit->line, "FITTYP", "FITTYP = " + fit->text + ": not a number");
    }
    const int v = static_cast<int>(fit->number);
    if (v == 6 || v == 21) {
      m.version = MfVersion::mf52;
    } else if (v == 61 || v == 62) {
      m.version = MfVersion::mf61;
    } else {
      throw TireFileError(f.path, fit->line, "FITTYP",
                          "FITTYP = " + fit->text + ": unsupported (6, 21: MF 5.2; 61, 62: MF 6.1)");
    }
  } else if (fmt) {
    const std::string v = upper(fmt->text);
    if (v == "PAC2002" || v == "MF_52" || v == "MF_05" || v == "MF52") {
      m.version = MfVersion::mf52;
    } else if (v == "MF_61" || v == "MF_62" || v == "MF61" || v == "MF62") {
      m.version = MfVersion::mf61;
    } else {
      throw TireFileError(f.path, fmt->line, "PROPERTY_FILE_FORMAT",
                          "PROPERTY_FILE_FORMAT = '" + fmt->text +
                              "': unsupported (PAC2002, MF_52, MF_61, MF_62; or give FITTYP)");
    }
  } else {
    const auto s = f.sections.find("MODEL");
    throw TireFileError(f.path, s == f.sections.end() ? 0 : s->second.line, "FITTYP",
                        "[MODEL]: FITTYP or PROPERTY_FILE_FORMAT required");
  }
  if (const TirEntry* side = f.find("MODEL", "TYRESIDE")) m.tyre_side = upper(side->text);

  // Coefficients.
  std::set<std::pair<std::string, std::string>> known;
  for (int k = 0; k < kMfCoefCount; ++k) {
    const CoefInfo& info = kInfo[k];
    known.insert({info.section, info.key});
    const TirEntry* e = f.find(info.section, info.key);
    if (!e) {
      if (info.required) {
        const bool has_section = f.sections.count(info.section) > 0;
        throw TireFileError(
            f.path, 0, info.key,
            std::string("required coefficient ") + info.key + " missing: " +
                (has_section ? std::string("not in [") + info.section + "]"
                             : std::string("no section [") + info.section + "] in the file") +
                " (the file ends at line " + std::to_string(f.lines) + ")");
      }
      m.c[k] = info.fallback;
      m.defaulted.push_back(info.key);
      continue;
    }
    if (!e->is_number) {
      throw TireFileError(f.path, e->line, info.key,
                          std::string(info.key) + " = '" + e->text + "': not a number");
    }
    m.c[k] = e->number * factor(info.dim);
  }
  // MF 6.1 nominal pressure: NOMPRES (6.1) or IP_NOM; the inflation pressure INFLPRES or IP.
  if (m.c[NOMPRES] == 0.0) m.c[NOMPRES] = m.c[IP_NOM];
  if (m.c[INFLPRES] == 0.0) m.c[INFLPRES] = m.c[IP] != 0.0 ? m.c[IP] : m.c[NOMPRES];

  // Everything else in the read sections: reported, not silently dropped.
  for (const auto& [sname, sec] : f.sections) {
    for (const auto& [key, e] : sec.entries) {
      if (known.count({sname, key}) || kOtherKeys.count(key)) continue;
      bool elsewhere = false;
      for (int k = 0; k < kMfCoefCount; ++k) elsewhere |= key == kInfo[k].key;
      m.warnings.push_back(f.path + ":" + std::to_string(e.line) + ": " + key + " in [" +
                           sname + "] " +
                           (elsewhere ? "is read from another section: ignored here"
                                      : "is not supported: ignored"));
    }
  }
  // Checks.
  auto bad = [&](MfCoef k, const std::string& msg) {
    const TirEntry* e = f.find(kInfo[k].section, kInfo[k].key);
    throw TireFileError(f.path, e ? e->line : 0, kInfo[k].key, std::string(kInfo[k].key) + ": " + msg);
  };
  if (!(m.c[FNOMIN] > 0.0)) bad(FNOMIN, "must be > 0");
  if (!(m.c[UNLOADED_RADIUS] > 0.0)) bad(UNLOADED_RADIUS, "must be > 0");
  if (!(m.c[LFZO] > 0.0)) bad(LFZO, "must be > 0");
  if (!(m.c[VXLOW] > 0.0)) bad(VXLOW, "must be > 0");
  if (!(m.c[LONGVL] > 0.0)) bad(LONGVL, "must be > 0");
  if (!(m.c[PKY2] != 0.0)) bad(PKY2, "must not be 0");
  return m;
}

MagicFormula load_magic_formula(const std::string& path) {
  return make_magic_formula(parse_tir(path));
}

namespace {

using detail::Dual;
using detail::sgn;
using detail::value;
using D3 = Dual<3>;
constexpr double kEps = 1e-6;  // epsilon_x, epsilon_y, epsilon_K of [P] (4.E6a)

template <class S>
S mf(const S& B, double C, const S& D, const S& E, const S& x) {
  using std::atan;
  using std::sin;
  using detail::atan;
  using detail::sin;
  const S bx = B * x;
  return D * sin(C * atan(bx - E * (bx - atan(bx))));
}

template <class S>
S mf_cos(const S& B, double C, const S& E, const S& x) {
  using std::atan;
  using std::cos;
  using detail::atan;
  using detail::cos;
  const S bx = B * x;
  return cos(C * atan(bx - E * (bx - atan(bx))));
}

template <class S>
S min1(const S& e) {
  return value(e) > 1.0 ? S(1.0) : e;
}

// The load, pressure, friction and camber terms every part of the model starts from.
struct LoadTerms {
  double fz0, fz0p, dfz, p0, dpi, lmux, lmuy, lmuxp, lmuyp, gs, gx, gy, gz;
};

LoadTerms load_terms(const MagicFormula& m, double fz, double gamma_in, double mu_scale) {
  const auto& c = m.c;
  const bool v61 = m.version == MfVersion::mf61;
  LoadTerms t;
  t.fz0 = c[FNOMIN];
  t.fz0p = t.fz0 * c[LFZO];     // (4.E1)
  t.dfz = (fz - t.fz0p) / t.fz0p;  // (4.E2a)
  t.p0 = c[NOMPRES];
  t.dpi = t.p0 > 0.0 ? (c[INFLPRES] - t.p0) / t.p0 : 0.0;  // (4.E2b)
  t.lmux = c[LMUX] * mu_scale;  // lambda*_mu (4.E7)
  t.lmuy = c[LMUY] * mu_scale;
  // lambda'_mu = A lambda* / (1 + (A - 1) lambda*), A = 10 (4.E8) [MF 6.1]; MF 5.2 uses
  // lambda_mu itself.
  t.lmuxp = v61 ? 10.0 * t.lmux / (1.0 + 9.0 * t.lmux) : t.lmux;
  t.lmuyp = v61 ? 10.0 * t.lmuy / (1.0 + 9.0 * t.lmuy) : t.lmuy;
  t.gs = v61 ? std::sin(gamma_in) : gamma_in;  // gamma* (4.E4)
  t.gx = v61 ? t.gs : gamma_in * c[LGAX];
  t.gy = v61 ? t.gs : gamma_in * c[LGAY];
  t.gz = v61 ? t.gs : gamma_in * c[LGAZ];
  return t;
}

template <class S>
struct PureLongitudinal {
  S fx0;
  double kxk, cx, dx, ex0, shx, svx;
};

// Pure longitudinal slip (4.E9)-(4.E18).
template <class S>
PureLongitudinal<S> pure_longitudinal(const MagicFormula& m, double fz, const LoadTerms& L, const S& kappa) {
  const auto& c = m.c;
  const double dfz = L.dfz, dpi = L.dpi;
  PureLongitudinal<S> p;
  p.shx = (c[PHX1] + c[PHX2] * dfz) * c[LHX];
  const S kx = kappa + p.shx;
  p.cx = c[PCX1] * c[LCX];
  const double mux = (c[PDX1] + c[PDX2] * dfz) * (1.0 + c[PPX3] * dpi + c[PPX4] * dpi * dpi) *
                     (1.0 - c[PDX3] * L.gx * L.gx) * L.lmux;
  p.dx = mux * fz;
  p.ex0 = (c[PEX1] + c[PEX2] * dfz + c[PEX3] * dfz * dfz) * c[LEX];
  const S ex = min1(S(p.ex0 * (1.0 - c[PEX4] * sgn(kx))));
  p.kxk = fz * (c[PKX1] + c[PKX2] * dfz) * std::exp(c[PKX3] * dfz) *
          (1.0 + c[PPX1] * dpi + c[PPX2] * dpi * dpi) * c[LKX];
  const double bx = p.kxk / (p.cx * p.dx + kEps);
  p.svx = fz * (c[PVX1] + c[PVX2] * dfz) * c[LVX] * L.lmuxp;
  p.fx0 = mf(S(bx), p.cx, S(p.dx), ex, kx) + p.svx;
  return p;
}

// Rolling resistance moment My (4.E69 / MF 6.1 [B]), with fx the longitudinal force.
template <class S>
S rolling_resistance(const MagicFormula& m, double fz, const LoadTerms& L, const S& fx, const S& vx, double gamma_in) {
  using std::abs;
  using std::tanh;
  using detail::abs;
  using detail::tanh;
  const auto& c = m.c;
  const double fz0 = L.fz0, p0 = L.p0, r0 = c[UNLOADED_RADIUS];
  const S vr = vx / c[LONGVL];
  const S poly = c[QSY1] + c[QSY2] * fx / fz0 + c[QSY3] * abs(vr) + c[QSY4] * vr * vr * vr * vr;
  const S sign = tanh(10.0 * vx / c[VXLOW]);  // smooth sgn(Vx), width VXLOW / 10
  if (m.version == MfVersion::mf61) {
    const double pr = p0 > 0.0 && c[INFLPRES] > 0.0 ? std::pow(c[INFLPRES] / p0, c[QSY8]) : 1.0;
    return -r0 * fz0 * c[LMY] * (poly + (c[QSY5] + c[QSY6] * fz / fz0) * gamma_in * gamma_in) *
           std::pow(fz / fz0, c[QSY7]) * pr * sign;
  }
  return -r0 * fz * c[LMY] * poly * sign;
}

// Everything of one evaluation, over scalar S.
template <class S>
struct Eval {
  S fx, fy, mz, mx, my;
  // pure-slip terms (values) for mf_pure_terms
  double kx, cx, dx, ex_pos, ex_neg, shx, svx, ky, cy, dy, ey_pos, ey_neg, shy, svy;
};

// kappa, tan(alpha) (alpha* of [P]), gamma, vx (for My), all of type S.
template <class S>
Eval<S> evaluate(const MagicFormula& m, double fz, const S& kappa, const S& alpha_star,
                 const S& cos_alpha, double gamma_in, const S& vx, double mu_scale,
                 bool combined) {
  using std::abs;
  using std::atan;
  using std::cos;
  using std::exp;
  using std::pow;
  using std::sqrt;
  using detail::abs;
  using detail::atan;
  using detail::cos;
  using detail::exp;
  using detail::pow;
  using detail::sqrt;
  using std::tanh;
  using detail::tanh;
  using std::sin;
  using detail::sin;
  const auto& c = m.c;
  const bool v61 = m.version == MfVersion::mf61;
  Eval<S> r;

  const LoadTerms L = load_terms(m, fz, gamma_in, mu_scale);
  const double fz0 = L.fz0, fz0p = L.fz0p, dfz = L.dfz, dpi = L.dpi, r0 = c[UNLOADED_RADIUS];
  const double lmuy = L.lmuy, lmuyp = L.lmuyp, gs = L.gs, gy = L.gy, gz = L.gz;

  // --- pure longitudinal slip (4.E9)-(4.E18) ---
  const PureLongitudinal<S> px = pure_longitudinal(m, fz, L, kappa);
  const S fx0 = px.fx0;
  const double kxk = px.kxk;
  r.kx = px.kxk;
  r.cx = px.cx;
  r.dx = px.dx;
  r.ex_pos = std::min(1.0, px.ex0 * (1.0 - c[PEX4]));
  r.ex_neg = std::min(1.0, px.ex0 * (1.0 + c[PEX4]));
  r.shx = px.shx;
  r.svx = px.svx;

  // --- pure lateral slip (4.E19)-(4.E30) ---
  double ky, shy, svy, muy;
  if (v61) {
    ky = c[PKY1] * fz0p * (1.0 + c[PPY1] * dpi) * (1.0 - c[PKY3] * std::abs(gs)) *
         std::sin(c[PKY4] * std::atan((fz / fz0p) /
                                      ((c[PKY2] + c[PKY5] * gs * gs) * (1.0 + c[PPY2] * dpi)))) *
         c[LKY];
    const double svyg = fz * (c[PVY3] + c[PVY4] * dfz) * gs * c[LKYC] * lmuyp;
    const double kyg0 = fz * (c[PKY6] + c[PKY7] * dfz) * (1.0 + c[PPY5] * dpi) * c[LKYC];
    shy = (c[PHY1] + c[PHY2] * dfz) * c[LHY] + (kyg0 * gs - svyg) / (ky + kEps);
    svy = fz * (c[PVY1] + c[PVY2] * dfz) * c[LVY] * lmuyp + svyg;
    muy = (c[PDY1] + c[PDY2] * dfz) * (1.0 + c[PPY3] * dpi + c[PPY4] * dpi * dpi) *
          (1.0 - c[PDY3] * gs * gs) * lmuy;
  } else {
    ky = c[PKY1] * fz0p * std::sin(2.0 * std::atan(fz / (c[PKY2] * fz0p))) *
         (1.0 - c[PKY3] * std::abs(gy)) * c[LKY];
    shy = (c[PHY1] + c[PHY2] * dfz) * c[LHY] + c[PHY3] * gy;
    svy = fz * ((c[PVY1] + c[PVY2] * dfz) * c[LVY] + (c[PVY3] + c[PVY4] * dfz) * gy) * lmuyp;
    muy = (c[PDY1] + c[PDY2] * dfz) * (1.0 - c[PDY3] * gy * gy) * lmuy;
  }
  const S ay = alpha_star + shy;
  const double cy = c[PCY1] * c[LCY];
  const double dy = muy * fz;
  const double ey0 = (c[PEY1] + c[PEY2] * dfz) * c[LEY];
  const double ey_g = v61 ? (1.0 + c[PEY5] * gs * gs) : 1.0;
  const S ey = min1(S(ey0 * (ey_g - (c[PEY3] + c[PEY4] * gy) * sgn(ay))));
  const double by = ky / (cy * dy + kEps);
  const S fy0 = mf(S(by), cy, S(dy), ey, ay) + svy;
  r.ky = ky;
  r.cy = cy;
  r.dy = dy;
  r.ey_pos = std::min(1.0, ey0 * (ey_g - (c[PEY3] + c[PEY4] * gy)));
  r.ey_neg = std::min(1.0, ey0 * (ey_g + (c[PEY3] + c[PEY4] * gy)));
  r.shy = shy;
  r.svy = svy;

  // --- combined slip (4.E50)-(4.E67) ---
  S fx = fx0, fy = fy0, svyk = S(0.0);
  if (combined) {
    const S bxa = (c[RBX1] + c[RBX3] * gs * gs) * cos(atan(c[RBX2] * kappa)) * c[LXAL];
    const double cxa = c[RCX1];
    const double exa = std::min(1.0, c[REX1] + c[REX2] * dfz);
    const double shxa = c[RHX1];
    const S as = alpha_star + shxa;
    const S gxa = mf_cos(bxa, cxa, S(exa), as) / mf_cos(bxa, cxa, S(exa), S(shxa));
    fx = gxa * fx0;

    const S dvyk = muy * fz * (c[RVY1] + c[RVY2] * dfz + c[RVY3] * gs) *
                   cos(atan(c[RVY4] * alpha_star));
    svyk = dvyk * sin(c[RVY5] * atan(c[RVY6] * kappa)) * c[LVYKA];
    const S byk = (c[RBY1] + c[RBY4] * gs * gs) * cos(atan(c[RBY2] * (alpha_star - c[RBY3]))) *
                  c[LYKA];
    const double cyk = c[RCY1];
    const double eyk = std::min(1.0, c[REY1] + c[REY2] * dfz);
    const double shyk = c[RHY1] + c[RHY2] * dfz;
    const S ks = kappa + shyk;
    const S gyk = mf_cos(byk, cyk, S(eyk), ks) / mf_cos(byk, cyk, S(eyk), S(shyk));
    fy = gyk * fy0 + svyk;
  }

  // --- aligning moment (4.E31)-(4.E49), combined (4.E71)-(4.E78) ---
  const double sht = c[QHZ1] + c[QHZ2] * dfz + (c[QHZ3] + c[QHZ4] * dfz) * gz;
  const S at = alpha_star + sht;
  const double kyp = ky + (ky >= 0.0 ? kEps : -kEps);
  const double shf = shy + svy / kyp;
  const S ar = alpha_star + shf;
  const double bt_g = v61 ? (1.0 + c[QBZ5] * std::abs(gz) + c[QBZ6] * gz * gz)
                          : (1.0 + c[QBZ4] * gz + c[QBZ5] * std::abs(gz));
  const double bt = (c[QBZ1] + c[QBZ2] * dfz + c[QBZ3] * dfz * dfz) * bt_g * c[LKY] / lmuy;
  const double ct = c[QCZ1];
  const double dt_g = v61 ? (1.0 + c[QDZ3] * std::abs(gz) + c[QDZ4] * gz * gz)
                          : (1.0 + c[QDZ3] * gz + c[QDZ4] * gz * gz);
  const double dt = fz * (r0 / fz0p) * (c[QDZ1] + c[QDZ2] * dfz) * (1.0 - c[PPZ1] * dpi) *
                    dt_g * c[LTR];
  const double br = c[QBZ9] * c[LKY] / lmuy + c[QBZ10] * by * cy;
  double dr;
  if (v61) {
    dr = fz * r0 *
         ((c[QDZ6] + c[QDZ7] * dfz) * c[LRES] +
          ((c[QDZ8] + c[QDZ9] * dfz) * (1.0 + c[PPZ2] * dpi) +
           (c[QDZ10] + c[QDZ11] * dfz) * std::abs(gz)) * gz * c[LKZC]) * lmuy;
  } else {
    dr = fz * r0 * ((c[QDZ6] + c[QDZ7] * dfz) * c[LRES] + (c[QDZ8] + c[QDZ9] * dfz) * gz) * lmuy;
  }
  // Equivalent slips: with kappa, (Kx / Ky) kappa adds to the trail and residual slips.
  S at_eq = at, ar_eq = ar;
  if (combined) {
    const double q = kxk / kyp;
    const S k2 = q * q * kappa * kappa;
    if (value(k2) > 0.0) {
      at_eq = sqrt(at * at + k2) * (sgn(at) >= 0.0 ? 1.0 : -1.0);
      ar_eq = sqrt(ar * ar + k2) * (sgn(ar) >= 0.0 ? 1.0 : -1.0);
    }
  }
  const S et = min1((c[QEZ1] + c[QEZ2] * dfz + c[QEZ3] * dfz * dfz) *
                    (1.0 + (c[QEZ4] + c[QEZ5] * gz) * (2.0 / M_PI) * atan(bt * ct * at_eq)));
  const S trail = dt * mf_cos(S(bt), ct, et, at_eq) * cos_alpha;
  const S mzr = dr * cos(atan(br * ar_eq)) * cos_alpha;
  if (combined) {
    const S s_arm = r0 * (c[SSZ1] + c[SSZ2] * (fy / fz0p) + (c[SSZ3] + c[SSZ4] * dfz) * gz) * c[LS];
    r.mz = -trail * (fy - svyk) + mzr + s_arm * fx;
  } else {
    r.mz = -trail * fy0 + mzr;
  }
  r.fx = fx;
  r.fy = fy;

  // --- overturning moment (MF 6.1 form [B]; with QSX4.. = 0 the PAC2002 one) ---
  r.mx = r0 * fz * c[LMX] *
         (c[QSX1] * c[LVMX] - c[QSX2] * gamma_in * (1.0 + c[QPX1] * dpi) + c[QSX3] * fy / fz0 +
          c[QSX4] * std::cos(c[QSX5] * std::atan(std::pow(c[QSX6] * fz / fz0, 2))) *
              sin(c[QSX7] * gamma_in + c[QSX8] * atan(c[QSX9] * fy / fz0)) +
          c[QSX10] * std::atan(c[QSX11] * fz / fz0) * gamma_in);

  r.my = rolling_resistance(m, fz, L, fx, vx, gamma_in);
  return r;
}

}  // namespace

// Effective rolling radius (MF-Tyre 6.1, [B]): Re = R0 - Fz0/Cz (D atan(B rho) + F rho),
// rho = Fz / Fz0 (linear vertical stiffness); Re = R0 without a vertical stiffness.
double effective_radius(const MagicFormula& m, double fz) {
  const auto& c = m.c;
  const double fz0 = c[FNOMIN];
  const double rho = fz / fz0;
  return c[VERTICAL_STIFFNESS] > 0.0
             ? c[UNLOADED_RADIUS] - fz0 / c[VERTICAL_STIFFNESS] * (c[DREFF] * std::atan(c[BREFF] * rho) + c[FREFF] * rho)
             : c[UNLOADED_RADIUS];
}

TireOutput mf_longitudinal(const MagicFormula& m, const TireInput& in, const MfOptions& opt) {
  using D2 = detail::Dual<2>;
  TireOutput o;
  double fz = in.fz;
  if (!(fz > 0.0)) return o;
  const auto& c = m.c;
  if (opt.clamp_to_ranges) fz = std::min(fz, c[FZMAX]);
  const double re = effective_radius(m, fz);
  const D2 vx = D2::seed(in.vx, 0), omega = D2::seed(in.omega, 1);
  const D2 vd = std::abs(in.vx) > c[VXLOW] ? detail::abs(vx) : D2(c[VXLOW]);
  D2 kappa = -(vx - re * omega) / vd;
  if (opt.clamp_to_ranges) {
    if (kappa.v < c[KPUMIN]) kappa = D2(c[KPUMIN]);
    if (kappa.v > c[KPUMAX]) kappa = D2(c[KPUMAX]);
  }
  const LoadTerms L = load_terms(m, fz, 0.0, in.mu_scale);
  const D2 fx = pure_longitudinal(m, fz, L, kappa).fx0;
  o.fx = fx.v;
  o.my = rolling_resistance(m, fz, L, fx, vx, 0.0).v;
  o.kappa = kappa.v;
  o.d_dvx.fx = fx.d[0];
  o.d_domega.fx = fx.d[1];
  return o;
}

TireOutput mf_forces(const MagicFormula& m, const TireInput& in, const MfOptions& opt) {
  TireOutput o;
  double fz = in.fz;
  if (!(fz > 0.0)) return o;
  const auto& c = m.c;
  if (opt.clamp_to_ranges) fz = std::min(fz, c[FZMAX]);
  double gamma = in.gamma;
  if (opt.clamp_to_ranges) gamma = std::clamp(gamma, c[CAMMIN], c[CAMMAX]);
  const double re = effective_radius(m, fz);
  D3 kappa, alpha, vx;
  if (in.slip_given) {
    kappa = D3::seed(in.kappa, 0);
    alpha = D3::seed(in.alpha, 1);
    vx = D3(in.vx);
  } else {
    vx = D3::seed(in.vx, 0);
    const D3 vy = D3::seed(in.vy, 1), omega = D3::seed(in.omega, 2);
    const D3 vd = std::abs(in.vx) > c[VXLOW] ? detail::abs(vx) : D3(c[VXLOW]);
    kappa = -(vx - re * omega) / vd;
    alpha = detail::atan(vy / vd);
  }
  if (opt.clamp_to_ranges) {
    if (kappa.v < c[KPUMIN]) kappa = D3(c[KPUMIN]);
    if (kappa.v > c[KPUMAX]) kappa = D3(c[KPUMAX]);
    if (alpha.v < c[ALPMIN]) alpha = D3(c[ALPMIN]);
    if (alpha.v > c[ALPMAX]) alpha = D3(c[ALPMAX]);
  }
  const D3 alpha_star = detail::tan(alpha);  // (4.E3), Vcx > 0
  const D3 cos_alpha = detail::cos(alpha);
  const Eval<D3> e = evaluate(m, fz, kappa, alpha_star, cos_alpha, gamma, vx, in.mu_scale,
                              opt.combined);
  o.fx = e.fx.v;
  o.fy = e.fy.v;
  o.mz = e.mz.v;
  o.mx = e.mx.v;
  o.my = e.my.v;
  o.kappa = kappa.v;
  o.alpha = alpha.v;
  auto fill = [&](TirePartials& p, int i) {
    p.fx = e.fx.d[i];
    p.fy = e.fy.d[i];
    p.mz = e.mz.d[i];
  };
  if (in.slip_given) {
    fill(o.d_dkappa, 0);
    fill(o.d_dalpha, 1);
  } else {
    fill(o.d_dvx, 0);
    fill(o.d_dvy, 1);
    fill(o.d_domega, 2);
  }
  return o;
}

MfPureTerms mf_pure_terms(const MagicFormula& m, double fz, double gamma, double mu_scale) {
  MfPureTerms t;
  const Eval<double> p = evaluate<double>(m, fz, 1e-3, 1e-3, 1.0, gamma, 10.0, mu_scale, false);
  t.kx = p.kx;
  t.cx = p.cx;
  t.dx = p.dx;
  t.ex_pos = p.ex_pos;
  t.ex_neg = p.ex_neg;
  t.shx = p.shx;
  t.svx = p.svx;
  t.ky = p.ky;
  t.cy = p.cy;
  t.dy = p.dy;
  t.ey_pos = p.ey_pos;
  t.ey_neg = p.ey_neg;
  t.shy = p.shy;
  t.svy = p.svy;
  const double fz0 = m.c[FNOMIN];
  t.re = m.c[VERTICAL_STIFFNESS] > 0.0
             ? m.c[UNLOADED_RADIUS] - fz0 / m.c[VERTICAL_STIFFNESS] *
                                          (m.c[DREFF] * std::atan(m.c[BREFF] * fz / fz0) +
                                           m.c[FREFF] * fz / fz0)
             : m.c[UNLOADED_RADIUS];
  return t;
}

}  // namespace twin::tire
