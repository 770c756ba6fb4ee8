#include "twin/road/crg.hpp"

#include <algorithm>
#include <bit>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <sstream>

namespace twin::road {

namespace {

constexpr double nan_v = std::numeric_limits<double>::quiet_NaN();

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}
std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return {};
  return s.substr(b, s.find_last_not_of(" \t\r") - b + 1);
}

struct Parser {
  std::string path;
  [[noreturn]] void fail(std::size_t line, const std::string& what) const {
    throw RoadError{path + ":" + std::to_string(line) + ": " + what};
  }
  double number(const std::string& text, std::size_t line, const std::string& what) const {
    const std::string t = trim(text);
    char* end = nullptr;
    const double v = std::strtod(t.c_str(), &end);
    if (t.empty() || *end != '\0') fail(line, "bad number '" + t + "' in " + what);
    return v;
  }
};

struct Channel {
  enum Kind { phi, slope, bank, section } kind;
  double v = 0.0;  // long sections
  std::size_t line = 0;
};

}  // namespace

CrgSurface CrgSurface::load(const std::string& path, const CrgOptions& options) {
  std::ifstream in{path, std::ios::binary};
  if (!in) throw RoadError{path + ": cannot open"};
  const std::string bytes{std::istreambuf_iterator<char>{in}, std::istreambuf_iterator<char>{}};
  const Parser P{path};
  CrgSurface s;
  s.path_ = path;
  s.mu_ = options.mu;

  // --- header -------------------------------------------------------------------------
  std::string block;
  std::size_t pos = 0, line_no = 0, data_pos = std::string::npos, data_line = 0;
  std::map<std::string, double> mods;
  std::vector<Channel> channels;
  bool have_kd = false;
  double u_begin = 0.0, u_inc = 0.01;
  bool u_from_channel = false;
  while (pos < bytes.size()) {
    const auto eol = bytes.find('\n', pos);
    std::string line = bytes.substr(pos, (eol == std::string::npos ? bytes.size() : eol) - pos);
    pos = eol == std::string::npos ? bytes.size() : eol + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.rfind("$$$$", 0) == 0) {
      data_pos = pos;
      data_line = line_no + 1;
      break;
    }
    if (line.empty() || line[0] == '*') continue;
    if (line[0] == '$') {
      std::string name = trim(line.substr(1));
      name = trim(name.substr(0, name.find('!')));
      block = lower(name);  // "" or "!..." closes the block
      if (block == "kd_definition") have_kd = true;
      if (block == "road_crg_file") P.fail(line_no, "$ROAD_CRG_FILE references are not supported");
      continue;
    }
    if (block == "ct") {
      s.comment_ += (s.comment_.empty() ? "" : "\n") + line;
      continue;
    }
    const std::string body = trim(line.substr(0, line.find('!')));
    if (body.empty()) continue;
    if (block == "road_crg" || block == "road_crg_mods" || block == "road_crg_opts") {
      const auto eq = body.find('=');
      if (eq == std::string::npos) P.fail(line_no, "expected KEYWORD = value in $" + block);
      const std::string key = lower(trim(body.substr(0, eq)));
      const double value = P.number(body.substr(eq + 1), line_no, key);
      (block == "road_crg" ? s.header_ : mods)[key] = value;
    } else if (block == "kd_definition") {
      if (body.rfind("#:", 0) == 0) {
        s.format_ = trim(body.substr(2));
      } else if (body.rfind("U:", 0) == 0 || body.rfind("u:", 0) == 0) {
        std::vector<std::string> f;
        std::stringstream ss{body.substr(2)};
        for (std::string t; std::getline(ss, t, ',');) f.push_back(trim(t));
        if (f.size() >= 4 && lower(f[0]) == "reference line u" && f[1] == "m") {
          u_begin = P.number(f[2], line_no, "U channel begin");
          u_inc = P.number(f[3], line_no, "U channel increment");
          u_from_channel = true;
        }
      } else if (body.rfind("D:", 0) == 0 || body.rfind("d:", 0) == 0) {
        const std::string def = body.substr(2);
        const auto comma = def.find(',');
        if (comma == std::string::npos) P.fail(line_no, "D: channel needs 'name,unit'");
        const std::string name = lower(trim(def.substr(0, comma)));
        const std::string unit = trim(def.substr(comma + 1));
        Channel c{Channel::section, 0.0, line_no};
        auto need = [&](const char* u) {
          if (unit != u) P.fail(line_no, "channel '" + name + "' must have unit " + u + ", has '" + unit + "'");
        };
        if (name == "reference line phi") c.kind = Channel::phi, need("rad");
        else if (name == "reference line slope") c.kind = Channel::slope, need("m/m");
        else if (name == "reference line banking") c.kind = Channel::bank, need("m/m");
        else if (name.rfind("long section at v =", 0) == 0) {
          need("m");
          c.v = P.number(name.substr(19), line_no, "long section position");
        } else if (name.rfind("long section ", 0) == 0) {
          need("m");
          c.v = P.number(name.substr(13), line_no, "long section number");
          c.line = line_no | (std::size_t{1} << 62);  // flag: defined by number
        } else {
          P.fail(line_no, "unknown D: channel '" + name + "'");
        }
        channels.push_back(c);
      }
    }
  }
  if (!have_kd) throw RoadError{path + ": no $KD_Definition block"};
  if (data_pos == std::string::npos) throw RoadError{path + ": no $$$$ line before the data"};
  if (channels.empty()) throw RoadError{path + ": $KD_Definition defines no D: channel"};
  const bool binary = s.format_ == "KRBI" || s.format_ == "KDBI";
  if (!binary && s.format_ != "LRFI" && s.format_ != "LDFI")
    throw RoadError{path + ": unsupported data format '#:" + s.format_ + "' (LRFI, LDFI, KRBI, KDBI)"};
  if (!u_from_channel) {
    if (s.header_.count("reference_line_start_u")) u_begin = s.header_["reference_line_start_u"];
    if (s.header_.count("reference_line_increment")) u_inc = s.header_["reference_line_increment"];
  }
  if (!(u_inc > 0.0)) throw RoadError{path + ": REFERENCE_LINE_INCREMENT must be > 0"};

  // --- data ---------------------------------------------------------------------------
  const std::size_t nch = channels.size();
  std::vector<double> vals;
  if (!binary) {
    const std::size_t width = s.format_ == "LRFI" ? 10 : 20, per = 80 / width;
    std::size_t ln = data_line - 1, in_row = 0;
    std::size_t p = data_pos;
    while (p < bytes.size()) {
      const auto eol = bytes.find('\n', p);
      std::string line = bytes.substr(p, (eol == std::string::npos ? bytes.size() : eol) - p);
      p = eol == std::string::npos ? bytes.size() : eol + 1;
      ++ln;
      while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
      if (line.empty()) continue;
      const std::size_t fields = (line.size() + width - 1) / width;
      const std::size_t expect = std::min(per, nch - in_row);
      if (fields != expect)
        P.fail(ln, "record has " + std::to_string(fields) + " values, expected " + std::to_string(expect) + " (" +
                       std::to_string(nch) + " D: channels in $KD_Definition, " + std::to_string(per) +
                       " per record)");
      for (std::size_t k = 0; k < fields; ++k) {
        const std::string f = line.substr(k * width, width);
        const std::string t = trim(f);
        if (!t.empty() && t[0] == '*') {
          vals.push_back(nan_v);
        } else {
          char* end = nullptr;
          const double v = std::strtod(t.c_str(), &end);
          if (t.empty() || *end != '\0')
            P.fail(ln, "bad number '" + t + "' in column " + std::to_string(k * width + 1));
          vals.push_back(v);
        }
      }
      in_row = (in_row + fields) % nch;
    }
    if (in_row != 0)
      P.fail(ln, "data end inside a row (" + std::to_string(in_row) + " of " + std::to_string(nch) + " values)");
  } else {
    const std::size_t size = s.format_ == "KRBI" ? 4 : 8;
    const std::size_t n = bytes.size() - data_pos;
    if (n % 80 != 0)
      throw RoadError{path + ": binary data of " + std::to_string(n) + " bytes is not a whole number of 80-byte "
                      "records (truncated?)"};
    for (std::size_t k = 0; k < n / size; ++k) {
      unsigned char b[8];
      std::memcpy(b, bytes.data() + data_pos + k * size, size);
      if constexpr (std::endian::native == std::endian::little)
        for (std::size_t j = 0; j < size / 2; ++j) std::swap(b[j], b[size - 1 - j]);
      if (size == 4) {
        float f;
        std::memcpy(&f, b, 4);
        vals.push_back(f);
      } else {
        double d;
        std::memcpy(&d, b, 8);
        vals.push_back(d);
      }
    }
    const std::size_t rows = vals.size() / nch;
    for (std::size_t k = rows * nch; k < vals.size(); ++k)
      if (!std::isnan(vals[k]))
        throw RoadError{path + ": binary data end inside a row " + std::to_string(rows) + " (truncated, or the " +
                        "$KD_Definition channels do not match the data)"};
    vals.resize(rows * nch);
  }
  const std::size_t nu = vals.size() / nch;
  if (nu < 2) throw RoadError{path + ": at least 2 cross sections needed, the data have " + std::to_string(nu)};

  // --- channels -> grid ---------------------------------------------------------------
  std::vector<std::pair<double, std::size_t>> sections;  // (v, column)
  int by_number = 0, by_position = 0;
  int iphi = -1, islope = -1, ibank = -1;
  for (std::size_t c = 0; c < nch; ++c) {
    const auto& ch = channels[c];
    if (ch.kind == Channel::phi) iphi = static_cast<int>(c);
    if (ch.kind == Channel::slope) islope = static_cast<int>(c);
    if (ch.kind == Channel::bank) ibank = static_cast<int>(c);
    if (ch.kind == Channel::section) {
      const bool num = (ch.line >> 62) & 1;
      (num ? by_number : by_position)++;
      sections.emplace_back(ch.v, c);
    }
  }
  if (by_number > 0 && by_position > 0) throw RoadError{path + ": long sections defined both by number and by position"};
  if (sections.size() < 2) throw RoadError{path + ": at least 2 long sections needed"};
  std::sort(sections.begin(), sections.end());
  if (by_number > 0) {
    const double vinc = s.header_.count("long_section_v_increment") ? s.header_["long_section_v_increment"] : 0.01;
    const double n = static_cast<double>(sections.size());
    const double vmin = s.header_.count("long_section_v_right") ? s.header_["long_section_v_right"] : -vinc * (n - 1) / 2;
    for (std::size_t k = 0; k < sections.size(); ++k) {
      if (std::abs(sections[k].first - static_cast<double>(k + 1)) > 1e-3)
        throw RoadError{path + ": long sections by number must be 1.." + std::to_string(sections.size())};
      sections[k].first = vmin + static_cast<double>(k) * vinc;
    }
  }
  for (std::size_t k = 1; k < sections.size(); ++k)
    if (!(sections[k].first > sections[k - 1].first)) throw RoadError{path + ": two long sections at the same v"};
  s.nu_ = static_cast<int>(nu);
  s.u0_ = u_begin;
  s.du_ = u_inc;
  for (const auto& sec : sections) s.v_.push_back(sec.first);
  s.v_uniform_ = true;
  const double dv0 = s.v_[1] - s.v_[0];
  for (std::size_t k = 2; k < s.v_.size(); ++k)
    if (std::abs(s.v_[k] - s.v_[k - 1] - dv0) > 1e-9 * std::max(1.0, std::abs(dv0))) s.v_uniform_ = false;
  const std::size_t nv = s.v_.size();
  s.z_.resize(nu * nv);
  for (std::size_t i = 0; i < nu; ++i)
    for (std::size_t k = 0; k < nv; ++k) s.z_[i * nv + k] = vals[i * nch + sections[k].second];

  int nan_mode = options.nan_mode;
  double nan_offset = options.nan_offset;
  if (nan_mode < 0) {
    nan_mode = mods.count("grid_nan_mode") ? static_cast<int>(mods["grid_nan_mode"]) : 0;
    if (mods.count("grid_nan_offset")) nan_offset = mods["grid_nan_offset"];
  }
  if (nan_mode < 0 || nan_mode > 2) throw RoadError{path + ": GRID_NAN_MODE must be 0, 1 or 2"};
  if (nan_mode > 0) {
    for (std::size_t i = 0; i < nu; ++i) {
      double* row = &s.z_[i * nv];
      if (nan_mode == 1) {
        for (std::size_t k = 0; k < nv; ++k)
          if (std::isnan(row[k])) row[k] = nan_offset;
        continue;
      }
      // keep last: each NaN takes the nearest valid value of its cross section (toward the
      // inside), so the NaN borders continue the last measured value.
      for (std::size_t k = 0; k < nv; ++k) {
        if (!std::isnan(row[k])) continue;
        double best = nan_v;
        std::size_t dist = nv + 1;
        for (std::size_t j = 0; j < nv; ++j)
          if (!std::isnan(row[j])) {
            const std::size_t d = j > k ? j - k : k - j;
            if (d < dist) dist = d, best = row[j];
          }
        row[k] = best;
      }
    }
  }

  auto channel_value = [&](int c, std::size_t row, const char* what) {
    const double v = vals[row * nch + static_cast<std::size_t>(c)];
    if (!std::isfinite(v))
      throw RoadError{path + ": the " + std::string{what} + " channel is NaN in row " + std::to_string(row + 1)};
    return v;
  };
  auto hv = [&](const char* k, double d) { return s.header_.count(k) ? s.header_[k] : d; };
  // Reference line heading per interval (row 0 unused).
  const double phi0 = hv("reference_line_start_phi", 0.0);
  std::vector<double> phi(nu, phi0);
  if (iphi >= 0)
    for (std::size_t i = 1; i < nu; ++i) phi[i] = channel_value(iphi, i, "reference line phi");
  s.slope_.assign(nu, 0.0);
  if (islope >= 0)
    for (std::size_t i = 1; i < nu; ++i) s.slope_[i] = channel_value(islope, i, "reference line slope");
  s.zref_.assign(nu, hv("reference_line_start_z", 0.0));
  for (std::size_t i = 1; i < nu; ++i) s.zref_[i] = s.zref_[i - 1] + u_inc * s.slope_[i];
  if (ibank >= 0) {
    s.bank_.resize(nu);
    for (std::size_t i = 0; i < nu; ++i) s.bank_[i] = channel_value(ibank, i, "reference line banking");
  }
  s.nodes_.resize(nu);
  s.tangents_.assign(nu, Eigen::Vector2d::UnitX());
  s.normals_.assign(nu, Eigen::Vector2d::UnitY());
  s.mitres_.resize(nu);
  s.nodes_[0] = {hv("reference_line_start_x", 0.0), hv("reference_line_start_y", 0.0)};
  for (std::size_t i = 1; i < nu; ++i) {
    s.tangents_[i] = {std::cos(phi[i]), std::sin(phi[i])};
    s.normals_[i] = {-s.tangents_[i].y(), s.tangents_[i].x()};
    s.nodes_[i] = s.nodes_[i - 1] + u_inc * s.tangents_[i];
    if (i > 1 && s.tangents_[i].dot(s.tangents_[i - 1]) < 1.0 - 1e-15) s.straight_ = false;
  }
  s.mitres_[0] = s.normals_[1];
  s.mitres_[nu - 1] = s.normals_[nu - 1];
  for (std::size_t k = 1; k + 1 < nu; ++k) {
    const double c = s.normals_[k].dot(s.normals_[k + 1]);
    if (!(c > 0.0)) throw RoadError{path + ": the reference line turns by 90 degrees or more at row " + std::to_string(k + 1)};
    s.mitres_[k] = (s.normals_[k] + s.normals_[k + 1]) / (1.0 + c);
  }
  // Interval quads -> bin grid; bounds.
  std::vector<Eigen::Vector4d> boxes;
  s.bounds_ = {std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
               std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
  for (std::size_t i = 1; i < nu; ++i) {
    Eigen::Vector4d b{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
                      -std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
    for (double v : {s.v_.front(), s.v_.back()})
      for (std::size_t k : {i - 1, i}) {
        const Eigen::Vector2d q = s.nodes_[k] + v * s.mitres_[k];
        b = {std::min(b[0], q.x()), std::min(b[1], q.y()), std::max(b[2], q.x()), std::max(b[3], q.y())};
      }
    boxes.push_back(b);
    s.bounds_ = {std::min(s.bounds_.x_min, b[0]), std::max(s.bounds_.x_max, b[2]), std::min(s.bounds_.y_min, b[1]),
                 std::max(s.bounds_.y_max, b[3])};
  }
  if (!s.straight_) s.index_.build(boxes, std::max(u_inc, (s.v_.back() - s.v_.front()) / 2.0));
  return s;
}

std::size_t CrgSurface::nan_count() const {
  return static_cast<std::size_t>(std::count_if(z_.begin(), z_.end(), [](double z) { return std::isnan(z); }));
}

bool CrgSurface::locate(double u, double v, Cell& c) const {
  const double su = (u - u0_) / du_;
  if (!(su >= 0.0 && su <= nu_ - 1)) return false;
  if (!(v >= v_.front() && v <= v_.back())) return false;
  c.iu = std::min(static_cast<int>(su), nu_ - 2);
  c.fu = su - c.iu;
  const int n = static_cast<int>(v_.size());
  if (v_uniform_) {
    const double sv = (v - v_.front()) / (v_[1] - v_[0]);
    c.iv = std::min(static_cast<int>(sv), n - 2);
  } else {
    c.iv = static_cast<int>(std::upper_bound(v_.begin(), v_.end(), v) - v_.begin()) - 1;
    c.iv = std::clamp(c.iv, 0, n - 2);
  }
  c.fv = (v - v_[c.iv]) / (v_[c.iv + 1] - v_[c.iv]);
  return true;
}

bool CrgSurface::eval(double u, double v, double& z, double& zu, double& zv) const {
  Cell c;
  if (!locate(u, v, c)) return false;
  const std::size_t nv = v_.size(), r0 = static_cast<std::size_t>(c.iu) * nv + c.iv, r1 = r0 + nv;
  const double z00 = z_[r0], z01 = z_[r0 + 1], z10 = z_[r1], z11 = z_[r1 + 1];
  if (std::isnan(z00) || std::isnan(z01) || std::isnan(z10) || std::isnan(z11)) return false;
  const double dvc = v_[c.iv + 1] - v_[c.iv];
  const double a = z00 + c.fv * (z01 - z00), b = z10 + c.fv * (z11 - z10);
  z = a + c.fu * (b - a);
  zu = (b - a) / du_;
  zv = ((z01 - z00) + c.fu * ((z11 - z10) - (z01 - z00))) / dvc;
  const std::size_t i = static_cast<std::size_t>(c.iu);
  z += zref_[i] + c.fu * (zref_[i + 1] - zref_[i]);
  zu += slope_[i + 1];
  if (!bank_.empty()) {
    const double bk = bank_[i] + c.fu * (bank_[i + 1] - bank_[i]);
    z += bk * v;
    zu += (bank_[i + 1] - bank_[i]) / du_ * v;
    zv += bk;
  }
  return true;
}

bool CrgSurface::invert(double x, double y, double& u, double& v, int& seg) const {
  const Eigen::Vector2d q{x, y};
  if (straight_) {
    const Eigen::Vector2d d = q - nodes_[0];
    const double s = d.dot(tangents_[1]);
    v = d.dot(normals_[1]);
    u = u0_ + s;
    seg = std::clamp(static_cast<int>(s / du_) + 1, 1, nu_ - 1);
    return s >= 0.0 && s <= du_ * (nu_ - 1) && v >= v_.front() && v <= v_.back();
  }
  for (const std::uint32_t k : index_.at(x, y)) {
    const std::size_t i = k + 1;  // interval i between nodes i-1 and i
    const double w = (q - nodes_[i - 1]).dot(normals_[i]);
    if (w < v_.front() || w > v_.back()) continue;
    const Eigen::Vector2d a = nodes_[i - 1] + w * mitres_[i - 1], b = nodes_[i] + w * mitres_[i];
    const double len = (b - a).dot(tangents_[i]);
    if (!(len > 0.0)) continue;  // folded (beyond the centre of curvature)
    const double t = (q - a).dot(tangents_[i]) / len;
    if (t < 0.0 || t > 1.0) continue;
    u = u0_ + (static_cast<double>(i - 1) + t) * du_;
    v = w;
    seg = static_cast<int>(i);
    return true;
  }
  return false;
}

std::optional<Eigen::Vector2d> CrgSurface::xy_to_uv(double x, double y) const {
  double u, v;
  int seg;
  if (!invert(x, y, u, v, seg)) return std::nullopt;
  return Eigen::Vector2d{u, v};
}

Eigen::Vector2d CrgSurface::uv_to_xy(double u, double v) const {
  const double su = std::clamp((u - u0_) / du_, 0.0, static_cast<double>(nu_ - 1));
  const int i = std::min(static_cast<int>(su), nu_ - 2) + 1;
  const double t = su - (i - 1);
  const Eigen::Vector2d a = nodes_[i - 1] + v * mitres_[i - 1], b = nodes_[i] + v * mitres_[i];
  return a + t * (b - a);
}

std::optional<double> CrgSurface::height_uv(double u, double v) const {
  double z, zu, zv;
  if (!eval(u, v, z, zu, zv)) return std::nullopt;
  return z;
}

std::optional<double> CrgSurface::height(double x, double y) const {
  double u, v, z, zu, zv;
  int seg;
  if (!invert(x, y, u, v, seg) || !eval(u, v, z, zu, zv)) return std::nullopt;
  return z;
}

std::optional<SurfacePoint> CrgSurface::query(double x, double y) const {
  double u, v, z, zu, zv;
  int i;
  if (!invert(x, y, u, v, i) || !eval(u, v, z, zu, zv)) return std::nullopt;
  // Jacobian of (u, v) -> (x, y) in interval i: p_u = (B - A) / du, p_v = (1 - t) m_{i-1} + t m_i.
  const double t = std::clamp((u - u0_) / du_ - (i - 1), 0.0, 1.0);
  const Eigen::Vector2d a = nodes_[i - 1] + v * mitres_[i - 1], b = nodes_[i] + v * mitres_[i];
  Eigen::Matrix2d j;
  j.col(0) = (b - a) / du_;
  j.col(1) = (1.0 - t) * mitres_[i - 1] + t * mitres_[i];
  // [z_x z_y] J = [z_u z_v]  ->  grad_xy = J^-T grad_uv
  const Eigen::Vector2d g = j.transpose().inverse() * Eigen::Vector2d{zu, zv};
  return SurfacePoint{z, normal_from_gradient(g.x(), g.y()), mu_};
}

}  // namespace twin::road
