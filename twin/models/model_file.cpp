// The model file compiler: YAML (docs/model-format.md) -> ModelBuilder -> Model. Every
// check that needs the file's line is done here, with the YAML node marks at hand; the
// builder's own errors are prefixed with the line of the entry that caused them.
#include "twin/models/model_file.hpp"

#include <yaml-cpp/yaml.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <numbers>
#include <optional>
#include <set>
#include <sstream>
#include <string_view>
#include <vector>

#include "twin/mbs/forces.hpp"
#include "twin/mbs/model_builder.hpp"
#include "twin/models/drivetrain.hpp"
#include "twin/models/powertrain.hpp"
#include "twin/models/wheel.hpp"
#include "twin/road/crg.hpp"
#include "twin/road/flat.hpp"
#include "twin/road/iso8608.hpp"
#include "twin/road/mesh.hpp"
#include "twin/road/profile.hpp"

namespace twin::models {

using twin::mbs::BushingSpec;
using twin::mbs::CoordId;
using twin::mbs::FrictionSpec;
using twin::mbs::HardStopSpec;
using twin::mbs::Mat3;
using twin::mbs::Model;
using twin::mbs::ModelBuilder;
using twin::mbs::ModelError;
using twin::mbs::PointId;
using twin::mbs::SpringDamperSpec;
using twin::mbs::Table;
using twin::mbs::TimeFunction;
using twin::mbs::Vec3;
using twin::mbs::VecExpr;
using twin::mbs::VectorId;

// ---- numbers: decimal literals and small arithmetic expressions ------------------------
namespace {

class ExprParser {
  struct Error {
    std::string why;
  };

 public:
  explicit ExprParser(std::string_view s) : s_(s) {}

  bool run(double& value, std::string& error) {
    try {
      const double v = expr();
      skip();
      if (i_ != s_.size()) fail("unexpected '" + std::string(s_.substr(i_, 1)) + "'");
      if (!std::isfinite(v)) fail("the value is not finite");
      value = v;
      return true;
    } catch (const Error& e) {
      error = e.why;
      return false;
    }
  }

 private:
  [[noreturn]] void fail(const std::string& why) const { throw Error{why}; }
  void skip() {
    while (i_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[i_]))) ++i_;
  }
  bool eat(char c) {
    skip();
    if (i_ < s_.size() && s_[i_] == c) {
      ++i_;
      return true;
    }
    return false;
  }
  double expr() {
    double v = term();
    for (;;) {
      if (eat('+')) v += term();
      else if (eat('-')) v -= term();
      else return v;
    }
  }
  double term() {
    double v = unary();
    for (;;) {
      if (eat('*')) {
        v *= unary();
      } else if (eat('/')) {
        const double d = unary();
        if (d == 0.0) fail("division by zero");
        v /= d;
      } else {
        return v;
      }
    }
  }
  double unary() {
    if (eat('-')) return -unary();
    if (eat('+')) return unary();
    return power();
  }
  double power() {
    const double b = primary();
    if (eat('^')) return std::pow(b, unary());
    return b;
  }
  double primary() {
    skip();
    if (i_ >= s_.size()) fail(s_.empty() ? "empty" : "ends too early");
    const char c = s_[i_];
    if (c == '(') {
      ++i_;
      const double v = expr();
      if (!eat(')')) fail("missing ')'");
      return v;
    }
    if (std::isdigit(static_cast<unsigned char>(c)) || c == '.') return number();
    if (std::isalpha(static_cast<unsigned char>(c)) || c == '_') return identifier();
    fail("unexpected '" + std::string(1, c) + "'");
  }
  double number() {
    const std::size_t b = i_;
    while (i_ < s_.size() && (std::isdigit(static_cast<unsigned char>(s_[i_])) || s_[i_] == '.')) ++i_;
    if (i_ < s_.size() && (s_[i_] == 'e' || s_[i_] == 'E')) {
      std::size_t j = i_ + 1;
      if (j < s_.size() && (s_[j] == '+' || s_[j] == '-')) ++j;
      if (j < s_.size() && std::isdigit(static_cast<unsigned char>(s_[j]))) {
        i_ = j;
        while (i_ < s_.size() && std::isdigit(static_cast<unsigned char>(s_[i_]))) ++i_;
      }
    }
    const std::string_view tok = s_.substr(b, i_ - b);
    double v = 0.0;
    const auto [p, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v);
    if (ec == std::errc::result_out_of_range) fail("'" + std::string(tok) + "' is out of range");
    if (ec != std::errc() || p != tok.data() + tok.size()) fail("'" + std::string(tok) + "' is not a number");
    return v;
  }
  double identifier() {
    const std::size_t b = i_;
    while (i_ < s_.size() && (std::isalnum(static_cast<unsigned char>(s_[i_])) || s_[i_] == '_')) ++i_;
    const std::string id(s_.substr(b, i_ - b));
    if (id == "pi") return std::numbers::pi;
    if (id == "deg") return std::numbers::pi / 180.0;
    static const std::map<std::string, double (*)(double)> f1 = {
        {"sqrt", [](double x) { return std::sqrt(x); }}, {"sin", [](double x) { return std::sin(x); }},
        {"cos", [](double x) { return std::cos(x); }},   {"tan", [](double x) { return std::tan(x); }},
        {"asin", [](double x) { return std::asin(x); }}, {"acos", [](double x) { return std::acos(x); }},
        {"atan", [](double x) { return std::atan(x); }}, {"abs", [](double x) { return std::abs(x); }},
        {"exp", [](double x) { return std::exp(x); }},   {"log", [](double x) { return std::log(x); }},
    };
    const bool two = id == "atan2";
    const auto it = f1.find(id);
    if (!two && it == f1.end()) {
      fail("unknown name '" + id +
           "' (known: pi, deg, sqrt, sin, cos, tan, asin, acos, atan, atan2, abs, exp, log)");
    }
    if (!eat('(')) fail("'" + id + "' needs its argument in parentheses");
    const double x = expr();
    double y = 0.0;
    if (two) {
      if (!eat(',')) fail("atan2 takes two arguments: atan2(y, x)");
      y = expr();
    }
    if (!eat(')')) fail("missing ')' after the argument of '" + id + "'");
    const double v = two ? std::atan2(x, y) : it->second(x);
    if (!std::isfinite(v)) fail(id + " of " + std::to_string(x) + " is not defined");
    return v;
  }

  std::string_view s_;
  std::size_t i_ = 0;
};

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool is_nonfinite_literal(const std::string& text) {
  std::string s = lower(text);
  s.erase(0, s.find_first_not_of(" \t"));
  if (!s.empty() && (s[0] == '+' || s[0] == '-')) s.erase(0, 1);
  return s == "nan" || s == ".nan" || s == "inf" || s == ".inf" || s == "infinity" || s == ".infinity";
}

}  // namespace

bool evaluate_number(const std::string& text, double& value, std::string& error) {
  if (is_nonfinite_literal(text)) {
    error = "NaN and infinity are not allowed";
    return false;
  }
  return ExprParser(text).run(value, error);
}

// ---- the compiler -----------------------------------------------------------------------
namespace {

using Keys = std::vector<std::string_view>;

std::string join(const Keys& items) {
  std::string s;
  for (std::string_view i : items) {
    if (!s.empty()) s += ", ";
    s += i;
  }
  return s;
}

std::string join_names(const std::vector<std::string>& items, std::size_t max = 24) {
  if (items.empty()) return "none";
  std::string s;
  for (std::size_t k = 0; k < items.size() && k < max; ++k) {
    if (k) s += ", ";
    s += items[k];
  }
  if (items.size() > max) s += ", ... (" + std::to_string(items.size()) + " in all)";
  return s;
}

bool is_identifier(const std::string& s) {
  if (s.empty() || !(std::isalpha(static_cast<unsigned char>(s[0])) || s[0] == '_')) return false;
  return std::all_of(s.begin(), s.end(),
                     [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; });
}

std::string describe(const YAML::Node& n) {
  if (!n.IsDefined() || n.IsNull()) return "nothing";
  if (n.IsMap()) return "a mapping";
  if (n.IsSequence()) return "a list of " + std::to_string(n.size());
  return "'" + n.Scalar() + "'";
}

int axis_of(const std::string& a) { return a == "x" ? 0 : a == "y" ? 1 : a == "z" ? 2 : -1; }

const Keys kTop = {"format", "name",   "description", "dimension", "gravity", "points",
                   "vectors", "coordinates", "bodies",  "joints",    "inputs",  "drivers",
                   "forces",  "outputs", "initial",    "solver",    "road",    "tires"};

// A mapping whose keys have been checked: each is known and appears once.
class Fields {
 public:
  Fields() = default;
  const std::string& what() const { return what_; }
  int line() const { return line_; }
  bool has(std::string_view key) const { return found_.count(std::string(key)) > 0; }
  YAML::Node get(std::string_view key) const {
    auto it = found_.find(std::string(key));
    return it == found_.end() ? YAML::Node(YAML::NodeType::Undefined) : it->second.second;
  }
  YAML::Node key_node(std::string_view key) const { return found_.at(std::string(key)).first; }

  std::string what_;
  int line_ = 0;
  std::map<std::string, std::pair<YAML::Node, YAML::Node>> found_;
};

struct Entry {
  std::string name;
  YAML::Node key, value;
  int line = 0;
};

enum class Kind { point, vector, coordinate, body, point_mass, input, rotor };
const char* kind_name(Kind k) {
  switch (k) {
    case Kind::point: return "a point";
    case Kind::vector: return "a unit vector";
    case Kind::coordinate: return "a coordinate";
    case Kind::body: return "a body";
    case Kind::point_mass: return "a point mass";
    case Kind::input: return "an input";
    case Kind::rotor: return "a rotor";
  }
  return "?";
}

struct Declared {
  Kind kind;
  int line;
};

// A bar of a given length (not the distance of its points in the file, which may be
// approximate) needs ModelBuilder::add_bar(name, i, j, mass, where, length); without it,
// a `length` must agree with the file's positions.
template <class B>
concept BarWithLength = requires(B& b, const std::string& s, PointId p, double d) { b.add_bar(s, p, p, d, s, d); };

template <class B>
int add_bar_of_length(B& b, const std::string& name, PointId i, PointId j, double mass, const std::string& where,
                      std::optional<double> length, const std::function<void(const std::string&)>& fail) {
  if constexpr (BarWithLength<B>) {
    return b.add_bar(name, i, j, mass, where, length ? *length : std::numeric_limits<double>::quiet_NaN());
  } else {
    if (length) {
      const double measured = (b.point(j).position - b.point(i).position).norm();
      if (std::abs(*length - measured) > 1e-9 * std::max(1.0, *length)) {
        std::ostringstream os;
        os.precision(17);
        os << "bar '" << name << "': 'length' " << *length << " differs from the distance of its points, " << measured
           << " (this build's ModelBuilder::add_bar measures a bar's length from the positions in the file, so they must be exact)";
        fail(os.str());
      }
    }
    return b.add_bar(name, i, j, mass, where);
  }
}

class Compiler {
 public:
  explicit Compiler(std::string file, std::shared_ptr<const twin::road::Surface> terrain = nullptr)
      : file_(std::move(file)), terrain_(std::move(terrain)) {}

  Model compile(const YAML::Node& root);

 private:
  // --- messages --------------------------------------------------------------------
  int line(const YAML::Node& n) const {
    if (!n.IsDefined()) return ctx_line_;
    const YAML::Mark m = n.Mark();
    return m.is_null() || m.line < 0 ? ctx_line_ : m.line + 1;
  }
  std::string where(const YAML::Node& n) const { return file_ + ":" + std::to_string(line(n)); }
  std::string where_line(int l) const { return file_ + ":" + std::to_string(l); }
  [[noreturn]] void fail(const YAML::Node& n, const std::string& msg) const {
    throw ModelError(where(n) + ": " + msg);
  }
  [[noreturn]] void fail_line(int l, const std::string& msg) const {
    throw ModelError(where_line(l) + ": " + msg);
  }
  // Runs a builder call; its ModelError (or any other) gets the entry's file and line.
  template <class F>
  auto guard(int l, F&& f) -> decltype(f()) {
    try {
      b_->set_context(where_line(l));  // equations added now remember this file:line
      return f();
    } catch (const ModelError& e) {
      rethrow(l, e.what());
    } catch (const std::exception& e) {
      rethrow(l, e.what());
    }
  }
  [[noreturn]] void rethrow(int l, const std::string& msg) const {
    if (msg.rfind(file_ + ":", 0) == 0) throw ModelError(msg);
    throw ModelError(where_line(l) + ": " + msg);
  }
  struct Context {
    Compiler& c;
    int saved;
    Context(Compiler& cc, int l) : c(cc), saved(cc.ctx_line_) { c.ctx_line_ = l; }
    ~Context() { c.ctx_line_ = saved; }
  };

