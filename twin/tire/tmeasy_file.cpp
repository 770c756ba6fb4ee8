// TMeasy parameter files (YAML). Every value is checked here, with the node marks at
// hand, so an error names the file, the line and the key.
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "twin/tire/tmeasy.hpp"

namespace twin::tire {
namespace {

class Reader {
 public:
  explicit Reader(std::string file) : file_(std::move(file)) {}

  int line(const YAML::Node& n) const { return n.Mark().is_null() ? 0 : n.Mark().line + 1; }
  [[noreturn]] void fail(const YAML::Node& n, const std::string& field,
                         const std::string& msg) const {
    throw TireFileError(file_, line(n), field, field + ": " + msg);
  }

  // The map `n` (named `what`) may hold only `allowed` keys.
  void only(const YAML::Node& n, const std::string& what, const std::set<std::string>& allowed) {
    if (!n.IsMap()) fail(n, what, "expected a map");
    for (auto it = n.begin(); it != n.end(); ++it) {
      const std::string k = it->first.as<std::string>();
      if (!allowed.count(k)) {
        std::string list;
        for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        fail(it->first, what + "." + k, "unknown key (expected one of: " + list + ")");
      }
    }
  }

  YAML::Node need(const YAML::Node& map, const std::string& what, const std::string& key) {
    const YAML::Node v = map[key];
    if (!v) fail(map, what + "." + key, "missing");
    return v;
  }

  double number(const YAML::Node& v, const std::string& field) {
    if (!v.IsScalar()) fail(v, field, "expected a number");
    double x = 0.0;
    try {
      x = v.as<double>();
    } catch (const YAML::Exception&) {
      fail(v, field, "'" + v.Scalar() + "' is not a number");
    }
    if (!std::isfinite(x)) fail(v, field, "not finite");
    return x;
  }

  double positive(const YAML::Node& map, const std::string& what, const std::string& key) {
    const YAML::Node v = need(map, what, key);
    const double x = number(v, what + "." + key);
    if (!(x > 0.0)) fail(v, what + "." + key, "must be > 0 (got " + v.Scalar() + ")");
    return x;
  }

  double nonnegative(const YAML::Node& map, const std::string& what, const std::string& key,
                     double fallback) {
    const YAML::Node v = map[key];
    if (!v) return fallback;
    const double x = number(v, what + "." + key);
    if (x < 0.0) fail(v, what + "." + key, "must be >= 0 (got " + v.Scalar() + ")");
    return x;
  }

  // [value at FzN, value at 2 FzN]
  std::array<double, 2> pair(const YAML::Node& map, const std::string& what,
                             const std::string& key, bool allow_negative = false) {
    const YAML::Node v = need(map, what, key);
    const std::string f = what + "." + key;
    if (!v.IsSequence() || v.size() != 2) {
      fail(v, f, "expected [value at FzN, value at 2 FzN]");
    }
    std::array<double, 2> r{number(v[0], f + "[0]"), number(v[1], f + "[1]")};
    for (int i = 0; i < 2; ++i) {
      if (!allow_negative && !(r[i] > 0.0)) fail(v[i], f + "[" + std::to_string(i) + "]", "must be > 0");
    }
    return r;
  }

  TmeasyCurve curve(const YAML::Node& n, const std::string& what) {
    only(n, what, {"df0", "s_max", "f_max", "s_slide", "f_slide"});
    TmeasyCurve c;
    c.df0 = pair(n, what, "df0");
    c.s_max = pair(n, what, "s_max");
    c.f_max = pair(n, what, "f_max");
    c.s_slide = pair(n, what, "s_slide");
    c.f_slide = pair(n, what, "f_slide");
    for (int i = 0; i < 2; ++i) {
      const std::string at = std::string("[").append(std::to_string(i)).append("]");
      if (!(c.s_slide[i] > c.s_max[i])) {
        fail(n["s_slide"][i], what + ".s_slide" + at, "s_slide: must be > s_max");
      }
      if (c.df0[i] < 2.0 * c.f_max[i] / c.s_max[i]) {
        fail(n["df0"][i], what + ".df0" + at,
             "must be >= 2 f_max / s_max (= " + std::to_string(2.0 * c.f_max[i] / c.s_max[i]) +
                 "), else the curve overshoots f_max below s_max");
      }
    }
    return c;
  }

  const std::string& file() const { return file_; }

