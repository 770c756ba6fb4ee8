// .tir property file reader.
#include "twin/tire/tir_file.hpp"

#include <cctype>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>

namespace twin::tire {
namespace {

// The sections the Magic Formula reads; every other section is skipped with a warning.
const std::set<std::string>& read_sections() {
  static const std::set<std::string> s = {
      "UNITS", "MODEL", "DIMENSION", "VERTICAL", "LONG_SLIP_RANGE", "SLIP_ANGLE_RANGE",
      "INCLINATION_ANGLE_RANGE", "VERTICAL_FORCE_RANGE", "SCALING_COEFFICIENTS",
      "LONGITUDINAL_COEFFICIENTS", "OVERTURNING_COEFFICIENTS", "LATERAL_COEFFICIENTS",
      "ROLLING_COEFFICIENTS", "ALIGNING_COEFFICIENTS", "OPERATING_CONDITIONS",
      "TIRE_CONDITIONS"};
  return s;
}
// Sections whose unquoted values may be words (TYRESIDE = LEFT).
bool words_allowed(const std::string& section) {
  return section == "UNITS" || section == "MODEL";
}

std::string trim(const std::string& s) {
  std::size_t a = 0, b = s.size();
  while (a < b && std::isspace(static_cast<unsigned char>(s[a]))) ++a;
  while (b > a && std::isspace(static_cast<unsigned char>(s[b - 1]))) --b;
  return s.substr(a, b - a);
}

bool parse_number(const std::string& t, double& x) {
  if (t.empty()) return false;
  char* end = nullptr;
  x = std::strtod(t.c_str(), &end);
  return end == t.c_str() + t.size();
}

}  // namespace

const TirEntry* TirFile::find(const std::string& section, const std::string& key) const {
  const auto s = sections.find(section);
  if (s == sections.end()) return nullptr;
  const auto e = s->second.entries.find(key);
  return e == s->second.entries.end() ? nullptr : &e->second;
}

TirFile parse_tir_text(const std::string& text, const std::string& name) {
  TirFile f;
  f.path = name;
  std::istringstream in(text);
  std::string raw;
  int line = 0;
  TirSection* current = nullptr;
  bool skipping = false;  // inside a section that is not read
  auto fail = [&](const std::string& field, const std::string& msg) {
    throw TireFileError(name, line, field, msg);
  };
  while (std::getline(in, raw)) {
    ++line;
    if (!raw.empty() && raw.back() == '\r') raw.pop_back();
    // Cut the comment, outside quotes.
    std::string s;
    char quote = 0;
    for (char ch : raw) {
      if (quote) {
        if (ch == quote) quote = 0;
      } else if (ch == '\'' || ch == '"') {
        quote = ch;
      } else if (ch == '$' || ch == '!') {
        break;
      }
      s += ch;
    }
    s = trim(s);
    if (s.empty()) continue;
    if (s.front() == '[') {
      if (quote) fail("", "unterminated quote in a section header");
      if (s.back() != ']' || s.size() < 3) fail("", "malformed section header '" + s + "'");
      const std::string sec = trim(s.substr(1, s.size() - 2));
      if (f.sections.count(sec)) {
        fail(sec, "section [" + sec + "] repeated (first at line " +
                      std::to_string(f.sections[sec].line) + ")");
      }
      current = &f.sections[sec];
      current->name = sec;
      current->line = line;
      skipping = !read_sections().count(sec);
      if (skipping) {
        f.warnings.push_back(name + ":" + std::to_string(line) + ": section [" + sec +
                             "] is not used by the twin: skipped");
      }
      continue;
    }
    if (skipping) continue;
    if (!current) {
      f.warnings.push_back(name + ":" + std::to_string(line) +
                           ": text before the first section ignored: '" + s + "'");
      continue;
    }
    if (quote) fail("", "unterminated quote");
    const std::size_t eq = s.find('=');
    if (eq == std::string::npos) {
      fail("", "expected KEY = VALUE in [" + current->name + "], got '" + s + "'");
    }
    TirEntry e;
    e.key = trim(s.substr(0, eq));
    e.line = line;
    if (e.key.empty()) fail("", "missing key before '='");
    for (char ch : e.key) {
      if (!(std::isalnum(static_cast<unsigned char>(ch)) || ch == '_')) {
        fail(e.key, "malformed key '" + e.key + "'");
      }
    }
    std::string v = trim(s.substr(eq + 1));
    if (v.empty()) fail(e.key, e.key + ": missing value");
    if (v.front() == '\'' || v.front() == '"') {
      if (v.size() < 2 || v.back() != v.front()) fail(e.key, e.key + ": malformed quoted value " + v);
      e.quoted = true;
      e.text = trim(v.substr(1, v.size() - 2));
    } else {
      e.text = v;
      e.is_number = parse_number(v, e.number);
      if (!e.is_number && !words_allowed(current->name)) {
        fail(e.key, e.key + " = " + v + ": not a number");
      }
    }
    const auto [it, inserted] = current->entries.emplace(e.key, e);
    if (!inserted) {
      fail(e.key, e.key + ": repeated in [" + current->name + "] (first at line " +
                      std::to_string(it->second.line) + ")");
    }
  }
  f.lines = line;
  return f;
}

TirFile parse_tir(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw TireFileError(path, 0, "", "cannot open the file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_tir_text(ss.str(), path);
}

}  // namespace twin::tire