  // --- structure ---------------------------------------------------------------------
  Fields fields(const YAML::Node& map, const std::string& what, const Keys& allowed) {
    Fields f;
    f.what_ = what;
    f.line_ = line(map);
    if (!map.IsMap()) fail(map, what + " must be a mapping of keys (" + join(allowed) + "), got " + describe(map));
    for (auto it = map.begin(); it != map.end(); ++it) {
      const YAML::Node k = it->first;
      const YAML::Node v = it->second;
      if (!k.IsScalar()) fail(k, "a key in " + what + " must be a plain name, got " + describe(k));
      const std::string name = k.Scalar();
      if (std::find(allowed.begin(), allowed.end(), name) == allowed.end())
        fail(k, "unknown key '" + name + "' in " + what + " (allowed: " + join(allowed) + ")");
      auto [prev, fresh] = f.found_.try_emplace(name, k, v);
      if (!fresh)
        fail(k, "duplicate key '" + name + "' in " + what + " (first at line " +
                    std::to_string(line(prev->second.first)) + ")");
    }
    return f;
  }
  YAML::Node need(const Fields& f, std::string_view key, const std::string& expected) {
    YAML::Node v = f.get(key);
    if (!v.IsDefined()) fail_line(f.line(), f.what() + ": missing key '" + std::string(key) + "' (" + expected + ")");
    return v;
  }
  // The value of `type` in a typed entry, checked against `types`.
  std::string type_of(const YAML::Node& map, const std::string& what, const Keys& types) {
    if (!map.IsMap()) fail(map, what + " must be a mapping with a 'type' (" + join(types) + "), got " + describe(map));
    YAML::Node t(YAML::NodeType::Undefined);
    for (auto it = map.begin(); it != map.end(); ++it) {
      if (it->first.IsScalar() && it->first.Scalar() == "type") {
        t = it->second;
        break;
      }
    }
    if (!t.IsDefined()) fail(map, what + ": missing key 'type' (one of: " + join(types) + ")");
    if (!t.IsScalar()) fail(t, what + ": 'type' must be one of " + join(types) + ", got " + describe(t));
    const std::string s = t.Scalar();
    if (std::find(types.begin(), types.end(), s) == types.end())
      fail(t, what + ": unknown type '" + s + "' (known: " + join(types) + ")");
    return s;
  }
  // A section keyed by name: `name: value` pairs in file order, names unique in it.
  std::vector<Entry> entries(const YAML::Node& section, const std::string& what, bool identifiers = true) {
    std::vector<Entry> out;
    if (!section.IsDefined() || section.IsNull()) return out;
    if (!section.IsMap()) fail(section, "'" + what + "' must be a mapping of names to definitions, got " + describe(section));
    std::map<std::string, int> seen;
    for (auto it = section.begin(); it != section.end(); ++it) {
      Entry e;
      e.key = it->first;
      e.value = it->second;
      e.line = line(e.key);
      if (!e.key.IsScalar()) fail(e.key, "a name in '" + what + "' must be a plain name, got " + describe(e.key));
      e.name = e.key.Scalar();
      if (identifiers) check_identifier(e.key, e.name, what);
      if (auto [p, fresh] = seen.try_emplace(e.name, e.line); !fresh)
        fail(e.key, "duplicate name '" + e.name + "' in '" + what + "' (first at line " + std::to_string(p->second) + ")");
      out.push_back(std::move(e));
    }
    return out;
  }
  void check_identifier(const YAML::Node& at, const std::string& name, const std::string& what) {
    if (!is_identifier(name)) {
      fail(at, "invalid name '" + name + "' in '" + what +
                   "': a name is letters, digits and '_', starting with a letter or '_'" +
                   (name.find('.') != std::string::npos ? " ('.' separates a point from its axis, as in P1.x)" : ""));
    }
    if (axis_of(name) >= 0 || name == "pi" || name == "deg")
      fail(at, "invalid name '" + name + "' in '" + what + "': x, y, z, pi and deg are reserved (axes, numbers)");
  }
  void declare(const Entry& e, Kind k) {
    if (auto it = names_.find(e.name); it != names_.end()) {
      fail(e.key, "duplicate name '" + e.name + "': already " + kind_name(it->second.kind) + " at line " +
                      std::to_string(it->second.line) + " (points, unit vectors, coordinates, bodies and inputs share one set of names)");
    }
    names_[e.name] = {k, e.line};
    lists_[k].push_back(e.name);
  }
  // A coordinate that an entry declares by name (a rotor's spin, a link's slide): the
  // name must be new.
  std::string new_coordinate(const YAML::Node& n, const std::string& what) {
    const std::string name = scalar(n, what, "a new coordinate name");
    if (auto it = names_.find(name); it != names_.end())
      fail(n, what + ": '" + name + "' is already " + kind_name(it->second.kind) + " at line " + std::to_string(it->second.line));
    names_[name] = {Kind::coordinate, line(n)};
    lists_[Kind::coordinate].push_back(name);
    return name;
  }
  void label(const Entry& e, const std::string& what) {
    if (auto [p, fresh] = labels_.try_emplace(e.name, e.line); !fresh)
      fail(e.key, "duplicate label '" + e.name + "' for " + what + " (joints and forces share one set of labels; first at line " +
                      std::to_string(p->second) + ")");
  }
  std::string is_a(const std::string& name) const {
    auto it = names_.find(name);
    return it == names_.end() ? std::string() : std::string(kind_name(it->second.kind));
  }

  // --- values ----------------------------------------------------------------------
  std::string scalar(const YAML::Node& n, const std::string& what, const std::string& expected) {
    if (!n.IsDefined() || n.IsNull()) fail(n, what + " has no value (expected " + expected + ")");
    if (!n.IsScalar()) fail(n, what + " must be " + expected + ", got " + describe(n));
    return n.Scalar();
  }
  double number(const YAML::Node& n, const std::string& what) {
    const std::string s = scalar(n, what, "a number");
    if (is_nonfinite_literal(s)) fail(n, what + " is '" + s + "': NaN and infinity are not allowed (every number must be finite)");
    double v = 0.0;
    std::string err;
    if (!ExprParser(s).run(v, err))
      fail(n, "bad number '" + s + "' for " + what + ": " + err + " (write a number such as 2.5 or 1e-3, or an expression such as pi/3)");
    return v;
  }
  double number_min(const YAML::Node& n, const std::string& what, double lo, bool strict) {
    const double v = number(n, what);
    if (strict ? !(v > lo) : !(v >= lo))
      fail(n, what + " must be " + (strict ? "> " : ">= ") + fmt(lo) + ", got " + n.Scalar());
    return v;
  }
  double opt_number(const Fields& f, std::string_view key, double dflt, double lo = -std::numeric_limits<double>::infinity(),
                    bool strict = false) {
    const YAML::Node n = f.get(key);
    if (!n.IsDefined()) return dflt;
    const std::string what = "'" + std::string(key) + "' of " + f.what();
    return std::isfinite(lo) ? number_min(n, what, lo, strict) : number(n, what);
  }
  static std::string fmt(double v) {
    std::ostringstream os;
    os << v;
    return os.str();
  }
  int integer(const YAML::Node& n, const std::string& what) {
    const std::string s = scalar(n, what, "an integer");
    int v = 0;
    const char* b = s.data();
    if (!s.empty() && s[0] == '+') ++b;
    const auto [p, ec] = std::from_chars(b, s.data() + s.size(), v);
    if (ec != std::errc() || p != s.data() + s.size()) fail(n, "bad integer '" + s + "' for " + what);
    return v;
  }
  std::vector<double> numbers(const YAML::Node& n, const std::string& what, std::size_t min_size = 1) {
    if (!n.IsDefined() || n.IsNull()) fail(n, what + " has no value (expected a list of numbers)");
    if (!n.IsSequence()) fail(n, what + " must be a list of numbers, got " + describe(n));
    if (n.size() < min_size)
      fail(n, what + " needs at least " + std::to_string(min_size) + " numbers, got " + std::to_string(n.size()));
    std::vector<double> out;
    for (std::size_t k = 0; k < n.size(); ++k) out.push_back(number(n[k], what + " (item " + std::to_string(k + 1) + ")"));
    return out;
  }
  // Exactly `count` numbers (a position or vector): dim_ unless said otherwise; z = 0 in 2D.
  Vec3 vec(const YAML::Node& n, const std::string& what, int count = -1) {
    if (count < 0) count = dim_;
    const std::string expected = count == 2 ? "[x, y]" : count == 3 ? "[x, y, z]" : std::to_string(count) + " numbers";
    if (!n.IsDefined() || n.IsNull()) fail(n, what + " has no value (expected " + expected + ")");
    if (!n.IsSequence()) fail(n, what + " must be a list " + expected + ", got " + describe(n));
    if (static_cast<int>(n.size()) != count)
      fail(n, what + " must have " + std::to_string(count) + " components " + expected + " in a " +
                  (dim_ == 2 ? "planar" : "spatial") + " model, got " + std::to_string(n.size()));
    Vec3 v = Vec3::Zero();
    static const char* ax[] = {"x", "y", "z"};
    for (int k = 0; k < count; ++k) v[k] = number(n[k], what + " (" + (count <= 3 ? ax[k] : std::to_string(k + 1)) + ")");
    return v;
  }
  // A number for every axis: a list of dim_ numbers, or one number for all.
  Vec3 per_axis(const YAML::Node& n, const std::string& what) {
    if (n.IsScalar()) {
      const double v = number(n, what);
      Vec3 r = Vec3::Constant(v);
      if (dim_ == 2) r.z() = 0.0;
      return r;
    }
    return vec(n, what);
  }
  std::vector<YAML::Node> list(const YAML::Node& n, const std::string& what, std::size_t min_size,
                               std::size_t max_size = std::numeric_limits<std::size_t>::max()) {
    if (!n.IsDefined() || n.IsNull()) fail(n, what + " has no value (expected a list)");
    if (!n.IsSequence()) fail(n, what + " must be a list, got " + describe(n));
    if (n.size() < min_size || n.size() > max_size) {
      const std::string count = min_size == max_size ? std::to_string(min_size)
                                : max_size == std::numeric_limits<std::size_t>::max()
                                    ? "at least " + std::to_string(min_size)
                                    : std::to_string(min_size) + " to " + std::to_string(max_size);
      fail(n, what + " must list " + count + " items, got " + std::to_string(n.size()));
    }
    std::vector<YAML::Node> out;
    for (std::size_t k = 0; k < n.size(); ++k) out.push_back(n[k]);
    return out;
  }