 private:
  std::string file_;
};

}  // namespace

void validate(const TmeasyModel& m) {
  auto bad = [&](const std::string& field, const std::string& msg) {
    throw TireFileError(m.name, 0, field, field + ": " + msg);
  };
  if (!(m.fz_nominal > 0.0)) bad("fz_nominal", "must be > 0");
  if (!(m.unloaded_radius > 0.0)) bad("unloaded_radius", "must be > 0");
  if (!(m.vertical_stiffness > 0.0)) bad("vertical_stiffness", "must be > 0");
  const std::pair<const TmeasyCurve*, const char*> curves[] = {{&m.longitudinal, "longitudinal"},
                                                               {&m.lateral, "lateral"}};
  for (const auto& [c, name] : curves) {
    for (int i = 0; i < 2; ++i) {
      const std::string at = std::string(name) + " (at " + (i == 0 ? "FzN" : "2 FzN") + ")";
      if (!(c->df0[i] > 0.0 && c->s_max[i] > 0.0 && c->f_max[i] > 0.0 && c->s_slide[i] > 0.0 &&
            c->f_slide[i] > 0.0)) {
        bad(at, "all characteristic values must be > 0");
      }
      if (!(c->s_slide[i] > c->s_max[i])) bad(at + ".s_slide", "must be > s_max");
      if (c->df0[i] < 2.0 * c->f_max[i] / c->s_max[i]) {
        bad(at + ".df0", "must be >= 2 f_max / s_max (= " +
                             std::to_string(2.0 * c->f_max[i] / c->s_max[i]) +
                             "), else the curve overshoots f_max below s_max");
      }
    }
  }
  for (int i = 0; i < 2; ++i) {
    if (!(m.trail_sye[i] > m.trail_sy0[i])) bad("trail.sye", "must be > trail.sy0");
  }
  if (m.cx <= 0.0 || m.cy <= 0.0) bad("deflection", "cx, cy must be > 0");
  if (m.dx < 0.0 || m.dy < 0.0) bad("deflection", "dx, dy must be >= 0");
  if (!(m.v_normalizing > 0.0)) bad("v_normalizing", "must be > 0");
}

TmeasyModel parse_tmeasy(const std::string& yaml_text, const std::string& name) {
  Reader r(name);
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::ParserException& e) {
    throw TireFileError(name, e.mark.line + 1, "", std::string("YAML syntax: ") + e.msg);
  }
  if (!root.IsMap() || !root["tmeasy"]) {
    throw TireFileError(name, 1, "tmeasy", "tmeasy: missing (the file holds one map 'tmeasy:')");
  }
  const YAML::Node t = root["tmeasy"];
  r.only(t, "tmeasy",
         {"description", "fz_nominal", "unloaded_radius", "vertical_stiffness", "longitudinal",
          "lateral", "trail", "rolling_resistance", "deflection", "v_normalizing", "v_standstill"});
  TmeasyModel m;
  m.name = name;
  m.fz_nominal = r.positive(t, "tmeasy", "fz_nominal");
  m.unloaded_radius = r.positive(t, "tmeasy", "unloaded_radius");
  m.vertical_stiffness = r.positive(t, "tmeasy", "vertical_stiffness");
  m.longitudinal = r.curve(r.need(t, "tmeasy", "longitudinal"), "tmeasy.longitudinal");
  m.lateral = r.curve(r.need(t, "tmeasy", "lateral"), "tmeasy.lateral");
  const YAML::Node tr = r.need(t, "tmeasy", "trail");
  r.only(tr, "tmeasy.trail", {"n0", "sy0", "sye"});
  m.trail_n0 = r.pair(tr, "tmeasy.trail", "n0");
  m.trail_sy0 = r.pair(tr, "tmeasy.trail", "sy0");
  m.trail_sye = r.pair(tr, "tmeasy.trail", "sye");
  m.rolling_resistance = r.pair(t, "tmeasy", "rolling_resistance", true);
  const YAML::Node d = r.need(t, "tmeasy", "deflection");
  r.only(d, "tmeasy.deflection", {"cx", "dx", "cy", "dy"});
  m.cx = r.positive(d, "tmeasy.deflection", "cx");
  m.cy = r.positive(d, "tmeasy.deflection", "cy");
  m.dx = r.nonnegative(d, "tmeasy.deflection", "dx", 0.0);
  m.dy = r.nonnegative(d, "tmeasy.deflection", "dy", 0.0);
  m.v_normalizing = t["v_normalizing"] ? r.positive(t, "tmeasy", "v_normalizing") : 0.01;
  m.v_standstill = r.nonnegative(t, "tmeasy", "v_standstill", 0.1);
  // Range checks, reported against the line of the block they concern.
  try {
    validate(m);
  } catch (const TireFileError& e) {
    const std::string top = e.field().substr(0, e.field().find_first_of(" .["));
    const YAML::Node at = t[top];
    throw TireFileError(name, at ? r.line(at) : r.line(t), e.field(),
                        e.message());
  }
  return m;
}

TmeasyModel load_tmeasy(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw TireFileError(path, 0, "", "cannot open the file");
  std::stringstream ss;
  ss << f.rdbuf();
  return parse_tmeasy(ss.str(), path);
}

}  // namespace twin::tire