  // --- references --------------------------------------------------------------------
  [[noreturn]] void unknown(const YAML::Node& n, const std::string& what, const std::string& name, Kind want,
                            const std::string& expected) {
    const std::string other = is_a(name);
    std::string msg = what + ": ";
    if (!other.empty())
      msg += "'" + name + "' is " + other + ", not " + kind_name(want);
    else
      msg += "unknown " + std::string(kind_name(want)).substr(kind_name(want)[1] == 'n' ? 3 : 2) + " '" + name + "'";
    msg += " (expected " + expected + "; declared: " + join_names(lists_[want]) + ")";
    fail(n, msg);
  }
  PointId point(const YAML::Node& n, const std::string& what) {
    const std::string s = scalar(n, what, "a point name");
    if (auto p = b_->find_point(s); p && names_.count(s)) return *p;
    unknown(n, what, s, Kind::point, "a point declared under 'points'");
  }
  PointId moving_point(const YAML::Node& n, const std::string& what) {
    const PointId p = point(n, what);
    if (b_->point(p).fixed) fail(n, what + ": point '" + n.Scalar() + "' is fixed (expected a moving point)");
    return p;
  }
  VectorId vector(const YAML::Node& n, const std::string& what) {
    const std::string s = scalar(n, what, "a unit vector name");
    if (auto u = b_->find_vector(s)) return *u;
    unknown(n, what, s, Kind::vector, "a unit vector declared under 'vectors'");
  }
  int body(const YAML::Node& n, const std::string& what) {
    const std::string s = scalar(n, what, "a body name");
    if (auto it = names_.find(s); it != names_.end() && it->second.kind == Kind::point_mass)
      fail(n, what + ": '" + s + "' is a point mass, which has no orientation (expected a bar, planar_body or spatial_body)");
    if (auto b = b_->find_body(s); b && names_.count(s) && names_.at(s).kind == Kind::body) return *b;
    unknown(n, what, s, Kind::body, "a body declared under 'bodies'");
  }
  int input(const YAML::Node& n, const std::string& what) {
    const std::string s = scalar(n, what, "an input name");
    if (auto i = b_->find_input(s)) return *i;
    unknown(n, what, s, Kind::input, "an input declared under 'inputs'");
  }
  // A coordinate: an angle or distance name, or "P.x" / "u.z" of a moving point or vector.
  CoordId coord(const YAML::Node& n, const std::string& what) {
    const std::string s = scalar(n, what, "a coordinate name");
    return coord_named(n, s, what);
  }
  CoordId coord_named(const YAML::Node& n, const std::string& s, const std::string& what) {
    const std::string hint = dim_ == 2 ? "P.x or P.y" : "P.x, P.y, P.z or u.x";
    const auto dot = s.find('.');
    if (dot != std::string::npos) {
      const std::string base = s.substr(0, dot), ax = s.substr(dot + 1);
      const int a = axis_of(ax);
      auto p = b_->find_point(base);
      auto u = b_->find_vector(base);
      if (!p && !u)
        fail(n, what + ": unknown coordinate '" + s + "': no point or unit vector named '" + base + "' (points: " +
                    join_names(lists_[Kind::point]) + ")");
      const std::string kind = p ? "point" : "unit vector";
      if (a < 0 || a >= (p ? dim_ : 3))
        fail(n, what + ": unknown coordinate '" + s + "': a " + kind + " has the coordinates " + base + ".x, " + base + ".y" +
                    (dim_ == 3 ? ", " + base + ".z" : std::string()));
      if (p ? b_->point(*p).fixed : b_->vector(*u).fixed)
        fail(n, what + ": '" + s + "' names a coordinate of the fixed " + kind + " '" + base + "', which has none (expected a moving one)");
      return p ? guard(line(n), [&] { return b_->point_coord(*p, a, where(n)); })
               : guard(line(n), [&] { return b_->vector_coord(*u, a, where(n)); });
    }
    if (auto it = names_.find(s); it != names_.end() && it->second.kind == Kind::coordinate) return *b_->find_coord(s);
    if (auto it = names_.find(s); it != names_.end() && (it->second.kind == Kind::point || it->second.kind == Kind::vector)) {
      fail(n, what + ": '" + s + "' is " + kind_name(it->second.kind) + ", not a coordinate (name one of its coordinates: " + s +
                  ".x, " + s + ".y" + (dim_ == 3 ? ", " + s + ".z" : std::string()) + ")");
    }
    unknown(n, what, s, Kind::coordinate,
            "an angle or distance declared under 'coordinates', or a point coordinate such as " + hint);
  }
  // A direction: [A, B] (B - A), a unit vector name, x/y/z (optionally -x...), or numbers.
  VecExpr direction(const YAML::Node& n, const std::string& what) {
    const std::string expected = std::string("a direction: a point pair [A, B] (B - A), ") +
                                 (dim_ == 2 ? "{perp: [A, B]} (B - A turned +90 deg), " : "") +
                                 (dim_ == 3 ? "a unit vector name, " : "") + "x, y" + (dim_ == 3 ? ", z" : "") +
                                 " (or -x...) or a list of " + std::to_string(dim_) + " numbers";
    if (!n.IsDefined() || n.IsNull()) fail(n, what + " has no value (expected " + expected + ")");
    if (n.IsScalar()) {
      std::string s = n.Scalar();
      const bool neg = !s.empty() && s[0] == '-';
      const int a = axis_of(neg ? s.substr(1) : s);
      if (a >= 0) {
        if (a >= dim_) fail(n, what + ": '" + s + "' is not a direction of a planar model (x or y)");
        Vec3 v = Vec3::Zero();
        v[a] = neg ? -1.0 : 1.0;
        return VecExpr::fixed(v);
      }
      if (auto u = b_->find_vector(s)) return VecExpr::vector(*u);
      const std::string other = is_a(s);
      if (!other.empty()) fail(n, what + ": '" + s + "' is " + other + ", not a direction (expected " + expected + ")");
      fail(n, what + ": unknown unit vector '" + s + "' (expected " + expected + "; unit vectors: " +
                  join_names(lists_[Kind::vector]) + ")");
    }
    if (n.IsMap()) {
      // {perp: [A, B]}: (B - A) turned by +90 degrees about z, planar models only. Lets an
      // angle be measured to the normal of a link (Andrews' gamma, Phi, epsilon, Omega).
      const Fields f = fields(n, what, {"perp"});
      if (dim_ != 2) fail(n, what + ": 'perp' directions exist in planar models only");
      const YAML::Node pair = need(f, "perp", "a point pair [A, B]: the direction is B - A turned by +90 degrees");
      if (!pair.IsSequence() || pair.size() != 2) fail(pair, what + ": 'perp' takes a point pair [A, B], got " + describe(pair));
      const VecExpr d = direction(pair, what + " (perp)");
      if (d.terms.empty()) fail(pair, what + ": 'perp' takes a point pair [A, B], not a fixed direction");
      return VecExpr().add(d, twin::mbs::rot90());
    }
    if (!n.IsSequence()) fail(n, what + " must be " + expected + ", got " + describe(n));
    // Numbers or names: decided by the first item.
    double probe = 0.0;
    std::string err;
    const bool numeric = n.size() > 0 && n[0].IsScalar() && evaluate_number(n[0].Scalar(), probe, err);
    if (numeric || (n.size() > 0 && n[0].IsScalar() && is_nonfinite_literal(n[0].Scalar()))) {
      const Vec3 v = vec(n, what);
      if (v.norm() < 1e-12) fail(n, what + ": the direction is zero");
      return VecExpr::fixed(v.normalized());
    }
    if (n.size() != 2) fail(n, what + " must be " + expected + ", got " + describe(n));
    if (n[0].IsMap() || n[1].IsMap()) {  // a pair with body-fixed points: a direction of that body
      const VecExpr a = location(n[0], what + " (first point of the pair)"), b = location(n[1], what + " (second point of the pair)");
      if ((initial_value(b) - initial_value(a)).norm() < 1e-12) fail(n, what + ": the two points of the pair coincide");
      return VecExpr::diff(b, a);
    }
    const PointId a = point(n[0], what + " (first point of the pair)");
    const PointId b = point(n[1], what + " (second point of the pair)");
    if (a.index == b.index) fail(n, what + ": the pair [" + n[0].Scalar() + ", " + n[1].Scalar() + "] names one point twice");
    return VecExpr::diff(b, a);
  }
  // A location: a point name, a fixed world position [x, y(, z)], or {body: B, at: [..]}
  // (the material point of B at that world position in the file's initial configuration).
  VecExpr location(const YAML::Node& n, const std::string& what) {
    const std::string expected = "a point name, a fixed position [x, y" + std::string(dim_ == 3 ? ", z" : "") +
                                 "] or a body-fixed point {body: B, at: [x, y" + std::string(dim_ == 3 ? ", z" : "") + "]}";
    if (!n.IsDefined() || n.IsNull()) fail(n, what + " has no value (expected " + expected + ")");
    if (n.IsScalar()) return VecExpr::point(point(n, what));
    if (n.IsSequence()) return VecExpr::fixed(vec(n, what));
    if (n.IsMap()) {
      const Fields f = fields(n, what, {"body", "at"});
      const int b = body(need(f, "body", "the body the point is fixed to"), "'body' of " + what);
      const Vec3 at = vec(need(f, "at", "its world position in the initial configuration"), "'at' of " + what);
      return guard(line(n), [&] { return b_->body_point(b, at); });
    }
    fail(n, what + " must be " + expected + ", got " + describe(n));
  }
  Vec3 initial_value(const VecExpr& e) const {
    Vec3 v = e.constant;
    for (const auto& t : e.terms) v += t.coeff * (t.is_vector ? b_->vector(VectorId{t.index}).direction : b_->point(PointId{t.index}).position);
    if (dim_ == 2) v.z() = 0.0;
    return v;
  }
  TimeFunction time_function(const YAML::Node& n, const std::string& what);
  std::optional<Table> table(const Fields& f, std::string_view key);
  std::array<int, 3> load_inputs(const YAML::Node& n, const std::string& what, int count, int first_axis);
  Mat3 inertia_tensor(const YAML::Node& n, const std::string& what);

  // --- sections ----------------------------------------------------------------------
  void points(const YAML::Node& s);
  void vectors(const YAML::Node& s);
  void bodies(const YAML::Node& s);
  void rotor(const Entry& e, const std::string& what);
  void coordinates(const YAML::Node& s);
  void inputs(const YAML::Node& s);
  void joints(const YAML::Node& s);
  void drivers(const YAML::Node& s);
  void forces(const YAML::Node& s);
  // `enabled: false` on a driver or force entry switches it off (a model file keeps the
  // variants of one vehicle, e.g. a front suspension locked or working). Returns the
  // entry without the key (a copy) and whether it is on.
  std::pair<Entry, bool> switchable(const Entry& e, const std::string& what);
  void road(const YAML::Node& s);
  void tires(const YAML::Node& s);
  std::string relative_file(const YAML::Node& n, const std::string& what);
  void wheel(const Entry& e, const std::string& what);
  void outputs(const YAML::Node& s);
  void initial(const YAML::Node& s);
  void solver(const YAML::Node& s);
  // The list form names an output after what it shows (a coordinate such as "P1.x" too).
  void add_output(const YAML::Node& at, const std::string& name, const YAML::Node& value, bool check_name);
  // Every coordinate of a name: an angle/distance, "P.x", or all coordinates of P.
  std::vector<CoordId> coords_of(const YAML::Node& n, const std::string& what);
  double initial_of(CoordId c) const { return b_->initial_value(c); }

  std::string file_;
  int ctx_line_ = 1;
  int dim_ = 2;
  std::unique_ptr<ModelBuilder> b_;
  std::shared_ptr<const twin::road::Surface> road_;  // default: flat at z = 0
  std::shared_ptr<const twin::road::Surface> terrain_;  // road: {type: terrain}: the caller's
  std::map<std::string, twin::models::TireLaw> tires_;
  std::map<std::string, Declared> names_;
  std::map<Kind, std::vector<std::string>> lists_;
  std::map<std::string, int> labels_, output_names_;
  std::map<std::string, int> vector_line_;       // moving vectors, to check they have a body
  std::set<int> vectors_in_bodies_;
  std::map<std::string, std::vector<VectorId>> body_vectors_;  // spatial bodies' listed unit vectors
  std::map<std::string, twin::models::RotorSpin> rotors_;
};

Model Compiler::compile(const YAML::Node& root) {
  if (!root.IsDefined() || root.IsNull()) fail_line(1, "the model file is empty (expected 'format: " + std::string(kModelFormat) + "' and the model)");
  const Fields top = fields(root, "the model file", kTop);
  ctx_line_ = top.line();

  const YAML::Node fmt = need(top, "format", std::string("write 'format: ") + kModelFormat + "' first");
  const std::string fs = scalar(fmt, "'format'", std::string("'") + kModelFormat + "'");
  if (fs != kModelFormat)
    fail(fmt, "unsupported format '" + fs + "' (this build reads '" + kModelFormat + "')");
  const YAML::Node name_node = need(top, "name", "the model's name");
  const std::string name = scalar(name_node, "'name'", "the model's name");
  if (name.empty()) fail(name_node, "'name' must not be empty");
  if (top.has("description")) scalar(top.get("description"), "'description'", "a text");
  const YAML::Node dn = need(top, "dimension", "2 for a planar model, 3 for a spatial one");
  dim_ = integer(dn, "'dimension'");
  if (dim_ != 2 && dim_ != 3) fail(dn, "'dimension' must be 2 (planar) or 3 (spatial), got " + dn.Scalar());

  b_ = std::make_unique<ModelBuilder>(name, dim_);
  b_->set_source(file_);
  if (top.has("gravity")) b_->set_gravity(vec(top.get("gravity"), "'gravity'"));

  need(top, "points", "the model's points");
  points(top.get("points"));
  vectors(top.get("vectors"));
  bodies(top.get("bodies"));
  for (const auto& [vname, vline] : vector_line_) {
    if (!vectors_in_bodies_.count(b_->find_vector(vname)->index))
      fail_line(vline, "unit vector '" + vname + "' moves but belongs to no body (a spatial_body keeps it unit length): list it in the 'vectors' of a spatial_body, or make it {fixed: [..]}");
  }
  coordinates(top.get("coordinates"));
  inputs(top.get("inputs"));
  joints(top.get("joints"));
  drivers(top.get("drivers"));
  road(top.get("road"));
  tires(top.get("tires"));
  forces(top.get("forces"));
  outputs(top.get("outputs"));
  initial(top.get("initial"));
  solver(top.get("solver"));

  try {
    return b_->build();
  } catch (const ModelError& e) {
    const std::string msg = e.what();
    if (msg.rfind(file_ + ":", 0) == 0) throw;
    throw ModelError(file_ + ": " + msg);
  }
}

// ---- points, vectors ---------------------------------------------------------------------
void Compiler::points(const YAML::Node& s) {
  for (const Entry& e : entries(s, "points")) {
    Context ctx(*this, e.line);
    declare(e, Kind::point);
    const std::string what = "point '" + e.name + "'";
    const std::string xy = dim_ == 2 ? "[x, y]" : "[x, y, z]";
    Vec3 pos;
    bool fixed = false;
    if (e.value.IsSequence()) {
      pos = vec(e.value, "the position of " + what);
    } else if (e.value.IsMap()) {
      const Fields f = fields(e.value, what, {"position", "fixed"});
      if (f.has("position") == f.has("fixed"))
        fail(e.value, what + ": give either 'position: " + xy + "' (moving) or 'fixed: " + xy + "'");
      fixed = f.has("fixed");
      pos = vec(f.get(fixed ? "fixed" : "position"), "the position of " + what);
    } else {
      fail(e.value, what + " must be a position " + xy + " (moving) or {fixed: " + xy + "}, got " + describe(e.value));
    }
    guard(e.line, [&] { return b_->add_point(e.name, pos, fixed, where_line(e.line)); });
  }
}

void Compiler::vectors(const YAML::Node& s) {
  const auto list = entries(s, "vectors");
  if (!list.empty() && dim_ != 3)
    fail_line(list.front().line, "'vectors': unit vectors exist in spatial models only (dimension: 3); use point pairs or x, y for directions");
  for (const Entry& e : list) {
    Context ctx(*this, e.line);
    declare(e, Kind::vector);
    const std::string what = "unit vector '" + e.name + "'";
    Vec3 dir;
    bool fixed = false;
    if (e.value.IsSequence()) {
      dir = vec(e.value, "the direction of " + what);
    } else if (e.value.IsMap()) {
      const Fields f = fields(e.value, what, {"direction", "fixed"});
      if (f.has("direction") == f.has("fixed"))
        fail(e.value, what + ": give either 'direction: [x, y, z]' (moving) or 'fixed: [x, y, z]'");
      fixed = f.has("fixed");
      dir = vec(f.get(fixed ? "fixed" : "direction"), "the direction of " + what);
    } else {
      fail(e.value, what + " must be a direction [x, y, z] (moving) or {fixed: [x, y, z]}, got " + describe(e.value));
    }
    if (dir.norm() < 1e-12) fail(e.value, what + ": the direction is zero");
    guard(e.line, [&] { return b_->add_vector(e.name, dir, fixed, where_line(e.line)); });
    if (!fixed) vector_line_[e.name] = e.line;
  }
}

// ---- bodies ------------------------------------------------------------------------------
Mat3 Compiler::inertia_tensor(const YAML::Node& n, const std::string& what) {
  const std::string expected =
      "3 principal moments [Ixx, Iyy, Izz], 6 components [Ixx, Iyy, Izz, Ixy, Iyz, Ixz] or a 3x3 matrix, kg m^2 about the cog in world axes";
  if (!n.IsDefined() || n.IsNull()) fail(n, what + " has no value (expected " + expected + ")");
  if (!n.IsSequence()) fail(n, what + " must be " + expected + ", got " + describe(n));
  Mat3 I = Mat3::Zero();
  if (n.size() == 3 && n[0].IsSequence()) {
    for (int r = 0; r < 3; ++r) {
      const Vec3 row = vec(n[r], what + " (row " + std::to_string(r + 1) + ")", 3);
      I.row(r) = row.transpose();
    }
    if ((I - I.transpose()).cwiseAbs().maxCoeff() > 1e-9 * std::max(1.0, I.cwiseAbs().maxCoeff()))
      fail(n, what + ": the inertia matrix is not symmetric");
  } else if (n.size() == 3) {
    I.diagonal() = vec(n, what, 3);
  } else if (n.size() == 6) {
    std::vector<double> v = numbers(n, what, 6);
    I << v[0], v[3], v[5], v[3], v[1], v[4], v[5], v[4], v[2];
  } else {
    fail(n, what + " must be " + expected + ", got " + describe(n));
  }
  const Eigen::SelfAdjointEigenSolver<Mat3> es(I);
  const Vec3 l = es.eigenvalues();
  const double tol = 1e-9 * std::max(1e-12, l.cwiseAbs().maxCoeff());
  if (l.minCoeff() < -tol)
    fail(n, what + ": the inertia tensor has a negative principal moment (" + fmt(l.minCoeff()) +
                " kg m^2); products of inertia are tensor entries (Ixy = -integral of x y dm)");
  for (int k = 0; k < 3; ++k)
    if (l[k] > l[(k + 1) % 3] + l[(k + 2) % 3] + tol)
      fail(n, what + ": the principal moments " + fmt(l[0]) + ", " + fmt(l[1]) + ", " + fmt(l[2]) +
                  " break the triangle inequality (no rigid body has them)");
  return I;
}

void Compiler::bodies(const YAML::Node& s) {
  static const Keys types = {"bar", "planar_body", "spatial_body", "point_mass", "rotor"};
  for (const Entry& e : entries(s, "bodies")) {
    Context ctx(*this, e.line);
    const std::string what = "body '" + e.name + "'";
    const std::string type = type_of(e.value, what, types);
    declare(e, type == "point_mass" ? Kind::point_mass : type == "rotor" ? Kind::rotor : Kind::body);
    const std::string w = where_line(e.line);
    auto point_list = [&](const Fields& f, std::size_t min, std::size_t max) {
      const std::string pw = "'points' of " + what;
      std::vector<PointId> pts;
      for (const YAML::Node& p : list(need(f, "points", "the names of its points"), pw, min, max)) {
        const PointId id = point(p, pw);
        for (PointId q : pts)
          if (q.index == id.index) fail(p, pw + ": point '" + p.Scalar() + "' is listed twice");
        pts.push_back(id);
      }
      return pts;
    };
    if (type == "bar") {
      const Fields f = fields(e.value, what, {"type", "points", "mass", "length"});
      const auto pts = point_list(f, 2, 2);
      const double m = number_min(need(f, "mass", "kg; 0 for a massless link"), "'mass' of " + what, 0.0, false);
      std::optional<double> length;
      if (f.has("length")) length = number_min(f.get("length"), "'length' of " + what, 0.0, true);
      const int l = f.has("length") ? line(f.get("length")) : e.line;
      guard(e.line, [&] {
        return add_bar_of_length(*b_, e.name, pts[0], pts[1], m, w, length, [&](const std::string& msg) { fail_line(l, msg); });
      });
    } else if (type == "planar_body") {
      if (dim_ != 2) fail(e.value, what + ": a planar_body in a spatial model (dimension: 3); use spatial_body");
      const Fields f = fields(e.value, what, {"type", "points", "mass", "cog", "inertia"});
      const auto pts = point_list(f, 2, std::numeric_limits<std::size_t>::max());
      const double m = number_min(need(f, "mass", "kg"), "'mass' of " + what, 0.0, false);
      const Vec3 cog = vec(need(f, "cog", "its centre of mass [x, y], m, world, in the initial configuration"), "'cog' of " + what);
      const double J = number_min(need(f, "inertia", "kg m^2 about the cog"), "'inertia' of " + what, 0.0, false);
      guard(e.line, [&] { return b_->add_planar_body(e.name, pts, m, cog, J, w); });
    } else if (type == "spatial_body") {
      if (dim_ != 3) fail(e.value, what + ": a spatial_body in a planar model (dimension: 2); use planar_body");
      const Fields f = fields(e.value, what, {"type", "points", "vectors", "mass", "cog", "inertia"});
      const auto pts = point_list(f, 1, std::numeric_limits<std::size_t>::max());
      std::vector<VectorId> vecs;
      if (f.has("vectors")) {
        const std::string vw = "'vectors' of " + what;
        for (const YAML::Node& v : list(f.get("vectors"), vw, 0)) {
          const VectorId id = vector(v, vw);
          for (VectorId q : vecs)
            if (q.index == id.index) fail(v, vw + ": unit vector '" + v.Scalar() + "' is listed twice");
          vecs.push_back(id);
        }
      }
      if (pts.size() - 1 + vecs.size() < 3)
        fail(e.value, what + ": a spatial_body needs three directions: its first point plus at least three more points or unit vectors (it has " +
                          std::to_string(pts.size()) + " points and " + std::to_string(vecs.size()) + " unit vectors; use a bar for a slender body)");
      const double m = number_min(need(f, "mass", "kg"), "'mass' of " + what, 0.0, false);
      const Vec3 cog = vec(need(f, "cog", "its centre of mass [x, y, z], m, world, in the initial configuration"), "'cog' of " + what);
      const Mat3 I = inertia_tensor(need(f, "inertia", "kg m^2 about the cog, world axes"), "'inertia' of " + what);
      guard(e.line, [&] { return b_->add_spatial_body(e.name, pts, vecs, m, cog, I, w); });
      for (VectorId v : vecs) vectors_in_bodies_.insert(v.index);
      body_vectors_[e.name] = vecs;
    } else if (type == "rotor") {
      rotor(e, what);
    } else {  // point_mass
      const Fields f = fields(e.value, what, {"type", "point", "mass"});
      const PointId p = moving_point(need(f, "point", "the moving point that carries the mass"), "'point' of " + what);
      const double m = number_min(need(f, "mass", "kg, > 0"), "'mass' of " + what, 0.0, true);
      guard(e.line, [&] { b_->add_point_mass(p, m, w); });
    }
  }
}

// A balanced rotor on a spatial body (a wheel on its knuckle): its spin is a coordinate of
// its own, and its mass and transverse inertia move with the carrier (ModelBuilder::add_rotor).
void Compiler::rotor(const Entry& e, const std::string& what) {
  if (dim_ != 3) fail(e.value, what + ": a rotor needs a spatial model (dimension: 3)");
  const Fields f = fields(e.value, what, {"type", "carrier", "axis", "reference", "spin", "mass", "cog", "inertia"});
  const YAML::Node cn = need(f, "carrier", "the spatial_body it spins on");
  const int carrier = body(cn, "'carrier' of " + what);
  const auto bv = body_vectors_.find(cn.Scalar());
  if (bv == body_vectors_.end()) fail(cn, what + ": its carrier '" + cn.Scalar() + "' must be a spatial_body");
  const auto of_carrier = [&](const YAML::Node& n, const std::string& key) {
    const VectorId v = vector(n, "'" + key + "' of " + what);
    for (VectorId u : bv->second)
      if (u.index == v.index) return v;
    fail(n, what + ": '" + key + "' must be one of the carrier's unit vectors (" + cn.Scalar() + ": 'vectors')");
  };
  const VectorId axis = of_carrier(need(f, "axis", "the carrier's unit vector along the spin axis"), "axis");
  std::optional<VectorId> reference;
  if (f.has("reference")) {
    reference = of_carrier(f.get("reference"), "reference");
  } else {  // the first of the carrier's unit vectors perpendicular to the axis
    for (VectorId u : bv->second)
      if (std::abs(b_->vector(u).direction.dot(b_->vector(axis).direction)) < 1e-9) {
        reference = u;
        break;
      }
    if (!reference)
      fail(e.value, what + ": the carrier '" + cn.Scalar() + "' has no unit vector perpendicular to the axis (the spin angle is measured from one; add it to its 'vectors')");
  }
  const YAML::Node sn = need(f, "spin", "the name of its spin coordinate (rad, about the axis, relative to the carrier)");
  const std::string spin = new_coordinate(sn, "'spin' of " + what);
  const double m = number_min(need(f, "mass", "kg"), "'mass' of " + what, 0.0, false);
  const Vec3 cog = vec(need(f, "cog", "its centre of mass [x, y, z] on its axis, m, world, in the initial configuration"), "'cog' of " + what);
  const Mat3 I = inertia_tensor(need(f, "inertia", "kg m^2 about the cog, world axes, symmetric about the axis"), "'inertia' of " + what);
  const CoordId c = guard(e.line, [&] { return b_->add_rotor(e.name, carrier, axis, *reference, m, cog, I, spin, 0.0, where_line(e.line)); });
  rotors_[e.name] = {*reference, c};
}

// ---- relative coordinates -------------------------------------------------------------------
void Compiler::coordinates(const YAML::Node& s) {
  static const Keys types = {"angle", "distance"};
  for (const Entry& e : entries(s, "coordinates")) {
    Context ctx(*this, e.line);
    const std::string what = "coordinate '" + e.name + "'";
    const std::string type = type_of(e.value, what, types);
    declare(e, Kind::coordinate);
    const std::string w = where_line(e.line);
    if (type == "angle") {
      const Fields f = fields(e.value, what, dim_ == 2 ? Keys{"type", "from", "to", "initial"} : Keys{"type", "from", "to", "axis", "initial"});
      const VecExpr from = direction(need(f, "from", "the direction the angle is measured from"), "'from' of " + what);
      const VecExpr to = direction(need(f, "to", "the direction the angle is measured to"), "'to' of " + what);
      std::optional<VecExpr> axis;
      if (dim_ == 3) axis = direction(need(f, "axis", "a spatial angle is measured about an axis perpendicular to both directions"), "'axis' of " + what);
      const Vec3 a = initial_value(from), b = initial_value(to);
      if (a.norm() < 1e-12 || b.norm() < 1e-12) fail(e.value, what + ": a direction has zero length at the initial positions");
      Vec3 n(0, 0, 1);
      if (axis) {
        n = initial_value(*axis);
        if (std::abs(n.norm() - 1.0) > 1e-9)
          fail(f.get("axis"), what + ": the axis must have unit length (use a unit vector, x, y, z or a list of numbers)");
      }
      double value = std::atan2(n.dot(a.cross(b)), a.dot(b));
      if (f.has("initial")) value = number(f.get("initial"), "'initial' of " + what);
      guard(e.line, [&] { return b_->add_angle(e.name, from, to, value, axis, w); });
    } else {
      const Fields f = fields(e.value, what, {"type", "points", "axis", "initial"});
      const auto pl = list(need(f, "points", "[A, B]: the distance is from A to B"), "'points' of " + what, 2, 2);
      if (pl[0].IsScalar() && pl[1].IsScalar() && pl[0].Scalar() == pl[1].Scalar())
        fail(pl[1], what + ": the distance is between two different points");
      const VecExpr a = location(pl[0], "'points' of " + what), b = location(pl[1], "'points' of " + what);
      std::optional<VecExpr> axis;
      const Vec3 d = initial_value(b) - initial_value(a);
      double value = d.norm();
      if (f.has("axis")) {
        axis = direction(f.get("axis"), "'axis' of " + what);
        const Vec3 n = initial_value(*axis);
        if (n.norm() < 1e-12) fail(f.get("axis"), what + ": the axis has zero length at the initial positions");
        value = d.dot(n) / n.norm();
      } else if (value < 1e-12) {
        fail(e.value, what + ": the points coincide initially (a Euclidean distance must stay away from zero; give an axis)");
      }
      if (f.has("initial")) value = number(f.get("initial"), "'initial' of " + what);
      guard(e.line, [&] { return b_->add_distance(e.name, a, b, value, axis, w); });
    }
  }
}

// ---- inputs, joints, drivers -------------------------------------------------------------------
void Compiler::inputs(const YAML::Node& s) {
  for (const Entry& e : entries(s, "inputs")) {
    Context ctx(*this, e.line);
    declare(e, Kind::input);
    std::string unit;
    double lo = -std::numeric_limits<double>::infinity(), hi = std::numeric_limits<double>::infinity();
    if (e.value.IsScalar()) {
      unit = e.value.Scalar();
    } else if (e.value.IsMap()) {
      const Fields f = fields(e.value, "input '" + e.name + "'", {"unit", "range"});
      if (f.has("unit")) unit = scalar(f.get("unit"), "'unit' of input '" + e.name + "'", "a unit such as N or rad");
      if (f.has("range")) {
        const auto r = numbers(f.get("range"), "'range' of input '" + e.name + "'", 2);
        if (r.size() != 2 || !(r[0] <= r[1])) fail(f.get("range"), "'range' of input '" + e.name + "' must be [min, max] with min <= max");
        lo = r[0];
        hi = r[1];
      }
    } else if (!e.value.IsNull()) {
      fail(e.value, "input '" + e.name + "' must be its unit (a text such as N, rad, m/s) or {unit: ..., range: [min, max]}, got " + describe(e.value));
    }
    guard(e.line, [&] { return b_->add_input(e.name, unit, lo, hi); });
  }
}

void Compiler::joints(const YAML::Node& s) {
  static const Keys types = {"coincident", "revolute", "spherical", "point_on_line", "point_on_plane", "link",
                             "parallel", "perpendicular", "cylindrical", "prismatic", "universal"};
  for (const Entry& e : entries(s, "joints")) {
    Context ctx(*this, e.line);
    const std::string what = "joint '" + e.name + "'";
    const std::string type = type_of(e.value, what, types);
    label(e, what);
    const bool spatial_only = type == "spherical" || type == "cylindrical" || type == "universal";
    if (spatial_only && dim_ != 3)
      fail(e.value, what + ": a " + type + " joint exists in spatial models only" + (type == "spherical" ? " (planar: use revolute or coincident)" : ""));
    auto two_points = [&](const Fields& f) {
      const std::string pw = "'points' of " + what;
      const auto pl = list(need(f, "points", "[A, B]: the two points it joins, one of each body"), pw, 2, 2);
      const PointId a = point(pl[0], pw), b = point(pl[1], pw);
      if (a.index == b.index)
        fail(pl[1], what + ": joins point '" + pl[0].Scalar() + "' to itself (bodies that share a point need no joint)");
      return std::pair{a, b};
    };
    auto two_vectors = [&](const Fields& f, std::string_view key, const std::string& expected) {
      const std::string vw = "'" + std::string(key) + "' of " + what;
      const auto vl = list(need(f, key, expected), vw, 2, 2);
      const VectorId u = vector(vl[0], vw), v = vector(vl[1], vw);
      if (u.index == v.index) fail(vl[1], what + ": names unit vector '" + vl[0].Scalar() + "' twice (bodies that share a vector need no equation for it)");
      return std::pair{u, v};
    };
    const std::string& L = e.name;
    if (type == "coincident" || type == "spherical" || (type == "revolute" && dim_ == 2)) {
      const Fields f = fields(e.value, what, {"type", "points"});
      const auto [a, b] = two_points(f);
      guard(e.line, [&] { b_->add_coincident(L, a, b); });
    } else if (type == "revolute") {
      const Fields f = fields(e.value, what, {"type", "points", "vectors"});
      const auto [a, b] = two_points(f);
      const auto [u, v] = two_vectors(f, "vectors", "[u, v]: the axis of each body (a spatial revolute needs them)");
      guard(e.line, [&] { b_->add_revolute(L, a, b, u, v); });
    } else if (type == "point_on_line" || type == "point_on_plane") {
      const bool line_j = type == "point_on_line";
      const Fields f = fields(e.value, what, {"type", "point", line_j ? "direction" : "normal", "on"});
      const YAML::Node pn = need(f, "point", "the point that slides"), on_n = need(f, "on", line_j ? "a point of the line" : "a point of the plane");
      if (pn.IsScalar() && on_n.IsScalar() && pn.Scalar() == on_n.Scalar()) fail(on_n, what + ": 'point' and 'on' are the same point");
      const VecExpr p = location(pn, "'point' of " + what);
      const VecExpr on = location(on_n, "'on' of " + what);
      const VecExpr d = line_j ? direction(need(f, "direction", "the line's direction"), "'direction' of " + what)
                               : direction(need(f, "normal", "the plane's normal"), "'normal' of " + what);
      guard(e.line, [&] { line_j ? b_->add_point_on_line(L, p, on, d) : b_->add_point_on_plane(L, p, on, d); });
    } else if (type == "link") {
      const Fields f = fields(e.value, what, {"type", "points", "length", "slide"});
      const std::string pw = "'points' of " + what;
      const auto pl = list(need(f, "points", "[A, B]: its two ends (point names or body-fixed points {body: B, at: [x, y, z]})"), pw, 2, 2);
      const VecExpr a = location(pl[0], pw + " (first)"), b = location(pl[1], pw + " (second)");
      if (f.has("slide")) {
        // The second end slides along a unit vector by a coordinate of its own.
        const std::string sw = "'slide' of " + what;
        const Fields sf = fields(f.get("slide"), sw, {"along", "coordinate", "initial"});
        const VecExpr along = direction(need(sf, "along", "the unit vector the second end slides along"), "'along' of " + sw);
        const YAML::Node cn = need(sf, "coordinate", "the name of the slide's coordinate (m, from the second end's position)");
        const std::string cname = new_coordinate(cn, "'coordinate' of " + sw);
        const double r0 = sf.has("initial") ? number(sf.get("initial"), "'initial' of " + sw) : 0.0;
        const double len = f.has("length") ? number(f.get("length"), "'length' of " + what) : std::numeric_limits<double>::quiet_NaN();
        guard(e.line, [&] { b_->add_sliding_link(L, a, b, along, cname, r0, len, where_line(e.line)); });
        continue;
      }
      double len = (initial_value(b) - initial_value(a)).norm();
      if (f.has("length")) len = number(f.get("length"), "'length' of " + what);
      if (!(len > 1e-9)) fail(f.has("length") ? f.get("length") : e.value, what + ": a link needs a positive length (its ends coincide initially)");
      guard(e.line, [&] { b_->add_link(L, a, b, len); });
    } else if (type == "parallel" || type == "perpendicular") {
      const Fields f = fields(e.value, what, {"type", "directions"});
      const std::string dw = "'directions' of " + what;
      const auto dl = list(need(f, "directions", "[d1, d2]: one direction of each body"), dw, 2, 2);
      const VecExpr a = direction(dl[0], dw + " (first)"), b = direction(dl[1], dw + " (second)");
      guard(e.line, [&] { type == "parallel" ? b_->add_parallel(L, a, b) : b_->add_perpendicular(L, a, b); });
    } else if (type == "cylindrical" || type == "universal") {
      const Fields f = fields(e.value, what, {"type", "points", "vectors"});
      const auto [a, b] = two_points(f);
      const auto [u, v] = two_vectors(f, "vectors", type == "cylindrical" ? "[u, v]: the axis of each body"
                                                                          : "[u, v]: the perpendicular cross axes of each body");
      guard(e.line, [&] { type == "cylindrical" ? b_->add_cylindrical(L, a, u, b, v) : b_->add_universal(L, a, b, u, v); });
    } else {  // prismatic
      if (dim_ == 2) {
        const Fields f = fields(e.value, what, {"type", "points", "axis", "orientation"});
        const auto [a, b] = two_points(f);
        const VecExpr d = direction(need(f, "axis", "the sliding direction, of the first body"), "'axis' of " + what);
        const std::string ow = "'orientation' of " + what;
        const auto ol = list(need(f, "orientation", "[w1, w2]: a direction of each body, their angle stays constant"), ow, 2, 2);
        const VecExpr w1 = direction(ol[0], ow + " (first)"), w2 = direction(ol[1], ow + " (second)");
        guard(e.line, [&] { b_->add_prismatic(L, a, d, b, w1, w2); });
      } else {
        const Fields f = fields(e.value, what, {"type", "points", "vectors", "orientation"});
        const auto [a, b] = two_points(f);
        const auto [u1, u2] = two_vectors(f, "vectors", "[u1, u2]: the sliding axis of each body");
        const auto [v1, v2] = two_vectors(f, "orientation", "[v1, v2]: a unit vector of each body perpendicular to the axis; their angle stays constant");
        guard(e.line, [&] { b_->add_prismatic_spatial(L, a, u1, v1, b, u2, v2); });
      }
    }
  }
}

TimeFunction Compiler::time_function(const YAML::Node& n, const std::string& what) {
  static const Keys types = {"constant", "polynomial", "sine", "table", "input"};
  TimeFunction tf;
  if (n.IsScalar()) return TimeFunction::constant_value(number(n, what));
  if (!n.IsMap())
    fail(n, what + " must be a number (a constant) or a mapping with a 'type' (" + join(types) + "), got " + describe(n));
  const std::string type = type_of(n, what, types);
  if (type == "constant") {
    const Fields f = fields(n, what, {"type", "value"});
    return TimeFunction::constant_value(number(need(f, "value", "the constant value"), "'value' of " + what));
  }
  if (type == "polynomial") {
    const Fields f = fields(n, what, {"type", "coefficients"});
    tf.kind = TimeFunction::Kind::polynomial;
    tf.coeffs = numbers(need(f, "coefficients", "[a0, a1, ...]: a0 + a1 t + a2 t^2 ..."), "'coefficients' of " + what);
  } else if (type == "sine") {
    const Fields f = fields(n, what, {"type", "offset", "amplitude", "omega", "frequency", "phase"});
    tf.kind = TimeFunction::Kind::sine;
    tf.offset = opt_number(f, "offset", 0.0);
    tf.amplitude = number(need(f, "amplitude", "offset + amplitude sin(omega t + phase)"), "'amplitude' of " + what);
    if (f.has("omega") == f.has("frequency"))
      fail_line(f.line(), what + ": give either 'omega' (rad/s) or 'frequency' (Hz)");
    tf.omega = f.has("omega") ? number(f.get("omega"), "'omega' of " + what)
                              : 2.0 * std::numbers::pi * number(f.get("frequency"), "'frequency' of " + what);
    tf.phase = opt_number(f, "phase", 0.0);
  } else if (type == "table") {
    const Fields f = fields(n, what, {"type", "times", "values"});
    tf.kind = TimeFunction::Kind::table;
    const YAML::Node tn = need(f, "times", "[t0, t1, ...] in s, increasing");
    tf.times = numbers(tn, "'times' of " + what, 2);
    const YAML::Node vn = need(f, "values", "one value per time");
    tf.values = numbers(vn, "'values' of " + what, 2);
    if (tf.values.size() != tf.times.size())
      fail(vn, what + ": " + std::to_string(tf.times.size()) + " times but " + std::to_string(tf.values.size()) + " values");
    for (std::size_t k = 1; k < tf.times.size(); ++k)
      if (!(tf.times[k] > tf.times[k - 1]))
        fail(tn[k], what + ": 'times' must increase strictly (item " + std::to_string(k + 1) + ")");
  } else {
    const Fields f = fields(n, what, {"type", "input", "scale"});
    tf.kind = TimeFunction::Kind::input;
    tf.input = input(need(f, "input", "the input's name"), "'input' of " + what);
    tf.scale = opt_number(f, "scale", 1.0);
  }
  return tf;
}

void Compiler::drivers(const YAML::Node& s) {
  for (const Entry& entry : entries(s, "drivers", false)) {
    Context ctx(*this, entry.line);
    const std::string what = "driver '" + entry.name + "'";
    const auto [e, on] = switchable(entry, what);
    const CoordId c = coord_named(e.key, e.name, what);  // a switched-off driver still names a coordinate
    if (!on) continue;
    const TimeFunction f = time_function(e.value, "the function of " + what);
    guard(e.line, [&] { b_->add_driver("driver " + e.name, c, f); });
  }
}

// ---- forces ----------------------------------------------------------------------------------
std::optional<Table> Compiler::table(const Fields& f, std::string_view key) {
  if (!f.has(key)) return std::nullopt;
  const YAML::Node n = f.get(key);
  const std::string what = "'" + std::string(key) + "' of " + f.what();
  Table t;
  if (n.IsMap()) {
    const Fields tf = fields(n, what, {"x", "y"});
    const YAML::Node xn = need(tf, "x", "the abscissae, increasing");
    t.x = numbers(xn, "'x' of " + what, 2);
    const YAML::Node yn = need(tf, "y", "one force per x");
    t.y = numbers(yn, "'y' of " + what, 2);
    if (t.x.size() != t.y.size())
      fail(yn, what + ": " + std::to_string(t.x.size()) + " x values but " + std::to_string(t.y.size()) + " y values");
    for (std::size_t k = 1; k < t.x.size(); ++k)
      if (!(t.x[k] > t.x[k - 1])) fail(xn[k], what + ": 'x' must increase strictly (item " + std::to_string(k + 1) + ")");
  } else if (n.IsSequence()) {
    for (const YAML::Node& pt : list(n, what, 2)) {
      const std::vector<double> xy = numbers(pt, what + " (a point [x, y])", 2);
      if (xy.size() != 2) fail(pt, what + ": each point is [x, y], got " + describe(pt));
      if (!t.x.empty() && !(xy[0] > t.x.back())) fail(pt, what + ": x must increase strictly");
      t.x.push_back(xy[0]);
      t.y.push_back(xy[1]);
    }
  } else {
    fail(n, what + " must be {x: [...], y: [...]} or a list of [x, y] points, got " + describe(n));
  }
  return t;
}

// Input names per component: a list of `count` (name or ~), or {x: name, ...}.
std::array<int, 3> Compiler::load_inputs(const YAML::Node& n, const std::string& what, int count, int first_axis) {
  std::array<int, 3> in = {-1, -1, -1};
  if (!n.IsDefined()) return in;
  static const char* ax[] = {"x", "y", "z"};
  if (count == 1 && n.IsScalar()) {
    in[first_axis] = input(n, what);
    return in;
  }
  if (n.IsMap()) {
    Keys allowed;
    for (int k = 0; k < count; ++k) allowed.push_back(ax[first_axis + k]);
    const Fields f = fields(n, what, allowed);
    for (int k = 0; k < count; ++k)
      if (f.has(ax[first_axis + k])) in[first_axis + k] = input(f.get(ax[first_axis + k]), what + " (" + ax[first_axis + k] + ")");
    return in;
  }
  const auto items = list(n, what, static_cast<std::size_t>(count), static_cast<std::size_t>(count));
  for (int k = 0; k < count; ++k)
    if (!items[k].IsNull()) in[first_axis + k] = input(items[k], what + " (" + ax[first_axis + k] + ")");
  return in;
}

void Compiler::forces(const YAML::Node& s) {
  static const Keys types = {"spring_damper", "coordinate_spring_damper", "bushing", "friction",
                             "hard_stop",     "point_load",               "body_torque", "wheel",
                             "speed_control", "engine_gearbox",           "brake"};
  for (const Entry& entry : entries(s, "forces")) {
    Context ctx(*this, entry.line);
    const std::string what = "force '" + entry.name + "'";
    const auto [e, on] = switchable(entry, what);
    const std::string type = type_of(e.value, what, types);
    label(e, what);
    if (!on) continue;
    if (type == "wheel") {
      wheel(e, what);
      continue;
    }
    if (type == "speed_control") {
      const Fields f = fields(e.value, what, {"type", "coordinates", "rate", "gain"});
      std::vector<CoordId> cs;
      for (const YAML::Node& item : list(need(f, "coordinates", "the wheel spin angles it drives"), "'coordinates' of " + what, 1))
        cs.push_back(coord(item, "'coordinates' of " + what));
      const TimeFunction rate = time_function(need(f, "rate", "the commanded spin rate, rad/s (a number, a time function or {type: input, input: NAME})"),
                                              "'rate' of " + what);
      const double gain = number_min(need(f, "gain", "N m s/rad"), "'gain' of " + what, 0.0, true);
      guard(e.line, [&] { twin::models::add_speed_control(*b_, e.name, cs, rate, gain); });
      continue;
    }
    if (type == "engine_gearbox") {
      const Fields f = fields(e.value, what, {"type", "coordinates", "throttle", "full_load", "drag", "idle_speed", "gear_ratios",
                                              "final_drive", "efficiency", "upshift_speed", "downshift_speed"});
      std::vector<CoordId> cs;
      for (const YAML::Node& item : list(need(f, "coordinates", "the spin angles of the driven wheels (an open differential between them)"), "'coordinates' of " + what, 1))
        cs.push_back(coord(item, "'coordinates' of " + what));
      twin::models::EngineGearboxSpec sp;
      sp.throttle = time_function(need(f, "throttle", "0..1 (a number, a time function or {type: input, input: NAME})"), "'throttle' of " + what);
      need(f, "full_load", "a table engine speed (rad/s) -> full-throttle torque (N m)");
      sp.full_load = *table(f, "full_load");
      need(f, "drag", "a table engine speed (rad/s) -> closed-throttle drag torque (N m, >= 0)");
      sp.drag = *table(f, "drag");
      sp.idle_speed = number_min(need(f, "idle_speed", "rad/s"), "'idle_speed' of " + what, 0.0, true);
      sp.gear_ratios = numbers(need(f, "gear_ratios", "[first, second, ...]: decreasing"), "'gear_ratios' of " + what);
      sp.final_drive = number_min(need(f, "final_drive", "the differential's ratio"), "'final_drive' of " + what, 0.0, true);
      sp.efficiency = opt_number(f, "efficiency", 1.0, 0.0);
      sp.upshift_speed = number_min(need(f, "upshift_speed", "engine rad/s"), "'upshift_speed' of " + what, 0.0, true);
      sp.downshift_speed = number_min(need(f, "downshift_speed", "engine rad/s"), "'downshift_speed' of " + what, 0.0, true);
      guard(e.line, [&] { twin::models::add_engine_gearbox(*b_, e.name, cs, sp); });
      continue;
    }
    if (type == "brake") {
      const Fields f = fields(e.value, what, {"type", "coordinate", "pressure", "gain", "stiffness", "damping"});
      const CoordId c = coord(need(f, "coordinate", "the wheel spin angle it brakes"), "'coordinate' of " + what);
      twin::models::BrakeSpec sp;
      sp.pressure = time_function(need(f, "pressure", "the brake line pressure (a number, a time function or {type: input, input: NAME})"), "'pressure' of " + what);
      sp.gain = number_min(need(f, "gain", "N m of friction torque per unit of pressure"), "'gain' of " + what, 0.0, true);
      sp.stiffness = number_min(need(f, "stiffness", "N m/rad, the pads' hold while the disc sticks"), "'stiffness' of " + what, 0.0, true);
      sp.damping = opt_number(f, "damping", 0.0, 0.0);
      guard(e.line, [&] { twin::models::add_brake(*b_, e.name, c, sp); });
      continue;
    }
    const std::string& L = e.name;
    auto spring_spec = [&](const Fields& f) {
      SpringDamperSpec sp;
      sp.stiffness = opt_number(f, "stiffness", 0.0, 0.0);
      sp.damping = opt_number(f, "damping", 0.0, 0.0);
      if (f.has("free_length")) sp.free_length = number(f.get("free_length"), "'free_length' of " + what);
      sp.preload = opt_number(f, "preload", 0.0);
      sp.force_of_deflection = table(f, "force_of_deflection");
      sp.force_of_rate = table(f, "force_of_rate");
      return sp;
    };
    auto two_locations = [&](const Fields& f) {
      const std::string pw = "'points' of " + what;
      const auto pl = list(need(f, "points", "[a, b]: the two points it acts between"), pw, 2, 2);
      return std::pair{location(pl[0], pw + " (first)"), location(pl[1], pw + " (second)")};
    };
    if (type == "spring_damper") {
      const Fields f = fields(e.value, what, {"type", "points", "stiffness", "damping", "free_length", "preload",
                                              "force_of_deflection", "force_of_rate"});
      const auto [a, p] = two_locations(f);
      const SpringDamperSpec sp = spring_spec(f);
      guard(e.line, [&] { twin::mbs::add_spring_damper(*b_, L, a, p, sp); });
    } else if (type == "coordinate_spring_damper") {
      const Fields f = fields(e.value, what, {"type", "coordinate", "stiffness", "damping", "free_length", "preload",
                                              "force_of_deflection", "force_of_rate"});
      const CoordId c = coord(need(f, "coordinate", "the coordinate it acts on"), "'coordinate' of " + what);
      SpringDamperSpec sp = spring_spec(f);
      if (!f.has("free_length")) sp.free_length = initial_of(c);
      guard(e.line, [&] { twin::mbs::add_coordinate_spring_damper(*b_, L, c, sp); });
    } else if (type == "bushing") {
      const Fields f = fields(e.value, what, {"type", "points", "stiffness", "damping"});
      const auto [a, p] = two_locations(f);
      BushingSpec sp;
      if (f.has("stiffness")) sp.stiffness = per_axis(f.get("stiffness"), "'stiffness' of " + what);
      if (f.has("damping")) sp.damping = per_axis(f.get("damping"), "'damping' of " + what);
      guard(e.line, [&] { twin::mbs::add_bushing(*b_, L, a, p, sp); });
    } else if (type == "friction") {
      const Fields f = fields(e.value, what, {"type", "coordinate", "coulomb", "static_peak", "stribeck_velocity", "viscous",
                                              "smoothing_velocity"});
      const CoordId c = coord(need(f, "coordinate", "the relative angle or distance it acts on"), "'coordinate' of " + what);
      FrictionSpec sp;
      sp.coulomb = opt_number(f, "coulomb", sp.coulomb, 0.0);
      sp.static_peak = opt_number(f, "static_peak", sp.static_peak, 0.0);
      sp.stribeck_velocity = opt_number(f, "stribeck_velocity", sp.stribeck_velocity, 0.0, true);
      sp.viscous = opt_number(f, "viscous", sp.viscous, 0.0);
      sp.smoothing_velocity = opt_number(f, "smoothing_velocity", sp.smoothing_velocity, 0.0, true);
      guard(e.line, [&] { twin::mbs::add_joint_friction(*b_, L, c, sp); });
    } else if (type == "hard_stop") {
      const Fields f = fields(e.value, what, {"type", "coordinate", "lower", "upper", "stiffness", "damping"});
      const CoordId c = coord(need(f, "coordinate", "the coordinate it limits"), "'coordinate' of " + what);
      HardStopSpec sp;
      if (!f.has("lower") && !f.has("upper")) fail_line(f.line(), what + ": give 'lower', 'upper' or both");
      sp.lower = opt_number(f, "lower", sp.lower);
      sp.upper = opt_number(f, "upper", sp.upper);
      if (!(sp.lower <= sp.upper)) fail(f.get("upper"), what + ": 'lower' must not exceed 'upper'");
      sp.stiffness = number_min(need(f, "stiffness", "N/m or N m/rad"), "'stiffness' of " + what, 0.0, true);
      sp.damping = opt_number(f, "damping", 0.0, 0.0);
      guard(e.line, [&] { twin::mbs::add_hard_stop(*b_, L, c, sp); });
    } else if (type == "point_load") {
      const Fields f = fields(e.value, what, {"type", "point", "inputs", "constant"});
      const VecExpr p = location(need(f, "point", "where the force acts"), "'point' of " + what);
      if (!f.has("inputs") && !f.has("constant")) fail_line(f.line(), what + ": give 'inputs', 'constant' or both");
      const auto in = load_inputs(f.get("inputs"), "'inputs' of " + what, dim_, 0);
      const Vec3 k = f.has("constant") ? vec(f.get("constant"), "'constant' of " + what) : Vec3::Zero();
      guard(e.line, [&] { twin::mbs::add_point_load(*b_, L, p, in, k); });
    } else {  // body_torque
      const Fields f = fields(e.value, what, {"type", "body", "inputs", "constant"});
      const int bi = body(need(f, "body", "the body it acts on"), "'body' of " + what);
      if (!f.has("inputs") && !f.has("constant")) fail_line(f.line(), what + ": give 'inputs', 'constant' or both");
      const int count = dim_ == 2 ? 1 : 3, first = dim_ == 2 ? 2 : 0;
      const auto in = load_inputs(f.get("inputs"), "'inputs' of " + what, count, first);
      Vec3 k = Vec3::Zero();
      if (f.has("constant")) {
        const YAML::Node cn = f.get("constant");
        if (dim_ == 2 && cn.IsSequence() && cn.size() == 1) k.z() = number(cn[0], "'constant' of " + what);
        else if (dim_ == 2) k.z() = number(cn, "'constant' of " + what + " (planar: N m about z)");
        else k = vec(cn, "'constant' of " + what);
      }
      guard(e.line, [&] { twin::mbs::add_body_torque(*b_, L, bi, in, k); });
    }
  }
}

std::pair<Entry, bool> Compiler::switchable(const Entry& e, const std::string& what) {
  if (!e.value.IsMap() || !e.value["enabled"]) return {e, true};
  const YAML::Node en = e.value["enabled"];
  const std::string v = scalar(en, "'enabled' of " + what, "true or false");
  if (v != "true" && v != "false") fail(en, what + ": 'enabled' must be true or false, got '" + v + "'");
  Entry copy = e;
  copy.value = YAML::Clone(e.value);
  copy.value.remove("enabled");
  return {copy, v == "true"};
}

// ---- road, tires, wheels ---------------------------------------------------------------------
std::string Compiler::relative_file(const YAML::Node& n, const std::string& what) {
  const std::string f = scalar(n, what, "a file name (relative to the model file)");
  if (f.empty()) fail(n, what + " must not be empty");
  const std::filesystem::path p(f);
  if (p.is_absolute()) return f;
  return (std::filesystem::path(file_).parent_path() / p).string();
}

void Compiler::road(const YAML::Node& s) {
  namespace rd = twin::road;
  if (!s.IsDefined() || s.IsNull()) {
    road_ = std::make_shared<rd::FlatSurface>();
    return;
  }
  static const Keys types = {"flat", "profile", "scooter_track", "crg", "mesh", "iso8608", "terrain"};
  const std::string what = "'road'";
  Context ctx(*this, line(s));
  const std::string type = type_of(s, what, types);
  auto build = [&](auto&& f) {
    try {
      road_ = f();
    } catch (const rd::RoadError& e) {
      rethrow(line(s), std::string("road: ") + e.what());
    }
  };
  if (type == "terrain") {
    fields(s, what, {"type", "map_id"});
    if (!terrain_)
      fail(s, "road: type terrain is the road mesh of twin/terrain/mesh, which twin-observer waits for; without it give "
              "the mesh itself: --set 'road={type: mesh, file: FILE.obj}'");
    road_ = terrain_;
    return;
  }
  if (type == "flat") {
    const Fields f = fields(s, what, {"type", "z0", "slope", "bank", "mu"});
    rd::FlatParams p;
    p.z0 = opt_number(f, "z0", 0.0);
    p.slope = opt_number(f, "slope", 0.0);
    p.bank = opt_number(f, "bank", 0.0);
    p.mu = opt_number(f, "mu", 1.0, 0.0);
    build([&] { return std::make_shared<rd::FlatSurface>(p); });
  } else if (type == "profile") {
    const Fields f = fields(s, what, {"type", "x", "z", "mu"});
    const auto x = numbers(need(f, "x", "the stations, m, increasing"), "'x' of the road", 2);
    const auto z = numbers(need(f, "z", "the heights, m, one per station"), "'z' of the road", 2);
    if (x.size() != z.size()) fail(f.get("z"), "road: 'z' has " + std::to_string(z.size()) + " values for " + std::to_string(x.size()) + " stations");
    const double mu = opt_number(f, "mu", 1.0, 0.0);
    build([&] { return std::make_shared<rd::ProfileSurface>(x, z, mu); });
  } else if (type == "scooter_track") {
    const Fields f = fields(s, what, {"type", "count", "height", "plateau_length", "pitch", "edge_length", "edge",
                                      "first_step_x", "x_start", "x_end", "mu"});
    rd::ScooterTrackParams p;
    if (f.has("count")) p.count = integer(f.get("count"), "'count' of the road");
    p.height = opt_number(f, "height", p.height);
    p.plateau_length = opt_number(f, "plateau_length", p.plateau_length, 0.0);
    p.pitch = opt_number(f, "pitch", p.pitch, 0.0, true);
    p.edge_length = opt_number(f, "edge_length", p.edge_length, 0.0, true);
    if (f.has("edge")) {
      const std::string e = scalar(f.get("edge"), "'edge' of the road", "sharp or rounded");
      if (e != "sharp" && e != "rounded") fail(f.get("edge"), "road: 'edge' must be sharp or rounded, got '" + e + "'");
      p.edge = e == "sharp" ? rd::EdgeShape::sharp : rd::EdgeShape::rounded;
    }
    p.first_step_x = opt_number(f, "first_step_x", p.first_step_x);
    p.x_start = opt_number(f, "x_start", p.x_start);
    p.x_end = opt_number(f, "x_end", p.x_end);
    p.mu = opt_number(f, "mu", p.mu, 0.0);
    build([&] { return std::make_shared<rd::ProfileSurface>(rd::make_scooter_track(p)); });
  } else if (type == "crg") {
    const Fields f = fields(s, what, {"type", "file"});
    const std::string path = relative_file(need(f, "file", "the OpenCRG file"), "'file' of the road");
    build([&] { return std::make_shared<rd::CrgSurface>(rd::CrgSurface::load(path)); });
  } else if (type == "mesh") {
    const Fields f = fields(s, what, {"type", "file"});
    const std::string path = relative_file(need(f, "file", "an .obj or .ply triangle mesh"), "'file' of the road");
    const std::string ext = std::filesystem::path(path).extension().string();
    if (ext != ".obj" && ext != ".ply") fail(f.get("file"), "road: a mesh file must be .obj or .ply, got '" + path + "'");
    build([&] { return std::make_shared<rd::MeshSurface>(ext == ".obj" ? rd::load_obj(path) : rd::load_ply(path)); });
  } else {  // iso8608
    const Fields f = fields(s, what, {"type", "class", "waviness", "seed", "length", "dx", "x0", "mu"});
    rd::Iso8608Params p;
    if (f.has("class")) {
      const std::string c = scalar(f.get("class"), "'class' of the road", "A to H");
      if (c.size() != 1 || c[0] < 'A' || c[0] > 'H') fail(f.get("class"), "road: 'class' must be one of A to H, got '" + c + "'");
      p.road_class = static_cast<rd::RoadClass>(c[0] - 'A');
    }
    p.waviness = opt_number(f, "waviness", p.waviness, 0.0, true);
    if (f.has("seed")) p.seed = static_cast<std::uint64_t>(integer(f.get("seed"), "'seed' of the road"));
    p.length = opt_number(f, "length", p.length, 0.0, true);
    p.dx = opt_number(f, "dx", p.dx, 0.0, true);
    p.x0 = opt_number(f, "x0", p.x0);
    p.mu = opt_number(f, "mu", p.mu, 0.0);
    build([&] { return std::make_shared<rd::Iso8608Surface>(p); });
  }
}

void Compiler::tires(const YAML::Node& s) {
  for (const Entry& e : entries(s, "tires")) {
    Context ctx(*this, e.line);
    const std::string what = "tire '" + e.name + "'";
    const std::string type = type_of(e.value, what, {"magic_formula", "tmeasy"});
    const Fields f = fields(e.value, what, {"type", "file"});
    const std::string path = relative_file(need(f, "file", type == "magic_formula" ? "a .tir property file" : "a TMeasy YAML file"),
                                           "'file' of " + what);
    twin::models::TireLaw law;
    try {
      if (type == "magic_formula")
        law.magic_formula = std::make_shared<twin::tire::MagicFormula>(twin::tire::load_magic_formula(path));
      else
        law.tmeasy = std::make_shared<twin::tire::TmeasyModel>(twin::tire::load_tmeasy(path));
    } catch (const std::exception& ex) {
      rethrow(e.line, what + ": " + ex.what());
    }
    tires_[e.name] = law;
  }
}

void Compiler::wheel(const Entry& e, const std::string& what) {
  const bool planar = dim_ == 2;
  const Fields f = planar ? fields(e.value, what, {"type", "centre", "rim", "radius", "stiffness", "damping", "tire",
                                                   "rolling_resistance", "road_y", "contact"})
                          : fields(e.value, what, {"type", "centre", "axle", "rim", "rotor", "radius", "stiffness", "damping",
                                                   "tire", "rolling_resistance", "contact", "sphere_radius", "sphere_angle",
                                                   "sphere_track"});
  const PointId c = point(need(f, "centre", "the wheel centre, a point of the wheel body"), "'centre' of " + what);
  std::optional<PointId> r;
  std::optional<VectorId> axle, rim;
  std::optional<twin::models::RotorSpin> rotor;
  if (planar) {
    r = point(need(f, "rim", "a point of the wheel body off its centre (gives the spin)"), "'rim' of " + what);
  } else {
    axle = vector(need(f, "axle", "the wheel's unit vector along its axle, pointing left"), "'axle' of " + what);
    if (f.has("rotor") == f.has("rim"))
      fail(e.value, what + ": give its spin by 'rotor' (a body of type rotor) or by 'rim' (a unit vector of the wheel body perpendicular to the axle), one of them");
    if (f.has("rotor")) {
      const YAML::Node rn = f.get("rotor");
      const std::string name = scalar(rn, "'rotor' of " + what, "a body of type rotor");
      const auto it = rotors_.find(name);
      if (it == rotors_.end()) unknown(rn, "'rotor' of " + what, name, Kind::rotor, "a body of type rotor under 'bodies'");
      rotor = it->second;
    } else {
      rim = vector(f.get("rim"), "'rim' of " + what);
    }
  }
  twin::models::WheelSpec sp;
  sp.radius = number_min(need(f, "radius", "m, unloaded"), "'radius' of " + what, 0.0, true);
  sp.stiffness = number_min(need(f, "stiffness", "N/m, radial"), "'stiffness' of " + what, 0.0, true);
  sp.damping = opt_number(f, "damping", 0.0, 0.0);
  sp.rolling_resistance = opt_number(f, "rolling_resistance", 0.0, 0.0);
  sp.road_y = opt_number(f, "road_y", 0.0);
  if (f.has("contact")) {
    const std::string known = planar ? "ring or point" : "ring (the tangent plane under the centre) or four_spheres (a mesh road)";
    const std::string c = scalar(f.get("contact"), "'contact' of " + what, known);
    if (planar ? (c != "ring" && c != "point") : (c != "ring" && c != "four_spheres"))
      fail(f.get("contact"), what + ": 'contact' must be " + known + ", got '" + c + "'");
    sp.contact = c == "ring" ? twin::models::Contact::ring : c == "point" ? twin::models::Contact::point : twin::models::Contact::four_spheres;
    if (c == "four_spheres" && !std::dynamic_pointer_cast<const twin::road::MeshSurface>(road_))
      fail(f.get("contact"), what + ": four_spheres contact needs a triangle-mesh road (road: {type: mesh, file: ...})");
  }
  if (!planar) {
    sp.sphere_radius = opt_number(f, "sphere_radius", 0.0, 0.0);
    sp.sphere_angle = opt_number(f, "sphere_angle", sp.sphere_angle, 0.0);
    sp.sphere_track = opt_number(f, "sphere_track", 0.0, 0.0);
  }
  sp.road = road_;
  if (f.has("tire")) {
    const std::string t = scalar(f.get("tire"), "'tire' of " + what, "a tire declared under 'tires'");
    const auto it = tires_.find(t);
    if (it == tires_.end()) {
      std::vector<std::string> names;
      for (const auto& [n, l] : tires_) names.push_back(n);
      fail(f.get("tire"), what + ": unknown tire '" + t + "' (tires: " + (names.empty() ? std::string("none declared") : join_names(names)) + ")");
    }
    sp.tire = it->second;
  }
  if (!planar) {
    guard(e.line, [&] {
      if (rotor)
        twin::models::add_spatial_wheel(*b_, e.name, c, *axle, *rotor, sp);
      else
        twin::models::add_spatial_wheel(*b_, e.name, c, *axle, *rim, sp);
    });
    return;
  }
  // The ring must not start buried in the road: a wheel whose centre is below the surface
  // would be pushed the wrong way.
  const Vec3 pc = b_->point(c).position;
  const auto contact = [&] {
    try {
      return twin::models::ring_contact(*road_, sp.road_y, pc.x(), pc.y(), sp.radius, e.name, sp.contact);
    } catch (const std::exception& ex) {
      rethrow(e.line, what + ": at the initial position: " + ex.what());
    }
  }();
  if (contact.touching && contact.distance < 0.5 * sp.radius)
    fail_line(e.line, what + ": the wheel centre starts " + fmt(contact.distance) + " m from the road, less than half its radius " + fmt(sp.radius) + " m: check its position");
  guard(e.line, [&] { twin::models::add_planar_wheel(*b_, e.name, c, *r, sp); });
}

// ---- outputs, initial conditions, solver ---------------------------------------------------
void Compiler::add_output(const YAML::Node& at, const std::string& name, const YAML::Node& value, bool check_name) {
  const int l = line(at);
  if (check_name) check_identifier(at, name, "outputs");
  if (auto [p, fresh] = output_names_.try_emplace(name, l); !fresh)
    fail(at, "duplicate output '" + name + "' (first at line " + std::to_string(p->second) + ")");
  const std::string what = "output '" + name + "'";
  if (value.IsMap()) {
    // {body: B, at: [..]} or {point: P} or {coordinate: c}, each with an optional
    // quantity: position (default; a coordinate's value), velocity or acceleration.
    if (!value["quantity"] && !value["point"] && !value["coordinate"]) {
      const VecExpr e = location(value, what);
      guard(l, [&] { b_->add_point_output(name, e); });
      return;
    }
    const Fields f = fields(value, what, {"body", "at", "point", "coordinate", "quantity"});
    int derivative = 0;
    if (f.has("quantity")) {
      const std::string q = scalar(f.get("quantity"), "'quantity' of " + what, "position, velocity or acceleration");
      if (q != "position" && q != "velocity" && q != "acceleration")
        fail(f.get("quantity"), what + ": 'quantity' must be position, velocity or acceleration, got '" + q + "'");
      derivative = q == "position" ? 0 : q == "velocity" ? 1 : 2;
    }
    const int forms = int(f.has("point")) + int(f.has("coordinate")) + int(f.has("body") || f.has("at"));
    if (forms != 1) fail(value, what + ": give one of {point: P}, {coordinate: c} or {body: B, at: [..]}");
    if (f.has("coordinate")) {
      const std::string cs = scalar(f.get("coordinate"), "'coordinate' of " + what, "a coordinate name");
      const CoordId c = coord_named(f.get("coordinate"), cs, what);
      guard(l, [&] { b_->add_coordinate_output(name, c, derivative); });
      return;
    }
    VecExpr e;
    if (f.has("point")) {
      e = VecExpr::point(point(f.get("point"), "'point' of " + what));
    } else {
      const int bi = body(need(f, "body", "the body the point is fixed to"), "'body' of " + what);
      const Vec3 at = vec(need(f, "at", "its world position in the initial configuration"), "'at' of " + what);
      e = guard(l, [&] { return b_->body_point(bi, at); });
    }
    guard(l, [&] { b_->add_point_output(name, e, derivative); });
    return;
  }
  const std::string s = scalar(value, what, "a point name, a coordinate name or {body: B, at: [..]}");
  if (auto p = b_->find_point(s); p && s.find('.') == std::string::npos) {
    guard(l, [&] { b_->add_point_output(name, VecExpr::point(*p)); });
    return;
  }
  if (s.find('.') == std::string::npos && names_.count(s) == 0)
    fail(value, what + ": unknown point or coordinate '" + s + "' (points: " + join_names(lists_[Kind::point]) +
                    "; coordinates: " + join_names(lists_[Kind::coordinate]) + ", or P.x...)");
  const CoordId c = coord_named(value, s, what);
  guard(l, [&] { b_->add_coordinate_output(name, c); });
}

void Compiler::outputs(const YAML::Node& s) {
  if (!s.IsDefined() || s.IsNull()) return;
  if (s.IsSequence()) {
    for (const YAML::Node& item : s) {
      Context ctx(*this, line(item));
      const std::string name = scalar(item, "an item of 'outputs'", "a point or coordinate name (use the mapping form for body-fixed points)");
      add_output(item, name, item, false);
    }
    return;
  }
  if (!s.IsMap()) fail(s, "'outputs' must be a mapping of output names to what they show, or a list of point and coordinate names, got " + describe(s));
  for (auto it = s.begin(); it != s.end(); ++it) {
    const YAML::Node k = it->first;
    Context ctx(*this, line(k));
    const std::string name = scalar(k, "an output name", "a plain name");
    add_output(k, name, it->second, true);
  }
}

std::vector<CoordId> Compiler::coords_of(const YAML::Node& n, const std::string& what) {
  const std::string s = scalar(n, what, "a coordinate, point or unit vector name");
  std::vector<CoordId> out;
  if (s.find('.') == std::string::npos) {
    if (auto p = b_->find_point(s)) {
      if (b_->point(*p).fixed) fail(n, what + ": point '" + s + "' is fixed: it has no coordinates");
      for (int k = 0; k < dim_; ++k) out.push_back(b_->point_coord(*p, k));
      return out;
    }
    if (auto u = b_->find_vector(s)) {
      if (b_->vector(*u).fixed) fail(n, what + ": unit vector '" + s + "' is fixed: it has no coordinates");
      for (int k = 0; k < 3; ++k) out.push_back(b_->vector_coord(*u, k));
      return out;
    }
  }
  out.push_back(coord_named(n, s, what));
  return out;
}

void Compiler::initial(const YAML::Node& s) {
  if (!s.IsDefined() || s.IsNull()) return;
  const Fields f = fields(s, "'initial'", {"given", "velocities"});
  if (f.has("given")) {
    std::set<int> seen;
    for (const YAML::Node& item : list(f.get("given"), "'given' of 'initial'", 0)) {
      for (CoordId c : coords_of(item, "'given' of 'initial'")) {
        if (!seen.insert(c.index).second) fail(item, "'given' of 'initial': coordinate of '" + item.Scalar() + "' is listed twice");
        b_->set_initial_position(c, initial_of(c), true);
      }
    }
  }
  if (f.has("velocities")) {
    const YAML::Node v = f.get("velocities");
    if (!v.IsMap()) fail(v, "'velocities' of 'initial' must map coordinate names to velocities (B0.x: 1.0), got " + describe(v));
    std::set<int> seen;
    for (auto it = v.begin(); it != v.end(); ++it) {
      const YAML::Node k = it->first, val = it->second;
      Context ctx(*this, line(k));
      const std::string what = "initial velocity of '" + (k.IsScalar() ? k.Scalar() : std::string("?")) + "'";
      const std::vector<CoordId> cs = coords_of(k, "'velocities' of 'initial'");
      std::vector<double> vals;
      if (cs.size() == 1 && b_->find_coord(k.Scalar())) {
        vals = {number(val, what)};
      } else {
        const Vec3 w = vec(val, what, static_cast<int>(cs.size()));
        for (std::size_t j = 0; j < cs.size(); ++j) vals.push_back(w[static_cast<Eigen::Index>(j)]);
      }
      for (std::size_t j = 0; j < cs.size(); ++j) {
        if (!seen.insert(cs[j].index).second) fail(k, what + ": that coordinate's velocity is given twice");
        b_->set_initial_velocity(cs[j], vals[j]);
      }
    }
  }
}

void Compiler::solver(const YAML::Node& s) {
  if (!s.IsDefined() || s.IsNull()) return;
  const Fields f = fields(s, "'solver'", {"formulation", "dt", "alpha", "tolerance", "max_iterations", "penalty_xi",
                                          "penalty_omega", "independent", "full_newton", "penalty_ratio"});
  auto& st = b_->solver();
  if (f.has("formulation")) {
    const YAML::Node n = f.get("formulation");
    const std::string v = scalar(n, "'formulation' of 'solver'", "ali3p, matrixr or penalty");
    if (v != "ali3p" && v != "matrixr" && v != "penalty")
      fail(n, "unknown formulation '" + v + "' in 'solver' (known: ali3p, matrixr, penalty)");
    st.formulation = v;
  }
  st.dt = opt_number(f, "dt", st.dt, 0.0, true);
  st.alpha = opt_number(f, "alpha", st.alpha, 0.0);
  st.tolerance = opt_number(f, "tolerance", st.tolerance, 0.0, true);
  if (f.has("max_iterations")) {
    st.max_iterations = integer(f.get("max_iterations"), "'max_iterations' of 'solver'");
    if (st.max_iterations < 1) fail(f.get("max_iterations"), "'max_iterations' of 'solver' must be >= 1");
  }
  st.penalty_xi = opt_number(f, "penalty_xi", st.penalty_xi, 0.0);
  st.penalty_omega = opt_number(f, "penalty_omega", st.penalty_omega, 0.0, true);
  st.penalty_ratio = opt_number(f, "penalty_ratio", st.penalty_ratio, 0.0, true);
  if (f.has("full_newton")) {
    const std::string v = scalar(f.get("full_newton"), "'full_newton' of 'solver'", "true or false");
    if (v != "true" && v != "false") fail(f.get("full_newton"), "'full_newton' of 'solver' must be true or false, got '" + v + "'");
    st.full_newton = v == "true";
  }
  if (f.has("independent")) {
    std::vector<CoordId> z;
    std::set<int> seen;
    for (const YAML::Node& item : list(f.get("independent"), "'independent' of 'solver'", 1)) {
      const CoordId c = coord(item, "'independent' of 'solver'");
      if (!seen.insert(c.index).second) fail(item, "'independent' of 'solver': '" + item.Scalar() + "' is listed twice");
      z.push_back(c);
    }
    b_->set_independent(z);
  }
}

}  // namespace

namespace {

// Sets one PATH=VALUE override in the YAML tree (see model_file.hpp).
void apply_override(YAML::Node root, const std::string& item, const std::string& source_name) {
  const auto fail = [&](const std::string& msg) {
    throw ModelError(source_name + ": override '" + item + "': " + msg);
  };
  const auto eq = item.find('=');
  if (eq == std::string::npos || eq == 0) fail("expected PATH=VALUE, e.g. forces.fork_spring.stiffness=120e3");
  const std::string path = item.substr(0, eq);
  YAML::Node value;
  try {
    value = YAML::Load(item.substr(eq + 1));
  } catch (const YAML::Exception& e) {
    fail("the value is not YAML: " + e.msg);
  }
  std::vector<std::string> keys;
  for (std::size_t a = 0;;) {
    const auto b = path.find('.', a);
    keys.push_back(path.substr(a, b == std::string::npos ? std::string::npos : b - a));
    if (keys.back().empty()) fail("empty key in the path");
    if (b == std::string::npos) break;
    a = b + 1;
  }
  // (yaml-cpp: Node::operator= assigns the value into the referenced node; reset()
  // rebinds the handle, which is what walking down the tree needs.)
  YAML::Node node;
  node.reset(root);
  std::string walked;
  for (std::size_t i = 0; i + 1 < keys.size(); ++i) {
    walked += (i ? "." : "") + keys[i];
    if (!node.IsMap() || !node[keys[i]]) fail("no mapping '" + walked + "' in the model file");
    node.reset(node[keys[i]]);
  }
  if (!node.IsMap()) fail("'" + walked + "' is not a mapping");
  node[keys.back()] = value;
}

}  // namespace

namespace {
YAML::Node load_tree(const std::string& yaml_text, const std::string& source_name, const std::vector<std::string>& overrides) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    const int l = e.mark.is_null() || e.mark.line < 0 ? 1 : e.mark.line + 1;
    throw ModelError(source_name + ":" + std::to_string(l) + ": malformed YAML: " + e.msg);
  }
  if (!overrides.empty() && !root.IsMap()) throw ModelError(source_name + ": overrides need a model file that is a mapping");
  for (const std::string& o : overrides) apply_override(root, o, source_name);
  return root;
}

std::string read_model_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ModelError(path + ": cannot open the model file");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw ModelError(path + ": cannot read the model file");
  return ss.str();
}
}  // namespace

Model parse_model(const std::string& yaml_text, const std::string& source_name, const std::vector<std::string>& overrides,
                  std::shared_ptr<const twin::road::Surface> terrain) {
  return Compiler(source_name, std::move(terrain)).compile(load_tree(yaml_text, source_name, overrides));
}

Model load_model(const std::string& path, const std::vector<std::string>& overrides, std::shared_ptr<const twin::road::Surface> terrain) {
  return parse_model(read_model_file(path), path, overrides, std::move(terrain));
}

std::optional<std::string> terrain_map(const std::string& path, const std::vector<std::string>& overrides) {
  const YAML::Node root = load_tree(read_model_file(path), path, overrides);
  // (A key a const node lacks gives an invalid node, which throws on use: test first.)
  if (!root.IsMap() || !root["road"]) return std::nullopt;
  const YAML::Node road = root["road"];
  if (!road.IsMap() || !road["type"] || !road["type"].IsScalar() || road["type"].as<std::string>() != "terrain") return std::nullopt;
  return road["map_id"] && road["map_id"].IsScalar() ? road["map_id"].as<std::string>() : std::string();
}

}  // namespace twin::models
